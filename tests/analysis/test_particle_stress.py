"""Love-Weber particle stress (compression-positive) against hand values and the branch-vector
form of the assembly stress."""

import math

import numpy as np
import pytest

from dem.analysis.particle_stress import (
    assembly_stress,
    compressive_force,
    contact_arrays,
    most_compressive,
    particle_stress,
    principal_stresses,
    sphere_volumes,
)

R, F = 1e-3, 10.0


def pressed_pair(delta=1e-5, force=F):
    """Two spheres overlapping by delta along x, contact point at the origin; force on i = 0 is
    -force x (pushed away from j)."""
    pos = np.array([[-(R - delta / 2), 0, 0], [R - delta / 2, 0, 0]])
    return pos, dict(i=[0], j=[1], force=[[-force, 0, 0]], point=[[0.0, 0, 0]])


def test_two_spheres_pressed_along_x_give_positive_sigma_xx():
    """sigma_xx = (R - delta/2) F / V = 2.3754e6 Pa for both spheres, every other entry 0."""
    pos, arr = pressed_pair()
    s = particle_stress(pos, [R, R], **arr)
    expect = (R - 5e-6) * F / (4 / 3 * math.pi * R**3)
    assert expect == pytest.approx(2.3754e6, rel=1e-4)
    assert s[:, 0, 0] == pytest.approx([expect, expect], rel=1e-14)
    s[:, 0, 0] = 0
    assert np.abs(s).max() == 0.0
    assert compressive_force(pos, **arr) == pytest.approx([F, F], rel=1e-14)


def test_tensile_bond_gives_negative_stress_and_no_compressive_force():
    """A bond pulling the pair together (force on i = +F x, towards j): sigma_xx < 0."""
    pos, _ = pressed_pair(delta=0.0)
    arr = dict(bond_i=[0], bond_j=[1], bond_force=[[F, 0, 0]], bond_point=[[0.0, 0, 0]])
    s = particle_stress(pos, [R, R], **arr)
    assert s[:, 0, 0] == pytest.approx([-F * R / sphere_volumes(R)] * 2, rel=1e-14)
    assert compressive_force(pos, **arr).tolist() == [0.0, 0.0]


def test_column_between_walls_analytic(arrangements):
    """Six spheres between two walls, F along z: sigma_zz = 2 R F / V = 3 F / (2 pi R^2)
    = 2.3873e6 Pa in every sphere, sigma_1 along +-z, compressive force 2 F."""
    col = arrangements.column(6)
    s = particle_stress(col.positions, col.radii, **col.contacts)
    expect = 3 * F / (2 * math.pi * R**2)
    assert s[:, 2, 2] == pytest.approx(np.full(6, expect), rel=1e-13)
    s1, e1 = most_compressive(s)
    assert s1 == pytest.approx(np.full(6, expect), rel=1e-13)
    assert np.abs(e1[:, 2]) == pytest.approx(np.ones(6), abs=1e-12)
    assert compressive_force(col.positions, **col.contacts) == pytest.approx(np.full(6, 2 * F))


def test_hydrostatic_six_walls():
    """One sphere squeezed by 6 walls (F each, inward): sigma = 2 R F / V * identity."""
    normals = np.vstack([np.eye(3), -np.eye(3)])
    arr = dict(wall_particle=np.zeros(6, int), wall_force=F * normals, wall_point=-R * normals)
    s = particle_stress([[0.0, 0, 0]], [R], **arr)[0]
    assert s == pytest.approx(2 * R * F / sphere_volumes(R) * np.eye(3), rel=1e-13)
    w, _ = principal_stresses(s[None])
    assert w[0] == pytest.approx(np.full(3, 2 * R * F / sphere_volumes(R)), rel=1e-13)


def random_network(rng, n=30, k=80):
    pos = rng.uniform(-5e-3, 5e-3, (n, 3))
    i, j = rng.integers(0, n, k), rng.integers(0, n, k)
    keep = i != j
    i, j = i[keep], j[keep]
    t = rng.uniform(0.2, 0.8, i.size)[:, None]
    arr = dict(i=i, j=j, force=rng.normal(0, 1, (i.size, 3)), point=pos[i] * (1 - t) + pos[j] * t,
               wall_particle=np.arange(5), wall_force=rng.normal(0, 1, (5, 3)),
               wall_point=pos[:5] + rng.normal(0, 1e-3, (5, 3)))  # fmt: skip
    return pos, np.full(n, R), arr


def test_assembly_stress_equals_branch_vector_form():
    """Oracle: sum sigma_p V_p / V = (1/V) sym[sum_pairs (x_i - x_j) f_i + sum_walls (x_p - x_c) f]
    to 1e-12 on a random network (any force direction, any point on the segment)."""
    pos, rad, arr = random_network(np.random.default_rng(0))
    s = particle_stress(pos, rad, **arr)
    vol = 1e-6
    got = assembly_stress(s, sphere_volumes(rad), vol)
    m = np.einsum("ka,kb->ab", pos[arr["i"]] - pos[arr["j"]], arr["force"])
    m += np.einsum("ka,kb->ab", pos[:5] - arr["wall_point"], arr["wall_force"])
    ref = 0.5 * (m + m.T) / vol
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()
    half = assembly_stress(s, sphere_volumes(rad), vol, particles=np.arange(15))
    assert not np.allclose(half, got)


def test_rotation_invariance():
    """Rotating positions, forces and points by Q turns every sigma_p into Q sigma_p Q^T."""
    rng = np.random.default_rng(1)
    pos, rad, arr = random_network(rng)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    rot = {k: (np.asarray(v) @ q.T if k in ("force", "point", "wall_force", "wall_point") else v)
           for k, v in arr.items()}  # fmt: skip
    s = particle_stress(pos, rad, **arr)
    s_rot = particle_stress(pos @ q.T, rad, **rot)
    assert np.abs(s_rot - q @ s @ q.T).max() <= 1e-12 * np.abs(s).max()


def test_contact_arrays_reads_a_network_and_checks_lengths():
    from dem.contacts import ContactNetwork

    pos, arr = pressed_pair()
    e3, e = np.zeros((0, 3)), np.zeros(0, int)
    net = ContactNetwork(np.array([0]), np.array([1]), np.array(arr["force"], float),
                         np.array(arr["point"]), np.array([1e-5]), e, e, e3, e3, e, e, e3, e3)  # fmt: skip
    s = particle_stress(pos, [R, R], **contact_arrays(net))
    assert s[0, 0, 0] > 0
    with pytest.raises(ValueError, match="pairs: indices, forces and points must have the same length"):
        particle_stress(pos, [R, R], i=[0], j=[1], force=np.zeros((2, 3)), point=np.zeros((1, 3)))
