"""Random die fill of clusters by their primaries (dem.config_clusters.place_clusters, the
``random: {overlap_check: primaries}`` block): no primary overlaps another cluster's or leaves
the cylinder, checked by brute force, where bounding spheres apart cannot place the clusters."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from test_config_clusters import base, block, load

from dem.config import ConfigError, build_simulation
from dem.config_clusters import place_clusters
from dem.press.filling import place_spheres

R = 1.0  # [m] primary radius (lengths in units of it)


def disc(n_ring: int = 6) -> np.ndarray:
    """A flat granule: one primary and a ring of ``n_ring`` touching it, in the x-y plane."""
    a = np.linspace(0.0, 2.0 * np.pi, n_ring, endpoint=False)
    ring = 2.0 * R * np.column_stack([np.cos(a), np.sin(a), np.zeros(n_ring)])
    return np.vstack([np.zeros(3), ring])


def check_placed(centres, offsets, radii, cyl_r, z_lo, z_hi):
    pos = np.concatenate([x + c for x, c in zip(offsets, centres, strict=True)])
    rad = np.concatenate(radii)
    owner = np.concatenate([np.full(len(x), k) for k, x in enumerate(offsets)])
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) + rad <= cyl_r * (1 + 1e-12))
    assert np.all(pos[:, 2] - rad >= z_lo - 1e-12) and np.all(pos[:, 2] + rad <= z_hi + 1e-12)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    other = owner[:, None] != owner[None]
    assert np.all(d[other] >= (rad[:, None] + rad[None])[other] * (1 - 1e-12))


def test_flat_clusters_that_bounding_spheres_cannot_place_are_placed_without_overlap():
    """Six flat discs (bounding radius 3 R, 2 R thick) in a cylinder of radius 3.5 R and height
    20 R: by bounding spheres at most three fit the height (6 R each); by primaries all six do,
    with no primary of one disc inside another's and every primary inside the cylinder."""
    offsets, radii = [disc()] * 6, [np.full(7, R)] * 6
    with pytest.raises(ValueError, match="placed only"):
        place_spheres(np.random.default_rng(1), np.full(6, 3.0 * R), 3.5 * R, 0.0, 20.0 * R)
    centres = place_clusters(np.random.default_rng(1), offsets, radii, 3.5 * R, 0.0, 20.0 * R)
    check_placed(centres, offsets, radii, 3.5 * R, 0.0, 20.0 * R)
    again = place_clusters(np.random.default_rng(1), offsets, radii, 3.5 * R, 0.0, 20.0 * R)
    np.testing.assert_array_equal(centres, again)  # reproducible from the generator


def test_a_full_cylinder_is_refused_with_the_count_placed():
    """Seven 2 R thick discs cannot fit a 12 R column (at most 6 layers)."""
    with pytest.raises(ValueError, match=r"placed only [0-6] of 7 clusters"):
        place_clusters(np.random.default_rng(2), [disc()] * 7, [np.full(7, R)] * 7, 3.5 * R, 0.0, 12.0 * R)


def random_block(raw, check=None):
    b = block(raw)
    b.pop("lattice")
    b["shape"] = "cube"
    b["outer_size"] = "0.25 mm"
    b["target_solid_fraction"] = 0.4
    raw["geometry"] = raw["geometry"][:1]  # the floor only (the plate sits 0.31 mm up)
    b["random"] = {"count": 5, "cylinder_radius": "0.3 mm", "z_min": "0 m", "z_max": "2 mm"}
    if check is not None:
        b["random"]["overlap_check"] = check
    return raw


def test_config_primaries_check_places_cubes_that_bounding_spheres_cannot(tmp_path):
    """Five cubes of edge 0.25 mm (bounding radius up to 0.217 mm) in a 0.6 mm wide, 2 mm tall
    fill, over run seeds 1-6: bounding spheres apart (the default) place them for at most 2
    seeds, with a ConfigError naming the block; ``overlap_check: primaries`` for every seed,
    with no primary of one cube overlapping another cube's (brute force on the built run)."""
    default_ok = 0
    for seed in range(1, 7):
        raw = random_block(base())
        raw["seed"] = seed
        try:
            load(tmp_path, raw)
            default_ok += 1
        except ConfigError as err:
            assert err.field == "particles[0].random" and "placed only" in str(err)
        raw = random_block(base(), "primaries")
        raw["seed"] = seed
        cfg = load(tmp_path, raw)
        sim = build_simulation(cfg)
        cluster = cfg.bonds.cluster
        pos, rad = sim.positions, sim.radii
        d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        other = cluster[:, None] != cluster[None]
        assert len(np.unique(cluster)) == 5
        assert np.all(d[other] >= (rad[:, None] + rad[None])[other] * (1 - 1e-9))
        assert np.all(np.hypot(pos[:, 0], pos[:, 1]) + rad <= 0.3e-3 * (1 + 1e-9))
    assert default_ok <= 2


def test_config_bad_overlap_check_names_field_and_choices(tmp_path):
    raw = random_block(copy.deepcopy(base()), "convex_hull")
    with pytest.raises(ConfigError) as err:
        load(tmp_path, raw)
    assert err.value.field == "particles[0].random.overlap_check"
    assert "bounding_sphere" in str(err.value) and "primaries" in str(err.value)

