"""Solid-fraction fields on regular grids (physics.md §8.4), Cartesian or cylindrical r-z.

* **Voxel** (robust with overlaps): cells are cut into voxels of edge <= ``voxel_size`` (default
  d_min / 10); a voxel is solid when its centre lies in any sphere (the union, so overlaps are
  not counted twice); cell fraction = solid voxels / voxels.  Cylindrical cells are rings about
  an axis parallel to z; a voxel belongs to the ring holding its centre.  Cost ~ one pass over
  all voxels of the grid.
* **Coarse-grained** (Goldhirsch 2010; Weinhart et al. 2012): nu(r) = sum_i V_i phi(r - r_i),
  Gaussian phi of width w (default the mean diameter), truncated at 3 w and renormalised to unit
  integral; cylindrical values are azimuthal means over ``n_theta`` points of each ring.

Lengths [m], volumes [m3], fractions [1].
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import erf

from ..jit import kernel
from ._checks import positive

CUTOFF = 3.0  # Gaussian truncation in widths
_GAUSS_NORM = erf(CUTOFF / math.sqrt(2.0)) - math.sqrt(2.0 / math.pi) * CUTOFF * math.exp(-CUTOFF**2 / 2)


@kernel
def _voxel_counts(pos, rad, lo, h, nz, cell_xy, ncz, mz, solid, total):
    """Add, per cell, the voxels (``total``) and the voxels whose centre lies in a sphere
    (``solid``).  Voxel (ix, iy, iz) is centred at lo + (k + 1/2) h; its cell is
    cell_xy[ix, iy] * ncz + iz // mz (cell_xy < 0: outside the grid).  Sweeps z-layers, keeping
    the spheres that cut the layer."""
    nx, ny = cell_xy.shape
    n = pos.shape[0]
    k0 = np.empty(n, np.int64)
    k1 = np.empty(n, np.int64)
    for s in range(n):
        k0[s] = math.ceil((pos[s, 2] - rad[s] - lo[2]) / h[2] - 0.5)
        k1[s] = math.floor((pos[s, 2] + rad[s] - lo[2]) / h[2] - 0.5)
    order = np.argsort(k0)
    active = np.empty(n, np.int64)
    layer = np.zeros((nx, ny), np.bool_)
    nact = 0
    ptr = 0
    for kz in range(nz):
        zc = lo[2] + (kz + 0.5) * h[2]
        while ptr < n and k0[order[ptr]] <= kz:
            active[nact] = order[ptr]
            nact += 1
            ptr += 1
        layer[:, :] = False
        m = 0
        for a in range(nact):
            s = active[a]
            if k1[s] < kz:
                continue
            active[m] = s
            m += 1
            rho2 = rad[s] ** 2 - (zc - pos[s, 2]) ** 2
            if rho2 < 0.0:
                continue
            rho = math.sqrt(rho2)
            ix0 = max(math.ceil((pos[s, 0] - rho - lo[0]) / h[0] - 0.5), 0)
            ix1 = min(math.floor((pos[s, 0] + rho - lo[0]) / h[0] - 0.5), nx - 1)
            for ix in range(ix0, ix1 + 1):
                c2 = rho2 - (lo[0] + (ix + 0.5) * h[0] - pos[s, 0]) ** 2
                if c2 < 0.0:
                    continue
                c = math.sqrt(c2)
                iy0 = max(math.ceil((pos[s, 1] - c - lo[1]) / h[1] - 0.5), 0)
                iy1 = min(math.floor((pos[s, 1] + c - lo[1]) / h[1] - 0.5), ny - 1)
                for iy in range(iy0, iy1 + 1):
                    layer[ix, iy] = True
        nact = m
        cz = kz // mz
        for ix in range(nx):
            for iy in range(ny):
                cxy = cell_xy[ix, iy]
                if cxy >= 0:
                    cell = cxy * ncz + cz
                    total[cell] += 1
                    if layer[ix, iy]:
                        solid[cell] += 1


def _spheres(positions, radii):
    x = np.ascontiguousarray(np.asarray(positions, dtype=float).reshape(-1, 3))
    r = np.ascontiguousarray(positive("radii", np.asarray(radii, dtype=float).reshape(-1)))
    if r.shape[0] != x.shape[0]:
        raise ValueError(f"radii must have one entry per position ({x.shape[0]}), got {r.shape[0]}")
    return x, r


def _counts(name, values):
    """Grid sizes as ints >= 1."""
    out = tuple(int(v) for v in np.atleast_1d(values))
    if any(v < 1 or v != w for v, w in zip(out, np.atleast_1d(values), strict=True)):
        raise ValueError(f"{name} must be integers >= 1, got {values!r}")
    return out


def _voxel_size(radii, voxel_size):
    return 0.2 * float(np.min(radii)) if voxel_size is None else float(positive("voxel_size", voxel_size))


def _run(x, r, lo, h, nz, cell_xy, ncz, mz, n_cells):
    solid = np.zeros(n_cells, np.int64)
    total = np.zeros(n_cells, np.int64)
    _voxel_counts(x, r, np.asarray(lo, float), np.asarray(h, float), int(nz),
                  np.ascontiguousarray(cell_xy, dtype=np.int64), int(ncz), int(mz), solid, total)  # fmt: skip
    return solid, total


def cartesian_voxel_fraction(positions, radii, lower, cell_size, shape, voxel_size=None) -> np.ndarray:
    """Voxel solid fraction ``shape`` (nx, ny, nz) of cells [lower + k a, lower + (k+1) a] with
    edge a = ``cell_size`` [m] (scalar or per axis); each cell holds ceil(a / voxel_size) voxels
    per axis (default voxel_size d_min / 10)."""
    x, r = _spheres(positions, radii)
    shape = _counts("shape", shape)
    if len(shape) != 3:
        raise ValueError(f"shape must have 3 entries, got {shape!r}")
    a = positive("cell_size", np.broadcast_to(np.asarray(cell_size, float), (3,)))
    m = np.ceil(a / _voxel_size(r, voxel_size) - 1e-9).astype(np.int64)
    nv = np.array(shape) * m
    ix, iy = np.meshgrid(np.arange(nv[0]) // m[0], np.arange(nv[1]) // m[1], indexing="ij")
    solid, total = _run(x, r, lower, a / m, nv[2], ix * shape[1] + iy, shape[2], m[2], int(np.prod(shape)))
    return (solid / total).reshape(shape)


def cylindrical_voxel_fraction(positions, radii, centre, z_lower, ring_width, n_rings, cell_height, n_layers,
                               voxel_size=None) -> np.ndarray:  # fmt: skip
    """Voxel solid fraction ``(n_rings, n_layers)`` of rings [k dr, (k+1) dr] about the vertical
    axis through ``centre`` (x, y) [m], in layers [z_lower + l dz, z_lower + (l+1) dz]."""
    x, r = _spheres(positions, radii)
    dr, dz = float(positive("ring_width", ring_width)), float(positive("cell_height", cell_height))
    (n_rings,), (n_layers,) = _counts("n_rings", n_rings), _counts("n_layers", n_layers)
    h = _voxel_size(r, voxel_size)
    outer = dr * n_rings
    nxy, mz = int(math.ceil(2 * outer / h - 1e-9)), int(math.ceil(dz / h - 1e-9))
    hxy = 2 * outer / nxy
    c = (np.arange(nxy) + 0.5) * hxy - outer
    ring = (np.hypot(*np.meshgrid(c, c, indexing="ij")) / dr).astype(np.int64)
    ring[ring >= n_rings] = -1
    lo = (centre[0] - outer, centre[1] - outer, z_lower)
    solid, total = _run(x, r, lo, (hxy, hxy, dz / mz), n_layers * mz, ring, n_layers, mz, n_rings * n_layers)
    return (solid / np.maximum(total, 1)).reshape(n_rings, n_layers)


def coarse_grained_solid_fraction(points, positions, radii, width=None, volumes=None) -> np.ndarray:
    """nu at ``points (m, 3)`` [1]: sum_i V_i phi(point - x_i), phi the Gaussian of ``width`` w
    [m] (default the mean diameter) truncated at 3 w and renormalised; V_i default 4/3 pi r^3."""
    x, r = _spheres(positions, radii)
    q = np.asarray(points, dtype=float).reshape(-1, 3)
    w = 2.0 * float(r.mean()) if width is None else float(positive("width", width))
    v = 4.0 / 3.0 * np.pi * r**3 if volumes is None else np.asarray(volumes, dtype=float).reshape(-1)
    pairs = cKDTree(q).sparse_distance_matrix(cKDTree(x), CUTOFF * w, output_type="ndarray")
    phi = np.exp(-0.5 * (pairs["v"] / w) ** 2) / ((2.0 * np.pi * w * w) ** 1.5 * _GAUSS_NORM)
    return np.bincount(pairs["i"], weights=v[pairs["j"]] * phi, minlength=q.shape[0])


def cell_centres(lower, cell_size, shape) -> np.ndarray:
    """Centres ``(nx, ny, nz, 3)`` [m] of the Cartesian cells of :func:`cartesian_voxel_fraction`."""
    a = np.broadcast_to(np.asarray(cell_size, float), (3,))
    axes = [lower[k] + (np.arange(int(shape[k])) + 0.5) * a[k] for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


def cartesian_coarse_grained_fraction(positions, radii, lower, cell_size, shape, width=None) -> np.ndarray:
    """Coarse-grained nu ``shape`` (nx, ny, nz) at the cell centres of :func:`cell_centres`."""
    q = cell_centres(lower, cell_size, shape)
    return coarse_grained_solid_fraction(q.reshape(-1, 3), positions, radii, width).reshape(q.shape[:3])


def cylindrical_coarse_grained_fraction(positions, radii, centre, z_lower, ring_width, n_rings, cell_height,
                                        n_layers, width=None, n_theta=32) -> np.ndarray:  # fmt: skip
    """Azimuthal mean of the coarse-grained nu ``(n_rings, n_layers)`` on the circles of radius
    (k + 1/2) dr at heights z_lower + (l + 1/2) dz, over ``n_theta`` equally spaced angles."""
    rc = (np.arange(n_rings) + 0.5) * ring_width
    zc = z_lower + (np.arange(n_layers) + 0.5) * cell_height
    th = 2 * np.pi * np.arange(n_theta) / n_theta
    rr, zz, tt = np.meshgrid(rc, zc, th, indexing="ij")
    q = np.stack([centre[0] + rr * np.cos(tt), centre[1] + rr * np.sin(tt), zz], axis=-1)
    nu = coarse_grained_solid_fraction(q.reshape(-1, 3), positions, radii, width)
    return nu.reshape(rr.shape).mean(axis=2)
