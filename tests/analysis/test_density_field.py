"""Voxel and coarse-grained solid-fraction fields against sphere volumes."""

import math

import numpy as np
import pytest

from dem.analysis import density_field as df

R = 1e-3


@pytest.fixture(scope="module")
def packing():
    """60 non-overlapping spheres (r 0.4-0.6 mm) inside the 6 mm cube [0, 6 mm]^3."""
    rng = np.random.default_rng(0)
    pts, rad = [], []
    while len(pts) < 60:
        r, p = rng.uniform(0.4e-3, 0.6e-3), rng.uniform(0.6e-3, 5.4e-3, 3)
        if all(np.linalg.norm(p - q) > r + s for q, s in zip(pts, rad, strict=True)):
            pts.append(p)
            rad.append(r)
    rad = np.array(rad)
    return np.array(pts), rad, float(np.sum(4 / 3 * math.pi * rad**3))


def test_single_sphere_centred_in_a_cell():
    """R = 1 mm in the middle of 3^3 cells of 2.5 mm, voxels R/20: the middle cell holds
    V / a^3 within 0.5 % (measured 0.12 %), every other cell is empty; a sphere covering the
    grid gives 1 everywhere."""
    a = 2.5e-3
    nu = df.cartesian_voxel_fraction([[1.5 * a] * 3], [R], (0, 0, 0), a, (3, 3, 3), voxel_size=R / 20)
    assert nu[1, 1, 1] * a**3 == pytest.approx(4 / 3 * math.pi * R**3, rel=5e-3)
    nu[1, 1, 1] = 0
    assert nu.max() == 0.0
    full = df.cartesian_voxel_fraction([[3.75e-3] * 3], [10e-3], (0, 0, 0), a, (3, 3, 3), voxel_size=R)
    assert full.min() == 1.0


def test_voxel_field_integrates_to_the_solid_volume(packing):
    """Default voxels (d_min / 10): sum nu_cell V_cell = sum V_i within 1 % (measured 0.07 %) on
    1 mm Cartesian cells, and within 1 % (measured 0.02 %) on 0.5 mm x 1 mm rings about x=y=3 mm."""
    x, r, v = packing
    nu = df.cartesian_voxel_fraction(x, r, (0, 0, 0), 1e-3, (6, 6, 6))
    assert nu.sum() * 1e-9 == pytest.approx(v, rel=0.01)
    ring = df.cylindrical_voxel_fraction(x, r, (3e-3, 3e-3), 0.0, 0.5e-3, 7, 1e-3, 6)
    area = math.pi * 0.25e-6 * (np.arange(1, 8) ** 2 - np.arange(7) ** 2)
    assert (ring * area[:, None] * 1e-3).sum() == pytest.approx(v, rel=0.01)


def test_voxels_count_the_union_of_overlapping_spheres():
    """Two R spheres at centre distance R: union 2 V - 5 pi R^3 / 12 within 1 % (measured 0.26 %),
    not 2 V (19 % more)."""
    off = np.array([0.0123e-3, 0.0371e-3, 0.0057e-3])  # off the voxel lattice
    x = np.array([[3e-3, 3e-3, 2.5e-3], [3e-3, 3e-3, 3.5e-3]]) + off
    nu = df.cartesian_voxel_fraction(x, [R, R], (0, 0, 0), 1e-3, (6, 6, 6), voxel_size=R / 10)
    union = 2 * (4 / 3 * math.pi * R**3) - 5 * math.pi * R**3 / 12
    assert nu.sum() * 1e-9 == pytest.approx(union, rel=0.01)


def test_gaussian_field_integrates_to_the_particle_volume(packing):
    """Cartesian grid of spacing w/2 covering the particles plus 3 w: sum nu dV = sum V_i within
    1e-3 (measured 2e-4); r-z rings of w/4 with 64 angles: within 1e-3 (measured 6e-4)."""
    x, r, v = packing
    w = 2 * r.mean()
    h, m = 0.5 * w, 3 * w + 0.5 * w
    n = int(np.ceil((6e-3 + 2 * m) / h))
    nu = df.cartesian_coarse_grained_fraction(x, r, (-m, -m, -m), h, (n, n, n))
    assert nu.sum() * h**3 == pytest.approx(v, rel=1e-3)
    h = 0.25 * w
    rmax = np.hypot(x[:, 0] - 3e-3, x[:, 1] - 3e-3).max() + 3 * w + h
    nr, nz = int(np.ceil(rmax / h)), int(np.ceil((6e-3 + 2 * m) / h))
    ring = df.cylindrical_coarse_grained_fraction(x, r, (3e-3, 3e-3), -m, h, nr, h, nz, n_theta=64)
    rc = (np.arange(nr) + 0.5) * h
    assert (ring * 2 * np.pi * rc[:, None] * h * h).sum() == pytest.approx(v, rel=1e-3)


def test_gaussian_kernel_value_and_truncation():
    """At the centre nu = V / ((2 pi w^2)^1.5 c), c = 0.970709 the truncated mass; zero beyond 3 w."""
    w = 2 * R
    c = math.erf(3 / math.sqrt(2)) - math.sqrt(2 / math.pi) * 3 * math.exp(-4.5)
    assert c == pytest.approx(0.970709, abs=1e-6)
    pts = [[0, 0, 0], [2.9 * w, 0, 0], [3.1 * w, 0, 0]]
    nu = df.coarse_grained_solid_fraction(pts, [[0.0, 0, 0]], [R])
    v = 4 / 3 * math.pi * R**3
    assert nu[0] == pytest.approx(v / ((2 * math.pi * w * w) ** 1.5 * c), rel=1e-12)
    assert nu[1] == pytest.approx(nu[0] * math.exp(-0.5 * 2.9**2), rel=1e-12)
    assert nu[2] == 0.0


def test_argument_checks():
    with pytest.raises(ValueError, match="radii must be > 0"):
        df.cartesian_voxel_fraction([[0, 0, 0]], [0.0], (0, 0, 0), 1e-3, (1, 1, 1))
    with pytest.raises(ValueError, match="shape must be integers >= 1"):
        df.cartesian_voxel_fraction([[0, 0, 0]], [R], (0, 0, 0), 1e-3, (0, 1, 1))
    with pytest.raises(ValueError, match="n_rings must be integers >= 1"):
        df.cylindrical_voxel_fraction([[0, 0, 0]], [R], (0, 0), 0.0, 1e-3, 2.5, 1e-3, 1)
    with pytest.raises(ValueError, match="radii must have one entry per position"):
        df.coarse_grained_solid_fraction([[0, 0, 0]], [[0, 0, 0], [1, 1, 1]], [R])
