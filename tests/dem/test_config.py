"""Run-config validation (dem.config) and the particle generators (dem.generators)."""

from __future__ import annotations

import copy
import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import yaml

from dem import generators as gen
from dem.config import INTERACTION_FIELDS, ConfigError, config_from_dict, load_config
from dem.materials import Interaction
from dem.walls import Cylinder, Plane, Prescribed, Punch, Servo

EXAMPLES = Path(__file__).resolve().parents[2] / "dem" / "examples"
SETTLE = EXAMPLES / "settle_small.yaml"
COMPACTION = EXAMPLES / "compaction_small.yaml"


def base() -> dict:
    return yaml.safe_load(SETTLE.read_text())


def load(tmp_path, raw, name="run.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return load_config(p)


def error(tmp_path, mutate) -> str:
    raw = base()
    mutate(raw)
    with pytest.raises(ConfigError) as err:
        load(tmp_path, raw)
    msg = str(err.value)
    assert msg.startswith(str(tmp_path / "run.yaml") + ": "), msg  # names the file
    return msg


def no_overlap(x, r):
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    lim = r[:, None] + r[None]
    np.fill_diagonal(d, np.inf)
    return bool((d >= lim * (1 - 1e-12)).all())


# ---------------------------------------------------------------- good configs
def test_settle_example_loads():
    cfg = load_config(SETTLE)
    assert cfg.n_particles == 200 and cfg.species_names == ["powder"]
    assert cfg.materials[0].density == 1500.0 and cfg.materials[0].shear_modulus == 1e7
    assert cfg.time_step == 8e-7 and cfg.n_steps == 5000 and cfg.record_every == 500
    assert cfg.gravity == (0.0, 0.0, -9.81)
    assert [type(w) for w in cfg.walls] == [Plane, Cylinder]
    assert cfg.walls[1].radius == pytest.approx(0.75e-3)
    assert no_overlap(cfg.positions, cfg.radii)
    assert cfg.sha256 and cfg.text == SETTLE.read_text()


def test_compaction_example_loads():
    cfg = load_config(COMPACTION)
    assert cfg.n_particles == 1500  # the 'count' of the example's lattice block, exactly
    assert cfg.normal_model == "eepa" and cfg.rolling_model == "constant_torque"
    assert 0.09e-3 <= cfg.radii.min() < cfg.radii.max() <= 0.11e-3  # slightly polydisperse
    assert cfg.time_step == pytest.approx(0.1 * cfg.rayleigh_time_step)
    pgs = cfg.materials[0]
    assert pgs.interaction.pull_off_force == pytest.approx(-9.2e-5)
    assert pgs.interaction.plasticity_ratio == 0.8
    die, lower, upper = cfg.walls
    assert 2 * die.radius == pytest.approx(2.5e-3)
    assert isinstance(upper, Punch) and upper.facing == "down"
    assert isinstance(upper.motion, Prescribed) and upper.motion.segments[0][1][2] == -0.2
    assert upper.interactions["pgs"].static_friction == 0.3
    assert upper.interactions["pgs"].restitution == pgs.interaction.restitution  # unlisted: own
    assert cfg.n_steps * cfg.time_step == pytest.approx(7.65e-3, rel=0.02)
    top = (cfg.positions[:, 2] + cfg.radii).max()
    assert top < upper.face_z  # the punch starts above the filled bed ...
    travel = 0.2 * (6.15e-3 - 1.5e-3)
    assert (upper.face_z - travel) / top == pytest.approx(0.7, abs=0.01)  # ... and removes 30 %
    assert cfg.n_steps % cfg.record_every == 0


def test_packing_is_reproducible_from_seed(tmp_path):
    a, b = load(tmp_path, base()), load(tmp_path, base())
    np.testing.assert_array_equal(a.positions, b.positions)
    raw = base()
    raw["seed"] = 2
    c = load(tmp_path, raw)
    assert not np.array_equal(a.positions, c.positions)


def test_duration_rounds_up_to_whole_output_intervals(tmp_path):
    raw = base()
    del raw["steps"]
    raw["duration"] = "1.01 ms"
    raw["output_interval"] = "0.1 ms"
    cfg = load(tmp_path, raw)
    assert cfg.record_every == 125 and cfg.n_steps == 1375  # 1263 steps -> 11 intervals


def test_rayleigh_fraction_time_step(tmp_path):
    raw = base()
    raw["time_step"] = {"fraction_of_rayleigh": 0.1}
    del raw["output_interval"]
    cfg = load(tmp_path, raw)
    r, m = cfg.radii.min(), cfg.materials[0]
    t_r = math.pi * r * math.sqrt(m.density / m.shear_modulus) / (0.1631 * m.poisson_ratio + 0.8766)
    assert cfg.time_step == pytest.approx(0.1 * t_r)


def test_pair_overrides_default_to_the_mean(tmp_path):
    raw = base()
    raw["species"].append({**copy.deepcopy(raw["species"][0]), "name": "b",
                           "interaction": {"restitution": 0.9, "static_friction": 0.1}})
    raw["particles"][0]["species"] = {"powder": 0.75, "b": 0.25}
    raw["interactions"] = [{"pair": ["powder", "b"], "static_friction": 0.7}]
    cfg = load(tmp_path, raw)
    it = cfg.pair_overrides[("powder", "b")]
    assert it.static_friction == 0.7 and it.restitution == pytest.approx(0.7)
    assert np.bincount(cfg.species).tolist() == [150, 50]


def test_youngs_modulus_alternative(tmp_path):
    raw = base()
    sp = raw["species"][0]
    del sp["shear_modulus"]
    sp["youngs_modulus"] = "2.6e7 Pa"
    assert load(tmp_path, raw).materials[0].shear_modulus == pytest.approx(1e7)


def test_file_generator_reads_si_csv(tmp_path):
    (tmp_path / "p.csv").write_text("x_m,y_m,z_m,radius_m,species\n0,0,2e-4,1e-4,powder\n"
                                    "0,0,5e-4,1e-4,powder\n")
    raw = base()
    raw["particles"] = [{"generator": "file", "path": "p.csv"}]
    cfg = load(tmp_path, raw)
    np.testing.assert_allclose(cfg.positions, [[0, 0, 2e-4], [0, 0, 5e-4]])
    assert cfg.species.tolist() == [0, 0]


def test_servo_motion_and_default_axis(tmp_path):
    raw = base()
    raw["geometry"].append({"name": "top", "type": "punch", "material": "powder",
                            "diameter": "1.5 mm", "face_z": "3 mm", "facing": "down",
                            "motion": {"type": "servo", "target_force": "0.1 N",
                                       "max_speed": "0.05 m/s"}})
    top = load(tmp_path, raw).walls[-1]
    assert isinstance(top.motion, Servo) and top.motion.axis == (0.0, 0.0, -1.0)
    assert top.material.name == "powder"


def test_interaction_table_matches_dataclass():
    assert set(INTERACTION_FIELDS) == {f.name for f in fields(Interaction)}


# ---------------------------------------------------------------- bad configs
def _set(path, value):
    def mutate(raw):
        node = raw
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return mutate


@pytest.mark.parametrize(
    "path, value, expect",
    [
        (("species", 0, "poisson_ratio"), 0.5, ["species[0].poisson_ratio", "in [0, 0.5)"]),
        (("species", 0, "interaction", "restitution"), 0.0,
         ["species[0].interaction.restitution", "in (0, 1]"]),
        (("species", 0, "density"), "-5 kg/m3", ["species[0].density", "> 0 kg m-3"]),
        (("particles", 0, "radius"), "-0.1 mm", ["particles[0].radius", "> 0 m"]),
        (("particles", 0, "jitter"), 0.2, ["particles[0].jitter", "in [0, 0.05]"]),
        (("threads",), 0, ["threads", ">= 1"]),
        (("time_step",), "0 s", ["time_step", "> 0 s"]),
        (("time_step",), {"fraction_of_rayleigh": 2}, ["time_step.fraction_of_rayleigh",
                                                       "in (0, 1]"]),
        (("output_interval",), "1 s", ["output_interval", "in [8e-07, 0.004] s"]),
        (("contact", "normal"), "jkr", ["contact.normal", "one of: hertz, eepa"]),
        (("geometry", 0, "type"), "cone", ["geometry[0].type", "plane, cylinder, punch"]),
    ],
)
def test_out_of_range_names_field_and_range(tmp_path, path, value, expect):
    msg = error(tmp_path, _set(path, value))
    for text in expect:
        assert text in msg, msg


def test_eepa_ranges(tmp_path):
    def mutate(raw):
        raw["contact"]["normal"] = "eepa"
        raw["species"][0]["interaction"]["plasticity_ratio"] = 1.0
    msg = error(tmp_path, mutate)
    assert "species[0].interaction.plasticity_ratio" in msg and "in [0, 1)" in msg

    def mutate2(raw):
        raw["contact"]["normal"] = "eepa"
        raw["species"][0]["interaction"]["pull_off_force"] = "1e-5 N"
    msg = error(tmp_path, mutate2)
    assert "species[0].interaction.pull_off_force" in msg and "<= 0 N" in msg


def test_unknown_key_suggests(tmp_path):
    def mutate(raw):
        raw["species"][0]["densty"] = raw["species"][0].pop("density")
    msg = error(tmp_path, mutate)
    assert "species[0].densty" in msg and "did you mean 'density'" in msg
    msg = error(tmp_path, lambda raw: raw.update(time_stpe="1 s"))
    assert "'time_stpe'" in msg and "did you mean 'time_step'" in msg and "Allowed keys" in msg


def test_unitless_value(tmp_path):
    msg = error(tmp_path, _set(("species", 0, "density"), 1500))
    assert "field 'species[0].density' needs a unit, e.g. '1500 kg/m3'" in msg


def test_wrong_dimension(tmp_path):
    msg = error(tmp_path, _set(("geometry", 1, "radius"), "0.75 kg"))
    assert "geometry[1].radius" in msg and "length (m)" in msg


def test_motion_velocity_path(tmp_path):
    def mutate(raw):
        raw["geometry"][1]["motion"] = {"type": "velocity", "segments": [
            {"start": "0 s", "velocity": ["0 m/s", "0 m/s", -0.1]}]}
    msg = error(tmp_path, mutate)
    assert "geometry[1].motion.segments[0].velocity[2]" in msg and "needs a unit" in msg


def test_missing_file(tmp_path):
    msg = error(tmp_path, _set(("particles",), [{"generator": "file", "path": "nope.csv"}]))
    assert "particles[0].path" in msg and "not found" in msg and "nope.csv" in msg


def test_csv_missing_column(tmp_path):
    (tmp_path / "p.csv").write_text("x,y,z,r\n0,0,1,1\n")
    msg = error(tmp_path, _set(("particles",), [{"generator": "file", "path": "p.csv"}]))
    assert "particles[0].path" in msg and "x_m,y_m,z_m,radius_m,species" in msg


def _punch(face_z, motion=None):
    p = {"name": "upper", "type": "punch", "material": "powder", "diameter": "1.5 mm",
         "face_z": face_z, "facing": "down"}
    if motion:
        p["motion"] = motion
    return p


def test_punch_below_floor(tmp_path):
    msg = error(tmp_path, lambda raw: raw["geometry"].append(_punch("-0.1 mm")))
    assert "punch 'upper' (geometry[2], face_z -0.0001 m)" in msg
    assert "plane 'floor' (geometry[0])" in msg
    assert "starts below" in msg and "gap > 0 m" in msg


def test_punch_motion_through_floor(tmp_path):
    motion = {"type": "velocity", "segments": [{"start": "0 s", "velocity": "-1 m/s"}]}
    msg = error(tmp_path, lambda raw: raw["geometry"].append(_punch("3 mm", motion)))
    assert "reaches at t = 0.003 s and passes plane 'floor'" in msg


def test_punch_narrower_than_die(tmp_path):
    def mutate(raw):
        raw["geometry"].append({**_punch("3 mm"), "diameter": "1 mm"})
    msg = error(tmp_path, mutate)
    assert "cylinder 'die' (geometry[1]" in msg and "particles escape" in msg


def test_particles_overlapping_a_wall(tmp_path):
    msg = error(tmp_path, _set(("particles", 0, "z_min"), "-0.5 mm"))
    assert "particles[0]" in msg and "plane 'floor'" in msg and "max_overlap_fraction" in msg


def test_unknown_species_reference(tmp_path):
    msg = error(tmp_path, _set(("particles", 0, "species"), "powdr"))
    assert "particles[0].species" in msg and "did you mean 'powder'" in msg


def test_eepa_field_with_hertz(tmp_path):
    msg = error(tmp_path, _set(("species", 0, "interaction", "plasticity_ratio"), 0.5))
    assert "species[0].interaction.plasticity_ratio" in msg and "contact.normal = 'hertz'" in msg


def test_duration_and_steps(tmp_path):
    msg = error(tmp_path, lambda raw: raw.update(duration="1 ms"))
    assert "exactly one of 'duration'" in msg


def test_stiffness_needs_slope_exponent_units(tmp_path):
    def mutate(raw):
        raw["contact"]["normal"] = "eepa"
        raw["species"][0]["interaction"]["stiffness"] = "1e5 N/m"
    msg = error(tmp_path, mutate)
    assert "species[0].interaction.stiffness" in msg and "kg m-0.5 s-2" in msg
    raw = base()
    raw["contact"]["normal"] = "eepa"
    raw["species"][0]["interaction"]["stiffness"] = "1e5 N m-1.5"
    assert load(tmp_path, raw).materials[0].interaction.stiffness == 1e5


def test_not_enough_room_for_random_placement(tmp_path):
    def mutate(raw):
        raw["particles"][0].update(generator="random_in_cylinder", z_max="0.5 mm")
        for k in ("spacing_factor", "jitter"):
            del raw["particles"][0][k]
    msg = error(tmp_path, mutate)
    assert "particles[0]" in msg and "could place only" in msg and "of 200" in msg


def test_yaml_syntax_error(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("seed: 1\nspecies: [\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: not valid YAML at line"):
        load_config(p)


def test_config_from_dict_names_source():
    raw = base()
    raw["seed"] = -1
    with pytest.raises(ConfigError, match=r"^<dict>: field 'seed' = -1 must be >= 0"):
        config_from_dict(raw, base_dir=EXAMPLES)


# ---------------------------------------------------------------- generators
def test_lattice_generator_counts_and_bounds():
    rng = np.random.default_rng(0)
    x, r = gen.lattice_in_cylinder(rng, 300, 0.09e-3, 0.11e-3, 1e-3, 0.0, spacing_factor=1.1,
                                   jitter=0.05)
    assert len(x) == len(r) == 300 and no_overlap(x, r)
    assert (np.hypot(x[:, 0], x[:, 1]) + r <= 1e-3 + 1e-15).all() and (x[:, 2] - r >= 0).all()


def test_random_generator_no_overlap_and_error():
    rng = np.random.default_rng(0)
    x, r = gen.random_in_cylinder(rng, 100, 0.1e-3, 0.1e-3, 1e-3, 0.0, 2e-3)
    assert no_overlap(x, r)
    assert (x[:, 2] - r >= 0).all() and (x[:, 2] + r <= 2e-3).all()
    with pytest.raises(gen.GeneratorError, match=r"could place only \d+ of 1000"):
        gen.random_in_cylinder(np.random.default_rng(0), 1000, 0.1e-3, 0.1e-3, 1e-3, 0.0, 1e-3,
                               max_attempts=20)


def test_assign_species_exact_counts():
    sp = gen.assign_species(np.random.default_rng(0), 10, {0: 1.0, 1: 2.0})
    assert np.bincount(sp).tolist() == [3, 7]


def test_fcc_lattice_is_denser_and_apart():
    rng = np.random.default_rng(1)
    kw = dict(count=400, radius_min=0.1e-3, radius_max=0.1e-3, cylinder_radius=1e-3, z_min=0.0,
              spacing_factor=1.01, jitter=0.005)
    xc, rc = gen.lattice_in_cylinder(rng, **kw)
    xf, rf = gen.lattice_in_cylinder(rng, **kw, arrangement="fcc")
    assert no_overlap(xf, rf)
    assert (xf[:, 2] + rf).max() < 0.8 * (xc[:, 2] + rc).max()
    with pytest.raises(gen.GeneratorError, match="above z_max"):
        gen.lattice_in_cylinder(rng, **kw, z_max=1e-3)
