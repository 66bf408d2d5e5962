"""Mass properties of rigid multisphere bodies (uniform density, union of the members).

:func:`mass_properties` integrates the *union* of a :class:`~dem.multisphere.MultisphereShape`
on a grid (physics.md §5.1: overlapping volume is counted once), finds the centre of mass, the
inertia tensor about it, the principal moments and axes, and the member offsets in the principal
body frame (:attr:`MassProperties.body_offsets`).  :func:`mass_properties_exact` is the closed
form (parallel-axis theorem) for members that do not overlap; :func:`lens_volume` is the volume
shared by two overlapping spheres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .quaternions import matrix_to_quaternion

if TYPE_CHECKING:
    from .multisphere import MultisphereShape

__all__ = ["MassProperties", "lens_volume", "mass_properties", "mass_properties_exact"]

_CHUNK = 1 << 19  # grid points x members handled per vectorised chunk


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
