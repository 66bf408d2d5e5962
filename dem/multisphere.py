"""Rigid multisphere bodies ("clumps"): shapes, mass properties and quaternion helpers.

A :class:`MultisphereShape` is a union of overlapping (or touching) member spheres given by
their offsets (k, 3) [m] and radii (k,) [m] in the shape's own frame.  :func:`mass_properties`
integrates the *union* on a grid (physics.md §5.1: overlapping volume is counted once), finds
the centre of mass, the inertia tensor about it, the principal moments and axes, and the member
offsets in the principal body frame.  :func:`mass_properties_exact` is the closed form
(parallel-axis theorem) for members that do not overlap; :func:`lens_volume` is the volume shared
by two overlapping spheres.

Quaternions are unit (w, x, y, z) and rotate body -> world, ``v_w = q (0, v_b) q*``
(physics.md §5.3).  The helpers here are plain numpy, for set-up code, not for kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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

_CHUNK = 1 << 19  # grid points x members handled per vectorised chunk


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


@dataclass(frozen=True, eq=False)
class MassProperties:
    """Mass properties of a rigid body of uniform density.

    Attributes
    ----------
    mass : [kg].
    volume : [m3].
    center_of_mass : (3,) [m], in the shape frame.
    inertia_tensor : (3, 3) [kg m2], about the centre of mass, shape-frame axes.
    principal_moments : (3,) [kg m2], ascending.
    principal_axes : (3, 3), columns are the principal axes in the shape frame (orthonormal,
        right-handed): ``inertia_tensor = Q diag(principal_moments) Q^T``.
    body_offsets : (k, 3) [m], member centres in the principal body frame,
        ``Q^T (offset - center_of_mass)``.
    radii : (k,) [m], member radii.
    cell_size : grid spacing h [m] used (0 for the exact result).
    """

    mass: float
    volume: float
    center_of_mass: np.ndarray
    inertia_tensor: np.ndarray
    principal_moments: np.ndarray
    principal_axes: np.ndarray
    body_offsets: np.ndarray
    radii: np.ndarray
    cell_size: float

    @property
    def orientation(self) -> np.ndarray:
        """Unit quaternion (4,) (w, x, y, z) rotating the principal body frame to the shape frame."""
        return matrix_to_quaternion(self.principal_axes)


def _finish(shape: MultisphereShape, mass, volume, first, second, h) -> MassProperties:
    """Shift the origin moments to the centre of mass and diagonalise (physics.md §5.1).

    ``first`` = int rho x dV (3,) [kg m], ``second`` = int rho x x^T dV (3, 3) [kg m2].
    """
    com = first / mass
    cov = second - mass * np.outer(com, com)  # int rho (x - com)(x - com)^T dV
    inertia = np.trace(cov) * np.eye(3) - cov
    inertia = 0.5 * (inertia + inertia.T)
    moments, axes = np.linalg.eigh(inertia)
    for j in range(3):  # deterministic signs: largest component of each axis positive
        if axes[np.argmax(np.abs(axes[:, j])), j] < 0:
            axes[:, j] = -axes[:, j]
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    body = (shape.offsets - com) @ axes
    return MassProperties(float(mass), float(volume), com, inertia, moments, axes, body,
                          shape.radii.copy(), float(h))  # fmt: skip


def mass_properties(shape: MultisphereShape, density: float, resolution: int = 40,
                    method: str = "columns") -> MassProperties:  # fmt: skip
    """Mass, centre of mass and inertia of the union of the member spheres, on a grid.

    The bounding box is cut into cells of edge h = r_min / ``resolution`` (physics.md §5.1).

    * ``method="columns"`` (default): cells in x and y only; along each z column the union of
      the members' chords is found exactly (sorted intervals), so its length and its z moments are
      exact and only the x-y quadrature is discretised.  Cost ~ (box / h)^2 k.
    * ``method="voxel"``: the classic cell-centre count of Yade/Woo ``Clump::updateProperties``,
      a cell counts when its centre is inside any member.  Cost ~ (box / h)^3 k.

    Both add each cell's own second moment (h^2 / 12 per discretised axis).

    Measured accuracy (relative error of one sphere; ``columns`` / ``voxel``):

    ==========  ===============  ======================
    resolution  volume           largest principal moment
    ==========  ===============  ======================
    10          2.3e-3 / 8.4e-3  9.8e-3 / 1.8e-2
    20          7.6e-4 / 1.2e-3  3.0e-3 / 3.1e-3
    40          1.8e-4 / 5.0e-5  7.2e-4 / 3.4e-4
    80          2.2e-5 / 1.1e-4  1.2e-4 / 1.1e-4
    ==========  ===============  ======================

    ``columns`` converges smoothly (an over-estimate, ~h^1.5 to h^2); ``voxel`` errors are of
    the same size but jump about with the grid (not monotone).  A dual body of overlap 0.3 vs
    2 V_sphere - :func:`lens_volume`: 2.2e-3, 7.1e-4, 1.8e-4, 2.4e-5 at 10, 20, 40, 80
    (``columns``); a touching dual body vs :func:`mass_properties_exact`: principal moments
    within 4e-4 at 40.  Cost at resolution 40 (``columns`` / ``voxel``): ~10 / ~25 ms for a
    dual body, ~0.13 / ~0.6 s for the 5-sphere spheroid of aspect 3 (r_min = b / 3).

    Parameters
    ----------
    shape : the body.
    density : [kg m-3], uniform.
    resolution : cells per smallest member radius, >= 2 (>= 10 advised).
    method : ``"columns"`` or ``"voxel"``.

    Returns
    -------
    MassProperties
    """
    if int(resolution) < 2:
        raise ValueError(f"resolution must be >= 2 cells per smallest radius, got {resolution!r}")
    if not density > 0:
        raise ValueError(f"density must be > 0 [kg m-3], got {density!r}")
    if method not in ("columns", "voxel"):
        raise ValueError(f"method must be 'columns' or 'voxel', got {method!r}")
    h = float(shape.radii.min()) / int(resolution)
    lo, hi = shape.bounds()
    origin = 0.5 * (lo + hi)  # moments are summed about the box centre, then shifted
    c = shape.offsets - origin
    r2 = shape.radii**2
    n = np.ceil((hi - lo) / h - 1e-9).astype(int)
    axes = [(np.arange(n[d]) + 0.5 - 0.5 * n[d]) * h for d in range(3)]
    x, y = np.meshgrid(axes[0], axes[1], indexing="ij")
    x, y = x.ravel(), y.ravel()
    m0 = 0.0
    m1 = np.zeros(3)
    m2 = np.zeros((3, 3))
    if method == "columns":
        floor = axes[2][0] - h  # below every chord
        step = max(1, _CHUNK // shape.count)
        for s in range(0, len(x), step):
            xs, ys = x[s:s + step, None], y[s:s + step, None]
            half2 = r2 - (xs - c[:, 0]) ** 2 - (ys - c[:, 1]) ** 2  # (m, k) squared half chords
            inside = half2 > 0
            half = np.sqrt(np.where(inside, half2, 0.0))
            low = np.where(inside, c[:, 2] - half, floor)  # empty chord: [floor, floor]
            high = np.where(inside, c[:, 2] + half, floor)
            order = np.argsort(low, axis=1)
            low = np.take_along_axis(low, order, axis=1)
            high = np.take_along_axis(high, order, axis=1)
            reach = np.full(len(xs), floor)
            p0 = np.zeros(len(xs))
            p1 = np.zeros(len(xs))
            p2 = np.zeros(len(xs))
            for j in range(shape.count):  # new part of chord j: [max(low_j, reach), high_j]
                a = np.maximum(low[:, j], reach)
                b = np.maximum(high[:, j], a)
                p0 += b - a
                p1 += 0.5 * (b * b - a * a)
                p2 += (b**3 - a**3) / 3.0
                reach = np.maximum(reach, high[:, j])
            xs, ys = xs[:, 0], ys[:, 0]
            m0 += p0.sum()
            m1 += [(xs * p0).sum(), (ys * p0).sum(), p1.sum()]
            cell = h * h / 12 * p0.sum()  # the cells' own x and y second moments
            m2 += np.array([[(xs * xs * p0).sum() + cell, (xs * ys * p0).sum(), (xs * p1).sum()],
                            [0.0, (ys * ys * p0).sum() + cell, (ys * p1).sum()],
                            [0.0, 0.0, p2.sum()]])  # fmt: skip
        scale = density * h * h
    else:
        z = axes[2]
        step = max(1, _CHUNK // (shape.count * len(z)))
        for s in range(0, len(x), step):
            xs, ys = x[s:s + step, None], y[s:s + step, None]
            inside = np.zeros((len(xs), len(z)), bool)
            for k in range(shape.count):
                dxy = (xs - c[k, 0]) ** 2 + (ys - c[k, 1]) ** 2
                inside |= dxy + (z[None, :] - c[k, 2]) ** 2 < r2[k]
            cnt = inside.sum(axis=1).astype(float)
            zs = inside @ z
            zz = inside @ (z * z)
            xs, ys = xs[:, 0], ys[:, 0]
            m0 += cnt.sum()
            m1 += [(xs * cnt).sum(), (ys * cnt).sum(), zs.sum()]
            m2 += np.array([[(xs * xs * cnt).sum(), (xs * ys * cnt).sum(), (xs * zs).sum()],
                            [0.0, (ys * ys * cnt).sum(), (ys * zs).sum()],
                            [0.0, 0.0, zz.sum()]]) + h * h / 12 * cnt.sum() * np.eye(3)  # fmt: skip
        scale = density * h**3
    m2 = np.triu(m2) + np.triu(m2, 1).T
    mass, first, second = scale * m0, scale * m1, scale * m2
    # back to the shape frame: x = x' + origin
    second = second + np.outer(first, origin) + np.outer(origin, first) + mass * np.outer(origin, origin)
    first = first + mass * origin
    return _finish(shape, mass, mass / density, first, second, h)


def mass_properties_exact(shape: MultisphereShape, density: float, tolerance: float = 1e-12):
    """Exact mass properties when no two members overlap (parallel-axis theorem).

    Each member contributes m_k = rho (4/3) pi r_k^3 and (2/5) m_k r_k^2 about its own centre.

    Parameters
    ----------
    shape : the body; touching members are allowed.
    density : [kg m-3].
    tolerance : overlap allowed, relative to the smaller radius of a pair.

    Raises
    ------
    ValueError if two members overlap by more than ``tolerance`` (then use :func:`mass_properties`).
    """
    c, r = shape.offsets, shape.radii
    for i in range(shape.count - 1):
        gap = np.linalg.norm(c[i + 1:] - c[i], axis=1) - r[i + 1:] - r[i]
        if np.any(gap < -tolerance * np.minimum(r[i + 1:], r[i])):
            j = i + 1 + int(np.argmin(gap))
            raise ValueError(f"members {i} and {j} overlap by {-gap.min():.3g} m: the exact "
                             "formula counts that volume twice; use mass_properties()")  # fmt: skip
    vol = 4.0 / 3.0 * np.pi * r**3
    m = density * vol
    first = (m[:, None] * c).sum(axis=0)
    second = np.einsum("k,ki,kj->ij", m, c, c) + np.eye(3) * (0.2 * m * r * r).sum()
    return _finish(shape, m.sum(), vol.sum(), first, second, 0.0)


def lens_volume(radius_1: float, radius_2: float, distance: float) -> float:
    """Volume [m3] shared by two spheres of radii R1, R2 [m] whose centres are ``distance`` apart.

    V = pi (R1 + R2 - d)^2 (d^2 + 2 d (R1 + R2) - 3 (R1 - R2)^2) / (12 d)  (physics.md §5.1);
    0 when d >= R1 + R2, the smaller sphere's volume when d <= |R1 - R2|.
    """
    r1, r2, d = float(radius_1), float(radius_2), float(distance)
    if d >= r1 + r2:
        return 0.0
    if d <= abs(r1 - r2):
        return 4.0 / 3.0 * math.pi * min(r1, r2) ** 3
    return math.pi * (r1 + r2 - d) ** 2 * (d * d + 2 * d * (r1 + r2) - 3 * (r1 - r2) ** 2) / (12 * d)


# ---------------------------------------------------------------------- quaternions
def normalise_quaternion(q) -> np.ndarray:
    """Unit quaternion(s) (..., 4) (w, x, y, z); raises ValueError on a zero quaternion."""
    q = np.asarray(q, float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("cannot normalise a zero quaternion")
    return q / n


def quaternion_conjugate(q) -> np.ndarray:
    """(w, -x, -y, -z): the inverse rotation of a unit quaternion."""
    return np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])


def quaternion_product(p, q) -> np.ndarray:
    """Hamilton product p q of (..., 4) quaternions (apply q first, then p)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    pw, pv = p[..., :1], p[..., 1:]
    qw, qv = q[..., :1], q[..., 1:]
    w = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    v = pw * qv + qw * pv + np.cross(pv, qv)
    return np.concatenate([w, v], axis=-1)


def quaternion_to_matrix(q) -> np.ndarray:
    """Rotation matrix (3, 3) R(q) of a quaternion (normalised first): v_w = R v_b."""
    w, x, y, z = normalise_quaternion(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def matrix_to_quaternion(matrix) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a proper rotation matrix (Shepperd's method).

    Raises ValueError if ``matrix`` is not orthonormal with determinant +1 (tolerance 1e-6).
    """
    m = np.asarray(matrix, float)
    if m.shape != (3, 3) or not np.allclose(m @ m.T, np.eye(3), atol=1e-6) or np.linalg.det(m) < 0:
        raise ValueError("matrix_to_quaternion needs a (3, 3) rotation matrix (orthonormal, det +1)")
    tr = np.trace(m)
    k = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i, j, l = (k - 1), k % 3, (k + 1) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[l, l])
        q = np.empty(4)
        q[0] = (m[l, j] - m[j, l]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + l] = (m[l, i] + m[i, l]) / s
    q = normalise_quaternion(q)
    return -q if q[0] < 0 else q


def rotate_vectors(q, vectors) -> np.ndarray:
    """Rotate (3,) or (n, 3) vectors by the unit quaternion q: v' = q (0, v) q* = R(q) v."""
    return np.asarray(vectors, float) @ quaternion_to_matrix(q).T
