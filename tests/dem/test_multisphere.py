"""Multisphere mass properties (analytic and convergence) and the quaternion helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.multisphere import (
    MultisphereShape,
    lens_volume,
    mass_properties,
    mass_properties_exact,
    matrix_to_quaternion,
    normalise_quaternion,
    quaternion_conjugate,
    quaternion_product,
    quaternion_to_matrix,
    rotate_vectors,
)

RHO = 1500.0  # [kg m-3]
R = 25e-6  # [m]


def sphere_mass(r, rho=RHO):
    return rho * 4.0 / 3.0 * math.pi * r**3


@pytest.mark.parametrize("method, tol_v, tol_i", [("columns", 5e-4, 1.5e-3), ("voxel", 5e-4, 1.5e-3)])
def test_one_sphere_body(method, tol_v, tol_i):
    """Mass and I = 0.4 M R^2 (isotropic) at resolution 40, stated accuracy 1.8e-4 / 7.2e-4."""
    offset = np.array([1.0, -2.0, 0.5]) * R
    mp = mass_properties(MultisphereShape([offset], [R]), RHO, resolution=40, method=method)
    m = sphere_mass(R)
    assert mp.mass == pytest.approx(m, rel=tol_v)
    assert mp.volume == pytest.approx(m / RHO, rel=tol_v)
    np.testing.assert_allclose(mp.center_of_mass, offset, atol=1e-6 * R)
    np.testing.assert_allclose(mp.principal_moments, 0.4 * m * R * R, rtol=tol_i)
    off_diag = mp.inertia_tensor - np.diag(np.diag(mp.inertia_tensor))
    assert np.abs(off_diag).max() < 1e-9 * 0.4 * m * R * R
    np.testing.assert_allclose(mp.body_offsets, 0.0, atol=1e-6 * R)


def test_one_sphere_exact():
    mp = mass_properties_exact(MultisphereShape([[3 * R, 0, 0]], [R]), RHO)
    m = sphere_mass(R)
    assert mp.mass == pytest.approx(m, rel=1e-14)
    np.testing.assert_allclose(mp.principal_moments, 0.4 * m * R * R, rtol=1e-12)
    np.testing.assert_allclose(mp.center_of_mass, [3 * R, 0, 0], rtol=1e-14)


def test_dual_touching_matches_parallel_axis():
    """Two touching spheres: I_axis = 2 (0.4 m r^2), I_perp = 2 (0.4 m r^2 + m r^2)."""
    shape = MultisphereShape.dual(R, overlap_ratio=0.0)
    m = sphere_mass(R)
    analytic = np.array([0.8, 2.8, 2.8]) * m * R * R
    exact = mass_properties_exact(shape, RHO)
    assert exact.mass == pytest.approx(2 * m, rel=1e-14)
    np.testing.assert_allclose(exact.principal_moments, analytic, rtol=1e-12)
    np.testing.assert_allclose(np.abs(exact.principal_axes[:, 0]), [1, 0, 0], atol=1e-12)
    grid = mass_properties(shape, RHO, resolution=40)
    assert grid.mass == pytest.approx(2 * m, rel=5e-4)
    np.testing.assert_allclose(grid.principal_moments, analytic, rtol=1e-3)
    np.testing.assert_allclose(grid.center_of_mass, 0.0, atol=1e-6 * R)


def test_exact_refuses_overlap():
    with pytest.raises(ValueError, match="overlap"):
        mass_properties_exact(MultisphereShape.dual(R, overlap_ratio=0.2), RHO)


def test_lens_volume_limits():
    v = 4.0 / 3.0 * math.pi * R**3
    assert lens_volume(R, R, 2 * R) == 0.0
    assert lens_volume(R, R, 3 * R) == 0.0
    assert lens_volume(R, R, 1e-9 * R) == pytest.approx(v, rel=1e-8)
    assert lens_volume(R, 0.5 * R, 0.2 * R) == pytest.approx(v / 8, rel=1e-14)  # small one inside
    # equal spheres: two caps of height h = R - d/2, each pi h^2 (3R - h) / 3
    d = 1.2 * R
    h = R - d / 2
    assert lens_volume(R, R, d) == pytest.approx(2 * math.pi * h * h * (3 * R - h) / 3, rel=1e-12)


@pytest.mark.parametrize("radii", [(R, R), (R, 0.6 * R)])
def test_overlapping_dual_volume_converges(radii):
    """Union volume = V1 + V2 - lens; the error shrinks every time the resolution doubles."""
    r1, r2 = radii
    d = 0.7 * (r1 + r2)
    shape = MultisphereShape.from_list([((0, 0, 0), r1), ((d, 0, 0), r2)])
    exact = 4.0 / 3.0 * math.pi * (r1**3 + r2**3) - lens_volume(r1, r2, d)
    errors = [abs(mass_properties(shape, RHO, res).volume / exact - 1) for res in (10, 20, 40)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 5e-4
    assert errors[2] < errors[0] / 4


def test_voxel_and_columns_agree():
    shape = MultisphereShape.triple(R, overlap_ratio=0.3)
    a = mass_properties(shape, RHO, 40, method="columns")
    b = mass_properties(shape, RHO, 40, method="voxel")
    assert a.mass == pytest.approx(b.mass, rel=1e-3)
    np.testing.assert_allclose(a.principal_moments, b.principal_moments, rtol=2e-3)


@pytest.mark.parametrize("overlap", [0.0, 0.2])
def test_quad_moments_equal(overlap):
    """A regular tetrahedron of spheres has an isotropic inertia tensor."""
    shape = MultisphereShape.quad(R, overlap_ratio=overlap)
    mp = mass_properties(shape, RHO, 40)
    assert np.ptp(mp.principal_moments) < 5e-4 * mp.principal_moments.mean()  # measured 1e-4
    if overlap == 0.0:
        ex = mass_properties_exact(shape, RHO)
        assert np.ptp(ex.principal_moments) < 1e-12 * ex.principal_moments.mean()
        np.testing.assert_allclose(mp.principal_moments, ex.principal_moments, rtol=1e-3)


def test_triple_is_planar_and_symmetric():
    shape = MultisphereShape.triple(R, overlap_ratio=0.1)
    d = np.linalg.norm(shape.offsets[:, None] - shape.offsets[None], axis=2)
    np.testing.assert_allclose(d[np.triu_indices(3, 1)], 1.8 * R, rtol=1e-12)
    mp = mass_properties(shape, RHO, 40)
    i1, i2, i3 = mp.principal_moments
    assert i2 - i1 < 5e-4 * i1  # in-plane moments equal (3-fold axis), measured 5e-5
    assert i3 > 1.2 * i2
    np.testing.assert_allclose(np.abs(mp.principal_axes[:, 2]), [0, 0, 1], atol=1e-9)
    touching = MultisphereShape.triple(R, overlap_ratio=0.0)
    np.testing.assert_allclose(mass_properties(touching, RHO, 40).principal_moments,
                               mass_properties_exact(touching, RHO).principal_moments, rtol=1e-3)  # fmt: skip


def test_principal_axes_orthonormal_right_handed():
    rng = np.random.default_rng(3)
    shape = MultisphereShape(rng.normal(scale=R, size=(5, 3)), rng.uniform(0.6 * R, R, 5))
    mp = mass_properties(shape, RHO, 15)
    q = mp.principal_axes
    np.testing.assert_allclose(q.T @ q, np.eye(3), atol=1e-12)
    assert np.linalg.det(q) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(q @ np.diag(mp.principal_moments) @ q.T, mp.inertia_tensor,
                               atol=1e-12 * mp.principal_moments.max())  # fmt: skip
    np.testing.assert_allclose(mp.body_offsets @ q.T + mp.center_of_mass, shape.offsets, atol=1e-15)
    np.testing.assert_allclose(quaternion_to_matrix(mp.orientation), q, atol=1e-12)
    assert np.all(np.diff(mp.principal_moments) >= 0)


def test_spheroid_members_follow_ellipse_and_stay_inside():
    a, b = 3 * R, R
    shape = MultisphereShape.spheroid((a, b), n_spheres=5)
    z, r = shape.offsets[:, 2], shape.radii
    np.testing.assert_allclose(z**2 / (a * a - b * b) + r**2 / (b * b), 1.0, rtol=1e-12)
    assert (z + r).max() == pytest.approx(a, rel=1e-12)
    assert r.max() == pytest.approx(b, rel=1e-12)
    u = np.random.default_rng(0).normal(size=(2000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    for c, rk in zip(shape.offsets, r, strict=True):
        p = c + rk * u
        assert np.max((p[:, 0] ** 2 + p[:, 1] ** 2) / b**2 + p[:, 2] ** 2 / a**2) <= 1 + 1e-9
    same = MultisphereShape.spheroid(aspect_ratio=3.0, equatorial_radius=R, n_spheres=5)
    np.testing.assert_allclose(same.radii, r, rtol=1e-14)
    assert MultisphereShape.spheroid((R, R), 4).count == 1


@pytest.mark.parametrize("bad", [dict(overlap_ratio=1.0), dict(overlap_ratio=-0.1), dict(radius=0.0)])
def test_constructor_errors(bad):
    with pytest.raises(ValueError):
        MultisphereShape.dual(**{"radius": R, **bad})


def test_shape_validation():
    with pytest.raises(ValueError):
        MultisphereShape([[0, 0, 0]], [-R])
    with pytest.raises(ValueError):
        MultisphereShape([[0, 0, 0], [1, 0, 0]], [R])
    with pytest.raises(ValueError):
        MultisphereShape.spheroid((R, 2 * R), 3)  # oblate
    arr = MultisphereShape.from_list(np.array([[0, 0, 0, R], [R, 0, 0, R]]))
    assert arr.count == 2 and arr.radii[1] == R


def _random_unit_quaternions(n, seed=1):
    return normalise_quaternion(np.random.default_rng(seed).normal(size=(n, 4)))


def test_quaternion_round_trips():
    for q in _random_unit_quaternions(50):
        m = quaternion_to_matrix(q)
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(m) == pytest.approx(1.0, abs=1e-13)
        back = matrix_to_quaternion(m)
        np.testing.assert_allclose(back, q if q[0] >= 0 else -q, atol=1e-13)
    for angle in (0.0, math.pi):  # the branches of Shepperd's method
        for axis in np.eye(3):
            q = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
            np.testing.assert_allclose(quaternion_to_matrix(matrix_to_quaternion(quaternion_to_matrix(q))),
                                       quaternion_to_matrix(q), atol=1e-14)  # fmt: skip


def test_quaternion_rotation_and_product():
    p, q = _random_unit_quaternions(2, seed=7)
    v = np.random.default_rng(2).normal(size=(4, 3))
    sandwich = [quaternion_product(quaternion_product(q, np.r_[0.0, w]), quaternion_conjugate(q))[1:]
                for w in v]  # fmt: skip
    np.testing.assert_allclose(rotate_vectors(q, v), sandwich, atol=1e-14)
    np.testing.assert_allclose(quaternion_to_matrix(quaternion_product(p, q)),
                               quaternion_to_matrix(p) @ quaternion_to_matrix(q), atol=1e-14)  # fmt: skip
    # 90 degrees about z takes x to y
    qz = np.array([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
    np.testing.assert_allclose(rotate_vectors(qz, [1.0, 0, 0]), [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(normalise_quaternion([2.0, 0, 0, 0])), 1.0)
    with pytest.raises(ValueError):
        normalise_quaternion([0.0, 0, 0, 0])
    with pytest.raises(ValueError):
        matrix_to_quaternion(np.diag([1.0, 1.0, -1.0]))
