"""Rigid multisphere bodies ("clumps"): the shape, a union of member spheres.

A :class:`MultisphereShape` is a union of overlapping (or touching) member spheres given by
their offsets (k, 3) [m] and radii (k,) [m] in the shape's own frame, with constructors for the
common primaries (dual, triple, quad, spheroid).  Its mass properties live in
:mod:`dem.mass_properties` and the quaternion helpers in :mod:`dem.quaternions`; both are
re-exported here so ``from dem.multisphere import mass_properties`` keeps working.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .mass_properties import MassProperties, lens_volume, mass_properties, mass_properties_exact
from .quaternions import (
    matrix_to_quaternion,
    normalise_quaternion,
    quaternion_conjugate,
    quaternion_product,
    quaternion_to_matrix,
    rotate_vectors,
)

__all__ = [
    "MassProperties",
    "MultisphereShape",
    "lens_volume",
    "mass_properties",
    "mass_properties_exact",
    "matrix_to_quaternion",
    "normalise_quaternion",
    "quaternion_conjugate",
    "quaternion_product",
    "quaternion_to_matrix",
    "rotate_vectors",
]


@dataclass(frozen=True, eq=False)
class MultisphereShape:
    """A rigid union of spheres.

    Parameters
    ----------
    offsets : (k, 3) array [m], member centres in the shape frame.
    radii : (k,) array [m], member radii, > 0.
    """

    offsets: np.ndarray
    radii: np.ndarray

    def __post_init__(self):
        off = np.array(self.offsets, dtype=float).reshape(-1, 3)
        rad = np.array(self.radii, dtype=float).reshape(-1)
        if len(off) == 0 or len(off) != len(rad):
            raise ValueError(f"offsets ({len(off)} rows) and radii ({len(rad)}) must be equal and > 0")
        if not (np.all(np.isfinite(off)) and np.all(rad > 0) and np.all(np.isfinite(rad))):
            raise ValueError("offsets must be finite and radii finite and > 0 [m]")
        off.flags.writeable = False
        rad.flags.writeable = False
        object.__setattr__(self, "offsets", off)
        object.__setattr__(self, "radii", rad)

    @property
    def count(self) -> int:
        """Number of member spheres k."""
        return len(self.radii)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box ``(lower (3,), upper (3,))`` [m] of the union."""
        r = self.radii[:, None]
        return (self.offsets - r).min(axis=0), (self.offsets + r).max(axis=0)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_list(cls, members) -> MultisphereShape:
        """From ``[((x, y, z), r), ...]`` or a (k, 4) array of rows ``x, y, z, r`` [m]."""
        rows = list(members) if not isinstance(members, np.ndarray) else members
        if isinstance(rows, np.ndarray):
            arr = np.asarray(rows, float).reshape(-1, 4)
            return cls(arr[:, :3], arr[:, 3])
        return cls([np.asarray(o, float) for o, _ in rows], [float(r) for _, r in rows])

    @staticmethod
    def _spacing(radius: float, overlap_ratio: float) -> float:
        """Centre distance 2 r (1 - overlap_ratio) of two equal members [m]."""
        if not 0.0 <= overlap_ratio < 1.0:
            raise ValueError(f"overlap_ratio must be in [0, 1), got {overlap_ratio!r}")
        if not radius > 0:
            raise ValueError(f"radius must be > 0 [m], got {radius!r}")
        return 2.0 * radius * (1.0 - overlap_ratio)

    @classmethod
    def dual(cls, radius: float = 25e-6, overlap_ratio: float = 0.0) -> MultisphereShape:
        """Two equal spheres on the x axis, centred on the origin.

        Parameters
        ----------
        radius : member radius r [m].
        overlap_ratio : overlap / diameter in [0, 1); centre distance d = 2 r (1 - overlap_ratio)
            (0: touching).
        """
        d = cls._spacing(radius, overlap_ratio)
        return cls([[-0.5 * d, 0, 0], [0.5 * d, 0, 0]], [radius, radius])

    @classmethod
    def triple(cls, radius: float = 25e-6, overlap_ratio: float = 0.0) -> MultisphereShape:
        """Three equal spheres on the corners of an equilateral triangle of side
        d = 2 r (1 - overlap_ratio) in the xy plane, centroid at the origin."""
        d = cls._spacing(radius, overlap_ratio)
        ang = np.pi / 2 + 2 * np.pi / 3 * np.arange(3)
        c = d / math.sqrt(3.0)  # circumradius
        return cls(np.column_stack([c * np.cos(ang), c * np.sin(ang), np.zeros(3)]), np.full(3, radius))

    @classmethod
    def quad(cls, radius: float = 25e-6, overlap_ratio: float = 0.0) -> MultisphereShape:
        """Four equal spheres on the corners of a regular tetrahedron of edge
        d = 2 r (1 - overlap_ratio), centroid at the origin."""
        d = cls._spacing(radius, overlap_ratio)
        v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
        return cls(v * d / (2.0 * math.sqrt(2.0)), np.full(4, radius))

    @classmethod
    def spheroid(cls, semi_axes=None, n_spheres: int = 5, *, aspect_ratio: float | None = None,
                 equatorial_radius: float = 25e-6) -> MultisphereShape:  # fmt: skip
        """A prolate spheroid approximated by ``n_spheres`` overlapping spheres on the z axis.

        Member centres z_i are evenly spaced in [-c, c], c = (a^2 - b^2) / a, and each member is
        the largest sphere centred there inside the spheroid x^2/b^2 + y^2/b^2 + z^2/a^2 <= 1:
        r_i = b sqrt(1 - z_i^2 / (a^2 - b^2)), itself an ellipse in (z, r).  The union is
        inscribed in the spheroid and reaches its poles (end radius b^2 / a) and its equator
        (when a member sits at z = 0, i.e. odd ``n_spheres``).

        Parameters
        ----------
        semi_axes : (a, b) [m], polar (z) and equatorial semi-axes, a >= b; or None to give
        aspect_ratio : a / b >= 1 with
        equatorial_radius : b [m].
        n_spheres : number of members, >= 1 (1, or a == b: a single sphere of radius b).
        """
        if (semi_axes is None) == (aspect_ratio is None):
            raise ValueError("give exactly one of semi_axes=(a, b) and aspect_ratio")
        a, b = (float(equatorial_radius) * float(aspect_ratio), float(equatorial_radius)) \
            if semi_axes is None else (float(semi_axes[0]), float(semi_axes[1]))  # fmt: skip
        if not (b > 0 and a >= b):
            raise ValueError(f"spheroid needs a >= b > 0 (prolate), got a = {a:g} m, b = {b:g} m")
        if int(n_spheres) < 1:
            raise ValueError(f"n_spheres must be >= 1, got {n_spheres!r}")
        if n_spheres == 1 or a == b:
            return cls([[0.0, 0.0, 0.0]], [b])
        c = (a * a - b * b) / a
        z = np.linspace(-c, c, int(n_spheres))
        r = b * np.sqrt(np.clip(1.0 - z * z / (a * a - b * b), 0.0, None))
        return cls(np.column_stack([np.zeros_like(z), np.zeros_like(z), z]), r)
