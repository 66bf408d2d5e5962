"""Cluster builder: inside the outer shape, solid fraction, no overlaps, bonds vs brute force,
reproducibility, material fractions and the achievable-range error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.clusters import (
    DEFAULT_CLUSTER_RADIUS,
    DEFAULT_PRIMARY_RADIUS,
    OuterShape,
    build_cluster,
    find_bonds,
)

R = DEFAULT_PRIMARY_RADIUS  # [m]
ANGLE = math.radians(70.0)
# sizes with wall share r S / V = 0.5 (a sphere of 6 primary radii), ~100-250 primaries
CASES = {
    "sphere": dict(shape="sphere", outer_size=6 * R),
    "cylinder": dict(shape="cylinder", outer_size=6 * R, aspect_ratio=1.0),
    "cube": dict(shape="cube", outer_size=12 * R),
    "rhombohedron": dict(shape="rhombohedron", outer_size=12 * R / math.sqrt(1 - 3 * math.cos(ANGLE) ** 2
                         + 2 * math.cos(ANGLE) ** 3) * math.sin(ANGLE), angle=ANGLE),
}  # fmt: skip
TARGET = 0.50


def rhombohedron_edges(a, t):
    """Edge vectors (columns) with |a_i| = a, every pair at angle t, a1 on x, a2 in the xy plane."""
    c, s = math.cos(t), math.sin(t)
    a3 = np.array([c, (c - c * c) / s, 0.0])
    a3[2] = math.sqrt(1 - a3[0] ** 2 - a3[1] ** 2)
    return a * np.column_stack([[1, 0, 0], [c, s, 0], a3])


def outer_volume_and_excess(case, x, r):
    """Independent geometry: volume [m3] and how far each primary sticks out [m]."""
    size = case["outer_size"]
    if case["shape"] == "sphere":
        return 4 / 3 * math.pi * size**3, np.linalg.norm(x, axis=1) + r - size
    if case["shape"] == "cylinder":
        h = 2 * size * case["aspect_ratio"]
        rad = np.hypot(x[:, 0], x[:, 1]) + r - size
        return math.pi * size**2 * h, np.maximum(rad, np.abs(x[:, 2]) + r - h / 2)
    e = np.eye(3) * size if case["shape"] == "cube" else rhombohedron_edges(size, case["angle"])
    vol = abs(np.linalg.det(e))
    out = np.full(len(r), -np.inf)
    for i in range(3):
        n = np.cross(e[:, (i + 1) % 3], e[:, (i + 2) % 3])
        n /= np.linalg.norm(n)
        half = 0.5 * abs(n @ e[:, i])
        out = np.maximum(out, np.abs(x @ n) + r - half)
    return vol, out


def brute_force_bonds(x, r, tol):
    d = np.linalg.norm(x[:, None] - x[None], axis=2) - r[:, None] - r[None]
    i, j = np.nonzero(np.triu(d < tol, 1))
    return set(zip(i.tolist(), j.tolist(), strict=True)), d


@pytest.fixture(scope="module")
def built():
    return {k: build_cluster(**c, target_solid_fraction=TARGET, seed=11) for k, c in CASES.items()}


@pytest.mark.parametrize("name", list(CASES))
def test_cluster_geometry(built, name):
    cl, case = built[name], CASES[name]
    x, r = cl.positions, cl.radii
    vol, excess = outer_volume_and_excess(case, x, r)
    assert np.all(excess <= 1e-9 * case["outer_size"]), "a primary sticks out of the outer shape"
    assert cl.outer.volume == pytest.approx(vol, rel=1e-12)
    phi = np.sum(4 / 3 * math.pi * r**3) / vol
    assert abs(phi - TARGET) <= 0.02
    rep = cl.report()
    assert rep["solid_fraction"] == pytest.approx(phi, rel=1e-12)
    assert rep["primary_count"] == len(r) > 50
    pairs, gap = brute_force_bonds(x, r, cl.gap_tolerance)
    overlap = -gap[np.triu_indices(len(r), 1)] / np.minimum.outer(r, r)[np.triu_indices(len(r), 1)]
    assert overlap.max() <= 1e-3, "primaries overlap"
    assert np.all(cl.bonds[:, 0] < cl.bonds[:, 1])
    assert set(map(tuple, cl.bonds.tolist())) == pairs
    assert rep["bond_count"] == len(pairs)
    assert rep["mean_coordination"] == pytest.approx(2 * len(pairs) / len(r))
    assert rep["mean_coordination"] > 3.0  # a connected random packing, not a gas
    ext = np.ptp(np.vstack([x + r[:, None], x - r[:, None]]), axis=0)
    np.testing.assert_allclose(rep["extents_m"], ext)


def test_rhombohedron_convention():
    o = OuterShape("rhombohedron", 1.0, angle=ANGLE)
    e = o.edges()
    np.testing.assert_allclose(np.linalg.norm(e, axis=0), 1.0, rtol=1e-14)
    cosines = (e.T @ e)[np.triu_indices(3, 1)]
    np.testing.assert_allclose(cosines, math.cos(ANGLE), atol=1e-14)
    np.testing.assert_allclose(e, rhombohedron_edges(1.0, ANGLE), atol=1e-14)


def test_reproducible_from_seed():
    case = CASES["sphere"]
    a = build_cluster(**case, target_solid_fraction=TARGET, seed=5)
    b = build_cluster(**case, target_solid_fraction=TARGET, seed=5)
    c = build_cluster(**case, target_solid_fraction=TARGET, seed=6)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.bonds, b.bonds)
    np.testing.assert_array_equal(a.material, b.material)
    assert a.positions.shape != c.positions.shape or not np.allclose(a.positions, c.positions)


def test_material_fractions():
    fractions = (0.5, 0.3, 0.2)
    cl = build_cluster(**CASES["cube"], target_solid_fraction=TARGET, materials=(2, 5, 7),
                       material_fractions=fractions, seed=3)  # fmt: skip
    n = len(cl.radii)
    counts = cl.report()["material_counts"]
    assert set(counts) == {2, 5, 7} and sum(counts.values()) == n
    for tag, f in zip((2, 5, 7), fractions, strict=True):
        assert abs(counts[tag] / n - f) <= 1.0 / n
    # spatially mixed: each material has primaries on both sides of every coordinate plane
    for tag in (2, 5, 7):
        sel = cl.positions[cl.material == tag]
        assert np.all(sel.min(axis=0) < 0) and np.all(sel.max(axis=0) > 0)
    with pytest.raises(ValueError, match="material_fractions"):
        build_cluster(**CASES["sphere"], target_solid_fraction=0.3, materials=(0, 1),
                      material_fractions=(0.5, 0.6))  # fmt: skip


def test_size_distribution():
    cl = build_cluster(**CASES["sphere"], primary_radius=(0.8 * R, 1.2 * R), target_solid_fraction=0.4,
                       seed=2)  # fmt: skip
    r = cl.radii
    assert r.min() >= 0.8 * R and r.max() <= 1.2 * R and np.ptp(r) > 0.2 * R
    assert abs(cl.report()["solid_fraction"] - 0.4) <= 0.02
    pairs, gap = brute_force_bonds(cl.positions, r, cl.gap_tolerance)
    assert -gap[np.triu_indices(len(r), 1)].min() <= 1e-3 * r.min()
    assert set(map(tuple, cl.bonds.tolist())) == pairs


def test_impossible_target_raises_with_range():
    with pytest.raises(ValueError, match=r"target_solid_fraction 0\.7 .*\(0, 0\.\d+\]"):
        build_cluster(**CASES["sphere"], target_solid_fraction=0.7)
    with pytest.raises(ValueError, match=r"target_solid_fraction .*\(0, 0\.\d+\]"):
        build_cluster(**CASES["sphere"], target_solid_fraction=0.0)
    with pytest.raises(ValueError, match="primary_radius"):
        build_cluster("sphere", outer_size=R, primary_radius=R)
    with pytest.raises(ValueError, match="shape"):
        build_cluster("torus", outer_size=6 * R)


def test_find_bonds_matches_brute_force():
    rng = np.random.default_rng(0)
    x = rng.uniform(-1e-4, 1e-4, (300, 3))
    r = rng.uniform(5e-6, 1e-5, 300)
    pairs, _ = brute_force_bonds(x, r, 3e-6)
    got = find_bonds(x, r, 3e-6)
    assert set(map(tuple, got.tolist())) == pairs
    assert len(got) == len(pairs)
    assert find_bonds(x[:1], r[:1], 1e-6).shape == (0, 2)


def test_scaled_copy(built):
    cl = built["cylinder"]
    big = cl.scaled(2.0)
    np.testing.assert_allclose(big.positions, 2 * cl.positions)
    np.testing.assert_array_equal(big.bonds, cl.bonds)
    assert big.report()["solid_fraction"] == pytest.approx(cl.report()["solid_fraction"])
    assert big.outer.size == 2 * cl.outer.size


def test_source_study_default_cluster():
    """The study's granule: R = 0.4 mm of 50 um primaries, ~2250 primaries at 0.55 (~0.5 s)."""
    cl = build_cluster(seed=0)
    rep = cl.report()
    assert cl.outer.size == DEFAULT_CLUSTER_RADIUS
    assert 2000 < rep["primary_count"] < 2500
    assert abs(rep["solid_fraction"] - 0.55) <= 0.02
    assert rep["isolated_primaries"] <= 0.01 * rep["primary_count"]
    assert rep["mean_coordination"] > 5.0
