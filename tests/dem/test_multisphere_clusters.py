"""Clusters of rigid multisphere primaries: solid fraction by union volume, no overlap between
bodies, inside the outer shape, bonds vs brute force, the member-position identity, seeds,
materials, mixed shapes and the errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.mass_properties import mass_properties
from dem.multisphere import MultisphereShape
from dem.multisphere_clusters import MultisphereCluster, build_multisphere_cluster
from dem.quaternions import quaternion_product, quaternion_to_matrix

R = 25e-6  # [m] member radius
PRIMARIES = {
    "dual": MultisphereShape.dual(R),
    "quad": MultisphereShape.quad(R),
    "spheroid": MultisphereShape.spheroid(aspect_ratio=2.0, equatorial_radius=R, n_spheres=5),
}
OUTERS = {"sphere": dict(shape="sphere", outer_size=7 * R), "cube": dict(shape="cube", outer_size=12 * R)}
TARGET = 0.42  # reachable for every seed tried up to 0.46 (quad) to 0.56 (spheroid)
OVERLAP_TOL = 1e-4  # the builder's default, relative to the smaller radius
CASES = [(p, o) for p in PRIMARIES for o in OUTERS]


def outer_volume_and_excess(outer, x, r):
    """Independent geometry: volume [m3] and how far each member sticks out [m]."""
    size = outer["outer_size"]
    if outer["shape"] == "sphere":
        return 4 / 3 * math.pi * size**3, np.linalg.norm(x, axis=1) + r - size
    return size**3, (np.abs(x) + r[:, None] - size / 2).max(axis=1)


def brute_force(cl: MultisphereCluster):
    """Surface gaps (n, n) [m] and the set of bondable pairs (different bodies, gap < tolerance)."""
    x, r = cl.positions, cl.radii
    gap = np.linalg.norm(x[:, None] - x[None], axis=2) - r[:, None] - r[None]
    other = cl.body[:, None] != cl.body[None]
    i, j = np.nonzero(np.triu((gap < cl.gap_tolerance) & other, 1))
    return gap, other, set(zip(i.tolist(), j.tolist(), strict=True))


@pytest.fixture(scope="module")
def built():
    return {(p, o): build_multisphere_cluster(PRIMARIES[p], **OUTERS[o], target_solid_fraction=TARGET,
                                              seed=11) for p, o in CASES}  # fmt: skip


@pytest.mark.parametrize("primary, outer", CASES)
def test_solid_fraction_by_union_volume(built, primary, outer):
    """n v_union / V within half a body's volume of the target; v_union from one mass_properties call."""
    cl, shape = built[primary, outer], PRIMARIES[primary]
    vol, _ = outer_volume_and_excess(OUTERS[outer], cl.positions, cl.radii)
    v_union = mass_properties(shape, 1.0, 40).volume
    assert cl.shape_properties[0].volume == v_union
    nb = cl.body_count
    phi = nb * v_union / vol
    assert abs(phi - TARGET) <= 0.5 * v_union / vol  # one body is ~1-2.5 % of the shape here
    rep = cl.report()
    assert rep["solid_fraction"] == pytest.approx(phi, rel=1e-12)
    assert rep["body_count"] == nb and rep["member_count"] == nb * shape.count
    assert 30 <= nb <= 150
    v_members = np.sum(4 / 3 * math.pi * shape.radii**3)
    if primary == "spheroid":  # overlapping members: the union is smaller than the sum
        assert v_union < 0.9 * v_members
    else:
        assert v_union == pytest.approx(v_members, rel=1e-3)


@pytest.mark.parametrize("primary, outer", CASES)
def test_no_overlap_inside_and_bonds(built, primary, outer):
    cl = built[primary, outer]
    gap, other, pairs = brute_force(cl)
    rmin = np.minimum.outer(cl.radii, cl.radii)
    assert np.max((-gap / rmin)[other]) <= OVERLAP_TOL, "members of different bodies overlap"
    assert cl.report()["max_overlap_ratio"] <= OVERLAP_TOL
    _, excess = outer_volume_and_excess(OUTERS[outer], cl.positions, cl.radii)
    assert excess.max() <= OVERLAP_TOL * cl.radii.min(), "a member sticks out of the outer shape"
    b = cl.bonds
    assert b.shape[1] == 2 and np.all(b[:, 0] < b[:, 1])
    assert np.all(cl.body[b[:, 0]] != cl.body[b[:, 1]])
    assert np.all(gap[b[:, 0], b[:, 1]] < cl.gap_tolerance)
    assert set(map(tuple, b.tolist())) == pairs and len(b) == len(pairs)
    rep = cl.report()
    assert rep["bond_count"] == len(b)
    assert rep["mean_bonds_per_body"] == pytest.approx(2 * len(b) / cl.body_count)
    assert rep["isolated_bodies"] == cl.body_count - len(np.unique(cl.body[b]))
    assert rep["mean_bonds_per_body"] > 4.0  # a connected packing


@pytest.mark.parametrize("primary, outer", CASES)
def test_member_positions_follow_body_frames(built, primary, outer):
    """x_member = body_centres[b] + R(q_b) @ principal offset k, members of a body contiguous."""
    cl, shape = built[primary, outer], PRIMARIES[primary]
    props = cl.shape_properties[0]
    assert len(cl.shapes) == 1 and cl.shapes[0] is shape and np.all(cl.body_shape == 0)
    k = shape.count
    np.testing.assert_array_equal(cl.body, np.repeat(np.arange(cl.body_count), k))
    q = cl.body_quaternions
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=0, atol=1e-15)
    assert np.all(q[:, 0] >= 0)
    for b in range(cl.body_count):
        rot = quaternion_to_matrix(q[b])
        expect = cl.body_centres[b] + props.body_offsets @ rot.T
        np.testing.assert_allclose(cl.positions[b * k:(b + 1) * k], expect, rtol=0, atol=1e-12 * R)
        np.testing.assert_array_equal(cl.radii[b * k:(b + 1) * k], props.radii)
    # the centres are centres of mass: principal offsets sum to zero (equal members)
    if primary != "spheroid":
        np.testing.assert_allclose(props.body_offsets.sum(axis=0), 0.0, atol=1e-9 * R)
    np.testing.assert_array_equal(cl.material, cl.body_material[cl.body])


def test_reproducible_from_seed():
    kw = dict(primary=PRIMARIES["dual"], **OUTERS["sphere"], target_solid_fraction=TARGET)
    a = build_multisphere_cluster(**kw, seed=5)
    b = build_multisphere_cluster(**kw, seed=5)
    c = build_multisphere_cluster(**kw, seed=6)
    for name in ("body_centres", "body_quaternions", "positions", "bonds", "body_material", "material"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.body_count == c.body_count  # the count is set by the target, not the seed
    assert not np.allclose(a.body_centres, c.body_centres)
    assert not np.allclose(a.body_quaternions, c.body_quaternions)


def test_materials_per_body():
    cl = build_multisphere_cluster(PRIMARIES["quad"], **OUTERS["cube"], target_solid_fraction=0.4,
                                   materials=(2, 5), material_fractions=(0.7, 0.3), seed=3)  # fmt: skip
    counts = cl.report()["material_counts"]
    assert set(counts) == {2, 5} and sum(counts.values()) == cl.body_count
    assert abs(counts[2] / cl.body_count - 0.7) <= 1 / cl.body_count
    np.testing.assert_array_equal(cl.material, cl.body_material[cl.body])
    with pytest.raises(ValueError, match="material_fractions"):
        build_multisphere_cluster(PRIMARIES["dual"], **OUTERS["sphere"], target_solid_fraction=0.3,
                                  materials=(0, 1), material_fractions=(0.5, 0.6))  # fmt: skip


def test_mixed_shapes():
    shapes = [PRIMARIES["dual"], PRIMARIES["quad"]]
    cl = build_multisphere_cluster(shapes, **OUTERS["cube"], target_solid_fraction=0.4,
                                   shape_fractions=(0.6, 0.4), seed=2)  # fmt: skip
    assert cl.shapes == shapes
    n_shape = np.bincount(cl.body_shape, minlength=2)
    assert abs(n_shape[0] / cl.body_count - 0.6) <= 1 / cl.body_count
    vol = OUTERS["cube"]["outer_size"] ** 3
    v = np.array([p.volume for p in cl.shape_properties])
    assert abs(n_shape @ v / vol - 0.4) <= 0.5 * v.max() / vol
    start = np.concatenate([[0], np.cumsum([shapes[s].count for s in cl.body_shape])])
    for b, s in enumerate(cl.body_shape):
        rot = quaternion_to_matrix(cl.body_quaternions[b])
        expect = cl.body_centres[b] + cl.shape_properties[s].body_offsets @ rot.T
        np.testing.assert_allclose(cl.positions[start[b]:start[b + 1]], expect, rtol=0, atol=1e-12 * R)
        assert np.all(cl.body[start[b]:start[b + 1]] == b)
    gap, other, pairs = brute_force(cl)
    assert np.max((-gap / R)[other]) <= OVERLAP_TOL
    assert set(map(tuple, cl.bonds.tolist())) == pairs


@pytest.mark.parametrize("kind, extra", [("cylinder", dict(aspect_ratio=1.0)), ("rhombohedron", {})])
def test_other_outer_shapes(kind, extra):
    cl = build_multisphere_cluster(PRIMARIES["dual"], kind, 7 * R if kind == "cylinder" else 12 * R,
                                   target_solid_fraction=0.4, seed=4, **extra)  # fmt: skip
    assert np.max(cl.outer.excess(cl.positions, cl.radii)) <= OVERLAP_TOL * R
    gap, other, _ = brute_force(cl)
    assert np.max((-gap / R)[other]) <= OVERLAP_TOL
    assert abs(cl.report()["solid_fraction"] - 0.4) <= 0.5 * cl.shape_properties[0].volume / cl.outer.volume


def test_unreachable_target_raises():
    kw = dict(primary=PRIMARIES["quad"], **OUTERS["sphere"])
    with pytest.raises(ValueError, match=r"target_solid_fraction 0\.8 is outside \(0, 0\.74\]"):
        build_multisphere_cluster(**kw, target_solid_fraction=0.8)
    with pytest.raises(ValueError, match="target_solid_fraction"):
        build_multisphere_cluster(**kw, target_solid_fraction=0.0)
    with pytest.raises(ValueError, match=r"target_solid_fraction 0\.65 could not be reached"):
        build_multisphere_cluster(**kw, target_solid_fraction=0.65, max_iterations=1500)
    with pytest.raises(ValueError, match="does not fit"):
        build_multisphere_cluster(PRIMARIES["spheroid"], "sphere", 1.5 * R, target_solid_fraction=0.1)
    with pytest.raises(ValueError, match="primary"):
        build_multisphere_cluster([], **OUTERS["sphere"])
    with pytest.raises(ValueError, match="shape_fractions"):
        build_multisphere_cluster([PRIMARIES["dual"]] * 2, **OUTERS["sphere"], shape_fractions=(1.0,))


def test_body_loads_are_the_energy_gradient():
    """Oracle: relaxation forces and torques (member offsets as lever arms) vs central differences
    of the harmonic overlap + wall energy, moving or turning one body at a time."""
    from dem.multisphere_clusters import _body_loads
    from dem.outer_shapes import OuterShape
    from dem.quaternions import random_quaternions, rotation_vector_to_quaternion

    outer, inflate = OuterShape("sphere", 3.5 * R), 0.01
    props = mass_properties(PRIMARIES["quad"], 1.0, 20)
    nb, k = 3, 4
    body = np.repeat(np.arange(nb), k)
    offsets, r = np.tile(props.body_offsets, (nb, 1)), np.tile(props.radii, nb)
    rng = np.random.default_rng(8)
    centres = np.array([[-1.2, 0, 0], [1.2, 0.3, 0], [0.2, 1.8, 0.4]]) * R
    quats = random_quaternions(rng, nb)
    i, j = np.triu_indices(nb * k, 1)
    pairs = np.column_stack([i, j])[body[i] != body[j]]

    def energy(c, q):
        x = c[body] + np.einsum("nij,nj->ni", quaternion_to_matrix(q)[body], offsets)
        over = np.maximum((r[pairs[:, 0]] + r[pairs[:, 1]]) * (1 + inflate)
                          - np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1), 0)  # fmt: skip
        wall = outer.project(x, r * (1 + inflate)) - x
        return 0.5 * np.sum(over**2) + 0.5 * np.sum(wall**2)

    x = centres[body] + np.einsum("nij,nj->ni", quaternion_to_matrix(quats)[body], offsets)
    force, torque, worst = _body_loads(outer, x, x - centres[body], r, body, nb, pairs, inflate)
    assert worst > 0.05 and outer.excess(x, r).max() > 0.1 * R  # pairs and the wall both push
    assert np.abs(torque).max() > 0.05 * R * np.abs(force).max()
    eps = 1e-4 * R
    for b in range(nb):
        for d in range(3):
            step = np.zeros((nb, 3))
            step[b, d] = eps
            dfdx = (energy(centres + step, quats) - energy(centres - step, quats)) / (2 * eps)
            turn = [rotation_vector_to_quaternion(s * step[b] / R) for s in (1, -1)]
            q_plus, q_minus = quats.copy(), quats.copy()
            q_plus[b] = quaternion_product(turn[0], quats[b])
            q_minus[b] = quaternion_product(turn[1], quats[b])
            dfdt = (energy(centres, q_plus) - energy(centres, q_minus)) / (2 * eps / R)
            assert -dfdx == pytest.approx(force[b, d], rel=1e-5, abs=1e-9 * R)
            assert -dfdt == pytest.approx(torque[b, d], rel=1e-5, abs=1e-9 * R * R)
