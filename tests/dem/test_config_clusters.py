"""Bonded clusters in run configs (dem.config_clusters): placement, bond counts against the
cluster builder and brute force, no inter-cluster bonds, strength scatter, and clear errors."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from dem import io
from dem.cli import main
from dem.clusters import build_cluster, find_bonds
from dem.config import ConfigError, build_simulation, load_config

EXAMPLE = Path(__file__).resolve().parents[2] / "dem" / "examples" / "clusters_small.yaml"
R = 25e-6  # [m] the example's primary radius


def base() -> dict:
    return yaml.safe_load(EXAMPLE.read_text())


def load(tmp_path, raw):
    p = tmp_path / "run.yaml"
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return load_config(p)


def block(raw) -> dict:
    return raw["particles"][0]


def test_example_builds_the_clusters_bonds():
    """Bond count = the sum of the clusters' own bond counts (each checked by brute force);
    every bond joins two primaries of one cluster; the engine gets exactly these bonds."""
    cfg = load_config(EXAMPLE)
    spec = cfg.bonds
    assert spec.n_clusters == 4 and cfg.n_particles == len(spec.cluster) == 432
    assert np.all(spec.cluster[spec.i] == spec.cluster[spec.j])
    counts = []
    for k in range(4):
        members = np.flatnonzero(spec.cluster == k)
        counts.append(len(find_bonds(cfg.positions[members], cfg.radii[members], 2.5e-6)))
        centre = cfg.positions[members].mean(0)
        assert np.linalg.norm(cfg.positions[members] - centre, axis=1).max() < 0.15e-3
    assert spec.n_bonds == sum(counts) == 1107
    sim = build_simulation(cfg)
    assert sim.bonds.n_bonds == spec.n_bonds and int(sim.bonds.intact.sum()) == spec.n_bonds
    np.testing.assert_array_equal(sim.bonds.i, spec.i)  # already sorted (i, j) within clusters
    # the lattice: 2 x 2 x 1 centres 0.32 mm apart around the z axis, at z = 0.151 mm
    centres = np.array([cfg.positions[spec.cluster == k].mean(0) for k in range(4)])
    np.testing.assert_allclose(np.sort(centres[:, 0]), [-0.16e-3] * 2 + [0.16e-3] * 2, atol=15e-6)
    # parameters from the bonds block, Weibull-scattered strengths with the given mean
    np.testing.assert_array_equal(spec.normal_stiffness, 2.42e9)
    np.testing.assert_array_equal(spec.shear_stiffness, 7.95e9)
    np.testing.assert_array_equal(spec.damping_ratio, 0.1)
    assert spec.sigma_c.mean() == pytest.approx(3e3, rel=0.05)  # cv 0.23 / sqrt(1107) = 0.7 %
    assert spec.sigma_c.std() / spec.sigma_c.mean() == pytest.approx(0.229, rel=0.2)  # m = 5
    assert not np.array_equal(spec.sigma_c, spec.tau_c)  # independent draws
    # species fractions of the primaries (0.3 / 0.7, rounded per cluster)
    assert np.bincount(cfg.species).tolist() == [128, 304]


def test_bond_count_matches_the_cluster_builder(tmp_path):
    """An explicit block seed: cluster k is build_cluster(..., seed=seed + k)."""
    raw = base()
    b = block(raw)
    b.update(seed=11, shape="cube", outer_size="0.25 mm", target_solid_fraction=0.45)
    del b["lattice"]
    b["centers"] = [["0 mm", "0 mm", "0.13 mm"], ["0.5 mm", "0 mm", "0.13 mm"],
                    ["0 mm", "0.5 mm", "0.13 mm"]]  # fmt: skip
    del b["bonds"]["weibull_modulus"]
    cfg = load(tmp_path, raw)
    built = [build_cluster("cube", 0.25e-3, R, 0.45, 2.5e-6, [0, 1], [0.3, 0.7], 11 + k)
             for k in range(3)]  # fmt: skip
    assert cfg.bonds.n_bonds == sum(len(c.bonds) for c in built)
    first = cfg.positions[cfg.bonds.cluster == 0]
    np.testing.assert_allclose(first, built[0].positions + [0, 0, 0.13e-3], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(cfg.bonds.sigma_c, 3e3)  # no scatter without a modulus
    assert load(tmp_path, raw).bonds.sigma_c.tolist() == cfg.bonds.sigma_c.tolist()


def test_touching_clusters_are_not_bonded_to_each_other(tmp_path):
    """Two granules 1 um apart (surface to surface): pairs across the gap are within the gap
    tolerance, yet only intra-cluster pairs are bonded."""
    raw = base()
    b = block(raw)
    del b["lattice"]
    c0, c1 = (build_cluster("sphere", 0.15e-3, R, 0.5, 2.5e-6, seed=s).positions for s in (5, 6))

    def min_gap(shift):  # smallest surface gap between the two clusters, cluster 1 moved by +x
        d = np.linalg.norm(c0[:, None] - (c1 + [shift, 0.0, 0.0])[None], axis=-1)
        return d.min() - 2 * R

    lo, hi = 0.1e-3, 0.4e-3  # bisection for a 1 um gap (the gap grows with the shift)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if min_gap(mid) < 1e-6 else (lo, mid)
    b.update(seed=5, centers=[["0 m", "0 m", "0.151 mm"], [f"{hi!r} m", "0 m", "0.151 mm"]])
    raw["geometry"][1]["point"] = ["0 m", "0 m", "0.5 mm"]
    cfg = load(tmp_path, raw)
    every = find_bonds(cfg.positions, cfg.radii, 2.5e-6)
    cl = cfg.bonds.cluster
    across = cl[every[:, 0]] != cl[every[:, 1]]
    assert across.sum() > 0  # there are inter-cluster pairs within the tolerance ...
    assert cfg.bonds.n_bonds == len(every) - across.sum()  # ... and none of them is bonded
    assert np.all(cl[cfg.bonds.i] == cl[cfg.bonds.j])


def test_blocks_mix_clusters_and_loose_spheres(tmp_path):
    """Cluster numbers and bond indices run on across blocks; loose spheres have cluster -1."""
    raw = base()
    first = block(raw)
    first["lattice"]["count"] = [2, 1, 1]
    second = copy.deepcopy(first)
    second.update(lattice={"count": [1, 1, 1], "spacing": "1 mm",
                           "origin": ["0 mm", "0.5 mm", "0.151 mm"]})  # fmt: skip
    loose = {"generator": "lattice_in_cylinder", "count": 10, "radius": "25 um",
             "species": "api", "cylinder_radius": "0.1 mm", "z_min": "0.4 mm"}  # fmt: skip
    raw["particles"] = [first, loose, second]
    raw["geometry"][1]["point"] = ["0 m", "0 m", "0.7 mm"]
    cfg = load(tmp_path, raw)
    spec = cfg.bonds
    n1 = int(np.sum(spec.cluster[: np.argmax(spec.cluster < 0)] >= 0))
    assert spec.cluster[n1: n1 + 10].tolist() == [-1] * 10
    assert sorted(set(spec.cluster.tolist())) == [-1, 0, 1, 2]
    assert np.all(spec.cluster[spec.i] == spec.cluster[spec.j]) and np.all(spec.cluster[spec.i] >= 0)
    alone = load(tmp_path, {**base(), "particles": [first]}).bonds.n_bonds
    assert np.sum(spec.cluster[spec.i] <= 1) == alone  # the first block's bonds, unchanged
    assert build_simulation(cfg).bonds.n_bonds == spec.n_bonds


def test_weibull_strengths_are_reproducible(tmp_path):
    a, b = load(tmp_path, base()), load(tmp_path, base())
    np.testing.assert_array_equal(a.bonds.sigma_c, b.bonds.sigma_c)
    np.testing.assert_array_equal(a.positions, b.positions)
    raw = base()
    raw["seed"] = 8
    assert not np.array_equal(load(tmp_path, raw).bonds.sigma_c, a.bonds.sigma_c)


def test_check_and_simulate_the_example(tmp_path, capsys):
    assert main(["check", str(EXAMPLE)]) == 0
    out = capsys.readouterr().out
    assert "4 bonded clusters, 1107 bonds" in out and "bond critical time step" in out
    run = tmp_path / "c.nc"
    assert main(["simulate", str(EXAMPLE), "-o", str(run), "-q"]) == 0
    ds = io.read_run(run)
    intact = ds["intact_bonds"].values
    assert intact[0] == 1107 and intact[-1] < intact[0]  # the plate crushed the granules
    assert sorted(set(ds["cluster"].values.tolist())) == [0, 1, 2, 3]
    assert float(ds["wall_force"].sel(wall="upper_plate", xyz="z").max()) > 1e-5


def _set(path, value):
    def mutate(raw):
        node = raw
        for k in path[:-1]:
            node = node[k]
        if value is None:
            del node[path[-1]]
        else:
            node[path[-1]] = value

    return mutate


P = ("particles", 0)
BAD = [
    (P + ("bonds", "normal_stiffness"), "-1 N/m3", "particles[0].bonds.normal_stiffness",
     "must be > 0 N m-3"),
    (P + ("bonds", "shear_stiffness"), "7e9 Pa", "particles[0].bonds.shear_stiffness",
     "expected stiffness_per_area"),
    (P + ("bonds", "critical_normal_stress"), "0 Pa", "particles[0].bonds.critical_normal_stress",
     "must be > 0 Pa"),
    (P + ("bonds", "critical_shear_stress"), "3 N", "particles[0].bonds.critical_shear_stress",
     "expected pressure"),
    (P + ("bonds", "radius_multiplier"), 1.5, "particles[0].bonds.radius_multiplier",
     "must be in (0, 1]"),
    (P + ("bonds", "damping_ratio"), -0.1, "particles[0].bonds.damping_ratio", "must be in [0, 1]"),
    (P + ("bonds", "weibull_modulus"), 0.5, "particles[0].bonds.weibull_modulus", "must be >= 1"),
    (P + ("bonds", "critical_stress"), "1 kPa", "particles[0].bonds.critical_stress",
     "did you mean 'critical_shear_stress'"),
    (P + ("bonds",), None, "particles[0].bonds", "is required"),
    (P + ("target_solid_fraction",), 0.7, "particles[0].target_solid_fraction",
     "must be in (0, 0.5177]"),
    (P + ("shape",), "torus", "particles[0].shape", "must be one of: sphere, cylinder, cube"),
    (P + ("aspect_ratio",), 2, "particles[0].aspect_ratio", "applies to shape 'cylinder' only"),
    (P + ("outer_size",), "0.15", "particles[0].outer_size", "needs a unit"),
    (P + ("primary_radius",), "0.2 mm", "particles[0].primary_radius", "must be < the inradius"),
    (P + ("gap_tolerance",), "30 um", "particles[0].gap_tolerance", "must be in [0, 2.5e-05] m"),
    (P + ("centers",), [["0 m", "0 m", "0.2 mm"]], "particles[0].centers", "exactly one of"),
    (P + ("lattice", "count"), [2, 0, 1], "particles[0].lattice.count", "3 integers >= 1"),
    (P + ("lattice", "spacing"), "0.2 mm", "particles[0].lattice",
     "overlap (centres 0.0002 m apart); place centres at least"),
    (P + ("species",), {"api": 0.3, "lactose": 0.7}, "particles[0].species.lactose",
     "Allowed keys: api, excipient"),
    (("time_step",), "5e-7 s", "time_step", "critical step of the clusters' bond springs"),
]


@pytest.mark.parametrize("path, value, field, expect", BAD, ids=[b[2] + ":" + b[3][:20] for b in BAD])
def test_bad_values_name_file_field_and_range(tmp_path, path, value, field, expect):
    raw = copy.deepcopy(base())
    _set(path, value)(raw)
    with pytest.raises(ConfigError) as err:
        load(tmp_path, raw)
    msg = str(err.value)
    assert msg.startswith(str(tmp_path / "run.yaml") + ": "), msg  # names the file
    assert err.value.field == field, (err.value.field, msg)
    assert expect in msg, msg
