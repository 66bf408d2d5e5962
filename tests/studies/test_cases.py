"""Study case configs (calibration.studies.cases): the mixture is mixed, the outer shapes have
equal volumes, the multisphere primaries equal-volume, and the calibrated values land where
they belong.  No DEM run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from calibration.studies import cases

ROOT = Path(__file__).resolve().parents[2]
SETTINGS = {
    "scale": {"die_diameter": 6e-4, "die_height": 9e-4, "fill_height": 8e-4, "outer_size": 1.2e-4,
              "primary_radius": 2.5e-5, "target_solid_fraction": 0.45},
    "press": {"press.compaction.branch_pressures": []},
    "mixture": {"granules": 6, "pgs_fraction": 0.5, "overrides": {}},
    "particles": {"material": "pgs", "granules": 2, "overlap_ratio": 0.3, "spheroid_aspect": 2.0,
                  "target_solid_fraction": 0.4, "overrides": {}},
    "clusters": {"material": "pgs", "granules": 3, "overrides": {}},
}  # fmt: skip


def _template(name):
    return yaml.safe_load((ROOT / "data" / "reference" / "templates" / f"{name}.yaml").read_text())


def test_mixture_is_mixed_not_layered():
    """Over several seeds the PGS and MCC granule centres share the fill height (a layered fill
    puts every PGS centre below every MCC one)."""
    from dem.config import config_from_dict

    layered = 0
    for seed in range(1, 6):
        cfg = cases.case_config("mixture", "mixture", _template("blend"), SETTINGS, {}, seed)
        assert [b["species"] for b in cfg["particles"]] == ["pgs", "mcc"]
        assert sum(len(b["centers"]) for b in cfg["particles"]) == 6
        run = config_from_dict(cfg)
        z = run.positions[:, 2]
        zp, zm = z[run.species == 0], z[run.species == 1]
        layered += zp.max() < zm.min() or zm.max() < zp.min()
        assert run.bonds.n_bonds > 0
    assert layered <= 1


def test_outer_shapes_have_equal_volumes():
    from dem.outer_shapes import OuterShape

    v = [
        OuterShape(s, cases.equal_volume_size(s, 1e-4)).volume
        for s in ("sphere", "cylinder", "cube", "rhombohedron")
    ]
    assert np.allclose(v, 4 / 3 * math.pi * 1e-12, rtol=1e-9)


@pytest.mark.parametrize("kind", ["quad", "triple", "dual", "spheroid"])
def test_multisphere_primaries_have_the_volume_of_the_sphere(kind):
    from dem.mass_properties import mass_properties

    shape = cases.multisphere_primary(kind, 2.5e-5, 0.3, 2.0)
    assert mass_properties(shape, 1.0, 30).volume == pytest.approx(4 / 3 * math.pi * 2.5e-5**3, rel=0.02)


def test_calibrated_values_go_to_their_species_and_blocks():
    values = {"pgs": {"species.pgs.shear_modulus": 2e7, "particles.bonds.critical_normal_stress": 5e3},
              "mcc": {"species.mcc.interaction.pull_off_force": -5e-5}}  # fmt: skip
    cfg = cases.case_config("mixture", "mixture", _template("blend"), SETTINGS, values, 1)
    pgs, mcc = cfg["species"]
    assert pgs["shear_modulus"] == "2e7 Pa" or float(pgs["shear_modulus"].split()[0]) == 2e7
    assert float(mcc["interaction"]["pull_off_force"].split()[0]) == -5e-5
    bonds = {b["species"]: b["bonds"]["critical_normal_stress"] for b in cfg["particles"]}
    assert float(bonds["pgs"].split()[0]) == 5e3 and bonds["mcc"] == "3 kPa"  # mcc keeps the template's
    one = cases.case_config("clusters", "cube", _template("pgs"), SETTINGS, values, 1)
    assert one["particles"][0]["shape"] == "cube"
    assert float(one["species"][0]["shear_modulus"].split()[0]) == 2e7
    assert "mcc" not in [s["name"] for s in one["species"]]
