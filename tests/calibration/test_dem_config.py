"""calibration.dem_config: every kind of target path, unknown paths, SI units in the written
YAML, and a written config that dem.config.load_config reads with the values applied."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from calibration.dem_config import format_value, point_config, write_point_config
from dem.config import load_config
from dem.units import parse_quantity

ROOT = Path(__file__).resolve().parents[2]
BLEND = ROOT / "data" / "reference" / "templates" / "blend.yaml"
SMALL = ROOT / "dem" / "examples" / "press_small.yaml"


@pytest.fixture(scope="module")
def blend():
    return yaml.safe_load(BLEND.read_text())


def test_species_fields_and_wildcard(blend):
    c = point_config(blend, {"species.pgs.shear_modulus": 1.0e9, "species[1].poisson_ratio": 0.3,
                             "species.*.interaction.static_friction": 0.5,
                             "species.mcc.interaction.pull_off_force": -0.0387,
                             "species[pgs].interaction.surface_energy": 0.05})  # fmt: skip
    pgs, mcc = c["species"]
    assert pgs["shear_modulus"] == "1e9 Pa" and mcc["poisson_ratio"] == 0.3
    assert pgs["interaction"]["static_friction"] == 0.5 == mcc["interaction"]["static_friction"]
    assert mcc["interaction"]["pull_off_force"] == "-0.0387 N"
    assert pgs["interaction"]["surface_energy"] == "0.05 J/m2"
    assert blend["species"][0]["shear_modulus"] == "1e7 Pa"  # the template is not changed


def test_youngs_modulus_replaces_shear_modulus(blend):
    c = point_config(blend, {"species.pgs.youngs_modulus": 2.5e9})
    assert c["species"][0]["youngs_modulus"] == "2.5e9 Pa" and "shear_modulus" not in c["species"][0]


def test_cluster_blocks_and_pairs(blend):
    c = point_config(blend, {"particles.bonds.normal_stiffness": 5e9,
                             "particles[0].bonds.critical_normal_stress": 4e3,
                             "particles[1].random.count": 12, "particles.primary_radius": 2e-5,
                             "interactions[mcc,pgs].pull_off_force": -1e-4,
                             "interactions[mcc,mcc].restitution": 0.2})  # fmt: skip
    a, b = c["particles"]
    assert a["bonds"]["normal_stiffness"] == b["bonds"]["normal_stiffness"] == "5e9 N/m3"
    assert a["bonds"]["critical_normal_stress"] == "4000.0 Pa"
    assert b["bonds"]["critical_normal_stress"] == "3 kPa"
    assert b["random"]["count"] == 12 and a["primary_radius"] == "2e-5 m"
    pair = c["interactions"][0]
    assert pair["pair"] == ["pgs", "mcc"] and pair["pull_off_force"] == "-1e-4 N"  # existing entry, any order
    assert c["interactions"][1] == {"pair": ["mcc", "mcc"], "restitution": 0.2}  # added


def test_tooling_and_press_fields(blend):
    c = point_config(blend, {"press.tooling.die_interactions.*.static_friction": 0.2,
                             "press.tooling.interactions.mcc.rolling_friction": 0.05,
                             "press.compaction.target_pressure": 3e5, "press.compaction.speed": 0.02,
                             "press.mass_scaling": 10, "press.rest.time": 2e-3, "seed": 7,
                             "time_step": 5e-8})  # fmt: skip
    tool = c["press"]["tooling"]
    # no die_interactions in the template: it starts from the punch interactions (what the die used)
    assert tool["die_interactions"] == {"*": {"static_friction": 0.2, "rolling_friction": 0.1,
                                              "pull_off_force": "-2.5e-6 N"}}  # fmt: skip
    assert tool["interactions"]["*"]["static_friction"] == 0.3  # the punches keep theirs
    assert tool["interactions"]["mcc"] == {"rolling_friction": 0.05}
    comp = c["press"]["compaction"]
    assert comp["target_pressure"] == "3e5 Pa" and comp["speed"] == "0.02 m/s"
    assert c["press"]["mass_scaling"] == 10.0 and c["press"]["rest"]["time"] == "0.002 s"
    assert c["seed"] == 7 and c["time_step"] == "5e-8 s"


@pytest.mark.parametrize("path, why", [
    ("species.nope.density", "no species 'nope'"),
    ("species.pgs.densty", "unknown field 'densty' in species"),
    ("species.pgs", "needs a species and a field"),
    ("particles[7].bonds.normal_stiffness", "particles[7] does not exist"),
    ("particles.bonds.stiffness", "unknown field 'stiffness' in bonds"),
    ("interactions[pgs].restitution", "needs a pair"),
    ("interactions[pgs,lactose].restitution", "no species 'lactose'"),
    ("press.tooling.interactions.static_friction", "needs a species or '*'"),
    ("press.nozzle.speed", "unknown block 'nozzle'"),
    ("geometry.x", "unknown block 'geometry'"),
    ("bogus", "unknown field 'bogus' in top"),
    ("species..density", "cannot read it"),
])  # fmt: skip
def test_unknown_paths_name_the_path(blend, path, why):
    with pytest.raises(ValueError) as err:
        point_config(blend, {path: 1.0})
    assert f"'{path}'" in str(err.value) and why in str(err.value)


def test_bad_values(blend):
    with pytest.raises(ValueError, match="'seed'.*must be an integer"):
        point_config(blend, {"seed": 1.5})
    with pytest.raises(ValueError, match="not a finite number"):
        point_config(blend, {"species.pgs.density": float("nan")})


@pytest.mark.parametrize("value, dim", [(1e9, "pressure"), (-9.2e-5, "force"), (2.42e9, "stiffness_per_area"),
                                        (1440.0, "density"), (2.2e-5, "length"), (1.0 / 3.0, "time"),
                                        (123456.789, "pressure"), (0.05, "velocity")])  # fmt: skip
def test_written_values_read_back_exactly(value, dim):
    assert parse_quantity(format_value(value, dim), dim, "x") == value


def test_written_config_loads_with_values_applied(tmp_path):
    out = write_point_config(SMALL, {"species.pgs.shear_modulus": 2e7,
                                     "species.*.interaction.pull_off_force": -3e-5,
                                     "particles.bonds.critical_shear_stress": 1.2e4,
                                     "press.tooling.die_interactions.*.static_friction": 0.25,
                                     "press.compaction.target_pressure": 1.5e5, "seed": 5},
                             tmp_path / "point" / "p.yaml")  # fmt: skip
    text = out.read_text()
    assert text.startswith("# design point written by calibration.dem_config") and "template sha256" in text
    assert not list(out.parent.glob(".*tmp*"))  # written atomically: no temporary left
    cfg = load_config(out)
    pgs = cfg.materials[0]
    assert pgs.shear_modulus == 2e7 and pgs.interaction.pull_off_force == -3e-5
    assert cfg.seed == 5 and cfg.bonds.tau_c.min() == cfg.bonds.tau_c.max() == 1.2e4
    assert cfg.press.settings.target_pressure == 1.5e5
    die = cfg.press.tooling.die_interactions["pgs"]
    assert die.static_friction == 0.25 and die.pull_off_force == -2.5e-6
