"""The DEM side of the discrepancy workflow without DEM runs: the effect switches
(calibration.effects), a press run's curves (calibration.run_curves) on a constructed run file,
the synthetic measurement noise (calibration.synthesize.add_noise), the set-up validation
(calibration.discrepancy_runs) and the DEM-backed model's algebra (calibration.dem_model) on
constructed run curves with a known linear effect."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.special import gamma

from calibration.dem_config import point_config, read_value
from calibration.dem_model import DEMModel
from calibration.discrepancy.observations import Layout
from calibration.discrepancy_runs import (
    DiscrepancySetup,
    needs_power,
    parse_probe,
    probe_effects,
    probe_names,
    unprobed,
)
from calibration.effects import effect_values, off_values, parse_effects, weibull_modulus_for_cv
from calibration.parameters import ParameterSpace
from calibration.run_curves import run_curves
from calibration.synthesize import REALISTIC_NOISE, add_noise, curveset_of
from dem.press.dataset import press_dataset, write_press_run
from dem.press.records import STAGES

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "data/reference/templates/pgs.yaml"


# --------------------------------------------------------------------------- effects
@pytest.mark.parametrize("cv", [0.05, 0.2, 0.4, 0.8])
def test_weibull_modulus_gives_the_asked_coefficient_of_variation(cv):
    m = weibull_modulus_for_cv(cv)
    got = math.sqrt(gamma(1 + 2 / m) / gamma(1 + 1 / m) ** 2 - 1)
    assert got == pytest.approx(cv, rel=1e-8)
    # independent check by sampling the Weibull law of that modulus
    x = np.random.default_rng(1).weibull(m, 200_000)
    assert x.std() / x.mean() == pytest.approx(cv, rel=0.02)


def test_effect_switches_set_the_template_fields():
    on = effect_values({"wall_friction": 0.4, "plasticity": 0.6})
    cfg = point_config(yaml.safe_load(TEMPLATE.read_text()), {**off_values(), **on})
    assert read_value(cfg, "press.tooling.die_interactions.*.static_friction") == 0.4
    assert read_value(cfg, "species.pgs.interaction.plasticity_ratio") == 0.6
    assert read_value(cfg, "species.pgs.interaction.rolling_friction") == 0.0  # off, not the template's 0.208
    assert read_value(cfg, "species.pgs.interaction.surface_energy") == 0.0
    assert read_value(cfg, "press.tooling.interactions.*.static_friction") == 0.3  # the punches keep theirs
    assert "weibull_modulus" not in cfg["particles"][0]["bonds"]
    cfg = point_config(cfg, effect_values({"bond_strength_scatter": 0.3}))
    assert cfg["particles"][0]["bonds"]["weibull_modulus"] == pytest.approx(weibull_modulus_for_cv(0.3))


def test_adhesion_leaves_the_tooling_without_surface_energy():
    """The adhesion switch sets the particles' surface energy; punches, die wall and tester
    plates (which take the species' value of any field they do not list) keep zero."""
    import copy

    from dem.config import config_from_dict

    base = yaml.safe_load(TEMPLATE.read_text())
    cfg = point_config(base, {**off_values(), **effect_values({"adhesion": 0.4, "plasticity": 0.5})})
    rc = config_from_dict(copy.deepcopy(cfg))
    assert [m.interaction.surface_energy for m in rc.materials] == [0.4]
    tool = rc.press.tooling
    for inter in (tool.interactions, tool.die_interactions):
        assert {k: v.surface_energy for k, v in inter.items()} == {"pgs": 0.0}
        assert {k: v.plasticity_ratio for k, v in inter.items()} == {"pgs": 0.5}  # the rest: the species'
    assert tool.interactions["pgs"].pull_off_force == pytest.approx(-2.5e-6)  # the template's f0 stays
    # the order of the switches does not matter (die_interactions is created from interactions)
    alone = point_config(base, effect_values({"adhesion": 0.4}))
    assert read_value(alone, "press.tooling.die_interactions.*.surface_energy") == 0.0


def test_effect_errors_name_the_effect_and_the_range():
    with pytest.raises(ValueError, match=r"wall_friction.*\[0, 0.8\]"):
        effect_values({"wall_friction": 1.5})
    with pytest.raises(ValueError, match="unknown effect 'friction'.*wall_friction"):
        parse_effects(["friction=0.2"])
    with pytest.raises(ValueError, match="expected NAME=VALUE"):
        parse_effects(["plasticity"])
    with pytest.raises(ValueError, match="untestable"):
        effect_values({"rate": 0.0})
    assert parse_effects(["plasticity=0.5", "adhesion=0.1"]) == {"plasticity": 0.5, "adhesion": 0.1}


# --------------------------------------------------------------------------- run curves
AREA = math.pi * (1.0e-3) ** 2 / 4
H0, P_MAX = 1.0e-3, 1.0e5


def _rows():
    rows, t = [], 0.0

    def add(stage, p, vol, ratio=1.0):
        nonlocal t
        t += 1e-5
        rows.append({"time": t, "stage": STAGES.index(stage), "upper_punch_force": p * AREA,
                     "upper_punch_pressure": p, "lower_punch_pressure": ratio * p,
                     "lower_punch_force": ratio * p * AREA,
                     "tablet_volume": vol, "thickness": vol / AREA, "solid_fraction": 0.3,
                     "intact_bonds": 10})  # fmt: skip

    add("fill", 0.0, AREA * 2 * H0)
    add("compaction", 0.0, AREA * 1.1 * H0)  # not yet touching
    for k in range(1, 31):
        p = P_MAX * (k / 30) ** 2
        if k == 12:
            p *= 0.6  # a rearrangement drop, left out of the envelope
        add("compaction", p, AREA * H0 * (1 - 0.4 * math.sqrt(P_MAX * (k / 30) ** 2 / P_MAX)), ratio=0.8)
    for k in range(1, 11):  # unloading: elastic recovery of 2 % of V0, one record repeats its pressure
        p = P_MAX * (1 - k / 10) if k != 5 else P_MAX * 0.6
        add("unloading", p, AREA * H0 * (0.6 + 0.02 * (1 - p / P_MAX)))
    return rows


@pytest.fixture(scope="module")
def run_ds(tmp_path_factory):
    root = tmp_path_factory.mktemp("run")
    res = {"max_pressure": P_MAX, "tensile_strength": 5e4, "hardness": 0.1, "min_thickness": 0.6 * H0}
    branch = {"max_pressure": 4e4, "tensile_strength": 2e4, "hardness": 0.04, "min_thickness": 0.7 * H0}
    progress = {"rows": _rows(), "results": res, "warnings": [], "branches": {"40000": branch}}
    ds = press_dataset(progress, {"shear_modulus": (1e7, "Pa")}, {"seed": 1})
    (root / "work").mkdir()
    write_press_run(root / "run.nc", ds, root / "work")
    import xarray as xr

    with xr.open_dataset(root / "run.nc") as d:
        return d.load()


def test_run_curves_loading_envelope_transmission_and_unloading(run_ds):
    c = run_curves(run_ds)
    pu, pl, v = c["loading"]
    assert np.all(np.diff(pu) > 0) and len(pu) == 29  # 30 loaded records, the drop left out
    np.testing.assert_allclose(pl / pu, 0.8)
    v0 = 1 - 0.4 * math.sqrt((1 / 30) ** 2)  # V0 / (A H0) at the first loaded record
    np.testing.assert_allclose(v, (v0 - (1 - 0.4 * np.sqrt(pu / P_MAX))) / v0, atol=1e-12)
    up, uv = c["unloading"]
    assert up[0] == pytest.approx(P_MAX)  # starts at the peak (the last compaction record)
    assert np.all(np.diff(up) < 0)  # strictly falling: the repeated pressure is left out
    np.testing.assert_allclose(uv, (v0 - (0.6 + 0.02 * (1 - up / P_MAX))) / v0, atol=1e-12)
    np.testing.assert_allclose(c["strength"][0], [4e4, P_MAX])
    np.testing.assert_allclose(c["strength"][1], [2e4, 5e4])


def test_noise_level_zero_is_exact_and_the_noise_has_its_stated_size(run_ds):
    c = run_curves(run_ds)
    exact = add_noise(c, 0.0, np.random.default_rng(0))
    for a, b in zip(exact["loading"], c["loading"], strict=True):
        np.testing.assert_array_equal(a, b)
    gains, strength = [], []
    rng = np.random.default_rng(3)
    for _ in range(400):
        n = add_noise(c, 1.0, rng)
        up, _ = n["unloading"]
        assert np.all(np.diff(up) < 0) and np.all(up > 0)
        assert np.all(np.diff(n["loading"][0]) > 0) and np.all(n["loading"][0] > 0)
        gains.append(n["strength"][0][1] / P_MAX - 1.0)  # the strength pressures carry the gain only
        strength.append(n["strength"][1][1] / 5e4 - 1.0)
    assert np.std(gains) == pytest.approx(REALISTIC_NOISE["pressure_gain"], rel=0.15)
    assert np.std(strength) == pytest.approx(REALISTIC_NOISE["strength_cv"], rel=0.15)


# --------------------------------------------------------------------------- set-up
SPACE = [{"name": "shear_modulus", "low": 6e6, "high": 2.5e7, "units": "Pa", "scale": "log",
          "target": "species.pgs.shear_modulus"}]  # fmt: skip


def test_setup_errors_name_the_key_and_range():
    base = {"template": str(TEMPLATE), "parameters": SPACE}
    DiscrepancySetup.from_dict(base)
    for bad, match in (({"n_design": 1}, r"n_design.*\[3, 200\]"), ({"effects": ["rate"]}, "effects.*rate"),
                       ({"probe": {"plasticity": 2.0}}, r"probe.plasticity.*\(0, 0.9\]"),
                       ({"probe_at": "middle"}, "probe_at"), ({"colour": 1}, "'colour' is not a key"),
                       ({"probe_seeds": 5}, "probe_seeds")):  # fmt: skip
        with pytest.raises(ValueError, match=match):
            DiscrepancySetup.from_dict({**base, **bad}, where="x.yaml")
    with pytest.raises(ValueError, match="template.*names no file"):
        DiscrepancySetup.from_dict({**base, "template": "nope.yaml"})


def test_probe_names_cover_every_seed_of_variance_effects():
    s = DiscrepancySetup.from_dict({"template": str(TEMPLATE), "parameters": SPACE, "reference_seeds": 3,
                                    "probe_seeds": 2,
                                    "effects": ["wall_friction", "bond_strength_scatter"]})  # fmt: skip
    names = probe_names(s)
    scatter = [f"bond_strength_scatter_s{k}" for k in (1, 2, 3)]
    assert names == ["ref_s1", "ref_s2", "ref_s3", "wall_friction_s1", "wall_friction_s2", *scatter]
    assert [parse_probe(n) for n in names[:1] + names[-1:]] == [(None, 1), ("bond_strength_scatter", 3)]


def test_an_effect_that_needs_another_is_probed_with_it_on():
    """Adhesion (the EEPA surface energy) acts only on plastic contacts: its probe runs have
    plasticity on at plasticity's probe step; without plasticity among the effects it gets none."""
    both = DiscrepancySetup.from_dict({"template": str(TEMPLATE), "parameters": SPACE, "reference_seeds": 2,
                                       "effects": ["plasticity", "adhesion"],
                                       "probe": {"plasticity": 0.4}})  # fmt: skip
    names = probe_names(both)
    assert names == ["ref_s1", "ref_s2", "plasticity_s1", "plasticity_s2", "adhesion_s1", "adhesion_s2"]
    assert probe_effects(both, "adhesion_s2") == {"adhesion": 0.4, "plasticity": 0.4}
    assert probe_effects(both, "plasticity_s1") == {"plasticity": 0.4}
    assert probe_effects(both, "ref_s1") == {}
    assert unprobed(both) == {}
    assert needs_power(both, "adhesion") == pytest.approx(1 / 3)  # 1 / (2 n), n = 1.5 (the default)
    alone = DiscrepancySetup.from_dict({"template": str(TEMPLATE), "parameters": SPACE, "reference_seeds": 2,
                                        "effects": ["wall_friction", "adhesion"]})  # fmt: skip
    assert probe_names(alone) == ["ref_s1", "ref_s2", "wall_friction_s1", "wall_friction_s2"]
    assert list(unprobed(alone)) == ["adhesion"]
    # with plasticity at two levels, adhesion is probed at both (the _N2 runs: plasticity 0.85)
    two = DiscrepancySetup.from_dict({"template": str(TEMPLATE), "parameters": SPACE, "reference_seeds": 2,
                                      "effects": ["plasticity", "adhesion"],
                                      "probe": {"plasticity": [0.5, 0.85]}})  # fmt: skip
    assert probe_names(two)[-2:] == ["adhesion_N2_s1", "adhesion_N2_s2"]
    assert probe_effects(two, "adhesion_N2_s2") == {"adhesion": 0.4, "plasticity": 0.85}
    assert probe_effects(two, "plasticity_L2_s1") == {"plasticity": 0.85}
    assert probe_effects(two, "adhesion_s1") == {"adhesion": 0.4, "plasticity": 0.5}


# --------------------------------------------------------------------------- DEM model algebra
def _curves(theta: float, phi: float, seed: int, gain: float = 0.0) -> dict:
    """Constructed run curves: C = (0.3 + 0.1 theta) sqrt(p / P) + 0.01 seed offset; the effect
    lowers the transmission ratio by 0.2 phi; ``gain`` scales the recovery on unloading by
    1 + gain; strength 1e4 (1 + theta) at two levels."""
    p = np.linspace(1e3, 1.05 * P_MAX, 80)
    c = (0.3 + 0.1 * theta) * np.sqrt(p / P_MAX) + 0.01 * seed
    up = p[::-1]
    uc = c[-1] - 0.01 * (1 + gain) * (1 - up / up[0])
    s = 1e4 * (1 + theta) * (1 + 0.05 * seed) * np.ones(2)
    return {"loading": (p, (1 - 0.2 * phi) * p, c), "unloading": (up, uc),
            "strength": (np.array([4e4, P_MAX]), s)}


def test_dem_model_reproduces_a_linear_effect_and_carries_the_seed_scatter():
    space = ParameterSpace.from_dict([{"name": "a", "low": 0.0, "high": 1.0, "units": "1", "scale": "linear",
                                       "target": "seed"}])  # fmt: skip
    U = np.linspace(0, 1, 7)[:, None]
    design = [_curves(u, 0.0, 0) for u in U[:, 0]]
    refs = [_curves(0.5, 0.0, k) for k in (-1, 0, 1)]
    probes = {"wall_friction": [_curves(0.5, 0.3, k) for k in (-1, 0, 1)]}
    model = DEMModel(space, U, design, refs, probes, {"wall_friction": 0.3}, np.array([0.5]))
    cfg = {"loading_segments": {"S1": [0.03, 0.1], "S2": [0.1, 0.4], "S3": [0.4, 0.95]}}
    layout = Layout.from_measured(curveset_of([_curves(0.4, 0.2, k) for k in (-1, 0, 1)]), cfg)
    truth = layout.mean_vector(curveset_of([_curves(0.4, 0.2, 0)]))
    got = model.predict(np.array([0.4]), {"wall_friction": 0.2}, layout)
    ratio = layout.observable == "transmission_ratio"
    np.testing.assert_allclose(got[ratio], truth[ratio], atol=1e-9)  # the fingerprint is exact here
    loading = layout.observable == "loading_volume_reduction"
    np.testing.assert_allclose(got[loading], truth[loading], atol=2e-3)  # the Kriging model of the design
    cov = np.diag(model.model_covariance(np.array([0.4]), layout))
    # the seed offsets 0.01 seed (seeds -1, 0, 1) give a loading variance of 1e-4 per entry
    assert np.all(cov[loading] >= 0.9e-4)
    assert np.all(cov[loading] <= 1.5e-4)


def test_fingerprint_noise_is_the_seed_scatter_of_the_probe_differences():
    """Probe runs whose effect differs per seed (0.3 (1 + delta), delta = -0.5, 0, 0.5): on the
    transmission ratio d_k = -0.2 (1 + delta_k) per unit strength, so the fingerprint's variance
    there is var(d) / n = 0.04 * 0.25 / 3; where probe and reference share the packing exactly
    (the loading curve), none; on the replicate-scatter entries (one SD from all seeds each),
    the sampling variance of two log SDs."""
    space = ParameterSpace.from_dict([{"name": "a", "low": 0.0, "high": 1.0, "units": "1", "scale": "linear",
                                       "target": "seed"}])  # fmt: skip
    U = np.linspace(0, 1, 7)[:, None]
    design = [_curves(u, 0.0, 0) for u in U[:, 0]]
    refs = [_curves(0.5, 0.0, k) for k in (-1, 0, 1)]
    per_seed = zip((-0.5, 0, 0.5), (-1, 0, 1), strict=True)
    probes = {"wall_friction": [_curves(0.5, 0.3 * (1 + dk), k) for dk, k in per_seed],
              "rolling_resistance": [_curves(0.5, 0.3, k) for k in (-1, 0, 1)]}  # fmt: skip
    steps = {"wall_friction": 0.3, "rolling_resistance": 0.3}
    model = DEMModel(space, U, design, refs, probes, steps, np.array([0.5]))
    cfg = {"loading_segments": {"S1": [0.03, 0.1], "S2": [0.1, 0.4], "S3": [0.4, 0.95]}}
    layout = Layout.from_measured(curveset_of([_curves(0.4, 0.2, k) for k in (-1, 0, 1)]), cfg)
    noise = model.fingerprint_noise(layout)
    var = np.sum(noise["wall_friction"] ** 2, axis=0)
    ratio = layout.observable == "transmission_ratio"
    np.testing.assert_allclose(var[ratio], 0.04 * 0.25 / 3, rtol=1e-9)
    # the strength SD over the 3 seeds (dof 2) of the probe set and of the reference set, each
    # ln s with variance psi'(1)/4 = pi^2/24, per unit strength (step 0.3)
    log_sd = layout.observable == "strength_log_sd"
    assert log_sd.sum() == 2
    np.testing.assert_allclose(var[log_sd], 2 * np.pi**2 / 24 / 0.3**2, rtol=1e-9)
    assert np.max(np.abs(var[~ratio & ~log_sd])) < 1e-20
    same = np.sum(noise["rolling_resistance"] ** 2, axis=0)  # the same effect at every seed
    assert np.max(np.abs(same[~log_sd])) < 1e-20


def _gap(d):
    return {"all": {"overall": {"D": d}}}


def test_summary_section_shows_each_case_from_the_dataset():
    """The workflow summary's discrepancy section is drawn from the dataset's disc_* variables:
    a named case with its interval and both gaps, a `none` case without a strength."""
    from calibration.discrepancy_report import FIGURES, dataset_markdown
    from calibration.pipeline.discrepancy_stage import verdict_dataset

    cands = {"wall_friction": {"score": 9.1, "identifiability": 0.9, "LR": 106.0, "p_value": 0.001,
                               "mde": 0.05, "testable": True},
             "rate": {"testable": False}}  # fmt: skip
    seg = {"S1": {"chi2_per_n": 1.2, "p": 0.3}}
    named = {"decision": "named", "effect": "wall_friction", "strength": {"value": 0.355, "low": 0.285,
             "high": 0.424, "noise_aware": {"value": 0.4, "low": 0.3, "high": 0.5, "attenuation": 0.89}},
             "gap_before": _gap(1.33), "gap_after": _gap(0.5), "candidates": cands,
             "discrepancy_map": seg, "confirmation": {"confirmed": True, "gap_before": _gap(3.09),
                                                      "gap_after": _gap(2.52)}}  # fmt: skip
    none = {"decision": "none", "effect": None, "strength": None, "gap_before": _gap(0.9),
            "gap_after": _gap(0.9), "candidates": cands, "discrepancy_map": seg,
            "confirmation": {"confirmed": None}}  # fmt: skip
    ds = verdict_dataset({"hidden": named, "clean": none})
    assert ds["disc_strength_noise_aware_high"].sel(dcase="hidden").item() == 0.5
    assert np.isnan(ds["disc_strength_noise_aware"].sel(dcase="clean").item())
    text = dataset_markdown(ds)
    rows = {line.split(" | ")[0].strip("| "): line for line in text.splitlines() if "->" in line}
    expect = "| named | wall_friction | 0.355 [0.285, 0.424] | 1.33 -> 0.5 | 3.09 -> 2.52 | yes |"
    assert expect in rows["hidden"]
    assert "| none | - | - | 0.9 -> 0.9 | n/a -> n/a | n/a |" in rows["clean"]
    assert "| hidden | rate | no | n/a | n/a | n/a | n/a |" in text
    assert all(f"(discrepancy/hidden/{f}.png)" in text for f in FIGURES)


def _space():
    return ParameterSpace.from_dict([{"name": "a", "low": 0.0, "high": 1.0, "units": "1", "scale": "linear",
                                      "target": "seed"}])  # fmt: skip


def _two_level_model():
    """Rolling resistance probed at 0.2 and 0.5 whose transmission-ratio response is -0.2 x
    0.3 at 0.2 and -0.2 x 0.1 at 0.5 (rises, then falls back: not linear in the strength);
    bond-strength scatter (a variance effect) at its single step 0.4 with -0.2 x 0.3."""
    U = np.linspace(0, 1, 7)[:, None]
    design = [_curves(u, 0.0, 0) for u in U[:, 0]]
    seeds = (-1, 0, 1)
    refs = [_curves(0.5, 0.0, k) for k in seeds]
    probes = {"rolling_resistance": [_curves(0.5, 0.3, k) for k in seeds],
              "bond_strength_scatter": [_curves(0.5, 0.3, k) for k in seeds]}  # fmt: skip
    levels = {"rolling_resistance": [(0.5, [_curves(0.5, 0.1, k) for k in seeds])]}
    steps = {"rolling_resistance": 0.2, "bond_strength_scatter": 0.4}
    model = DEMModel(_space(), U, design, refs, probes, steps, np.array([0.5]), levels=levels)
    cfg = {"loading_segments": {"S1": [0.03, 0.1], "S2": [0.1, 0.4], "S3": [0.4, 0.95]}}
    layout = Layout.from_measured(curveset_of([_curves(0.4, 0.2, k) for k in seeds]), cfg)
    return model, layout


@pytest.mark.parametrize(("phi", "shift"), [
    (0.1, -0.2 * 0.3 * 0.5),                          # on [0, l1]: linear from 0
    (0.2, -0.2 * 0.3),                                # the first knot
    (0.35, -0.2 * (0.3 + 0.5 * (0.1 - 0.3))),         # halfway between the knots
    (0.5, -0.2 * 0.1),                                # the second knot
    (0.6, -0.2 * (0.1 + (0.1 / 0.3) * (0.1 - 0.3))),  # beyond: the last segment's slope
])  # fmt: skip
def test_dem_model_response_is_piecewise_linear_through_the_probe_levels(phi, shift):
    model, layout = _two_level_model()
    assert model.probe_levels["rolling_resistance"] == (0.2, 0.5)
    th = np.array([0.4])
    ratio = layout.observable == "transmission_ratio"
    d = model.predict(th, {"rolling_resistance": phi}, layout) - model.predict(th, {}, layout)
    np.testing.assert_allclose(d[ratio], shift, atol=1e-12)
    assert np.max(np.abs(d[~ratio])) < 1e-12  # the constructed effect moves only the ratio


@pytest.mark.parametrize("phi", [0.1, 0.4, 0.8])
def test_variance_effect_response_is_quadratic_in_the_strength(phi):
    """A variance effect's signal has zero slope at 0: (phi / step)^2 times its probe response."""
    model, layout = _two_level_model()
    th = np.array([0.4])
    ratio = layout.observable == "transmission_ratio"
    d = model.predict(th, {"bond_strength_scatter": phi}, layout) - model.predict(th, {}, layout)
    np.testing.assert_allclose(d[ratio], -0.2 * 0.3 * (phi / 0.4) ** 2, atol=1e-12)


def test_probe_levels_are_validated_named_and_parsed():
    from calibration.discrepancy_runs import parse_probe_level

    s = DiscrepancySetup.from_dict({"template": str(TEMPLATE), "parameters": SPACE, "reference_seeds": 2,
                                    "effects": ["rolling_resistance"],
                                    "probe": {"rolling_resistance": [0.2, 0.5]}})  # fmt: skip
    assert s.probe_levels("rolling_resistance") == (0.2, 0.5) and s.probe_step("rolling_resistance") == 0.2
    names = probe_names(s)
    assert names == ["ref_s1", "ref_s2", "rolling_resistance_s1", "rolling_resistance_s2",
                     "rolling_resistance_L2_s1", "rolling_resistance_L2_s2"]  # fmt: skip
    assert parse_probe_level(names[-1]) == ("rolling_resistance", 2, 2)
    assert parse_probe_level("rolling_resistance_s2") == ("rolling_resistance", 1, 2)
    assert parse_probe("rolling_resistance_L2_s1") == ("rolling_resistance", 1)
    for bad in ([0.5, 0.2], [0.2, 0.9], []):
        with pytest.raises(ValueError, match=r"probe.rolling_resistance.*rising list"):
            DiscrepancySetup.from_dict({"template": str(TEMPLATE), "parameters": SPACE,
                                        "probe": {"rolling_resistance": bad}})  # fmt: skip


def test_response_curve_and_mde_follow_the_models_response():
    """The screening's g(phi) on the two-level model is the response's own shape (exact here:
    the constructed effect is one direction): 1 at the step, 0.1/0.3 at 0.5; (phi/0.4)^2 for the
    variance effect.  The MDE is where g reaches the needed signal, on the curve below its peak
    and by the kind's law from g(upper) above it; a curve that ends at or below 0 has none."""
    from scipy.stats import norm

    from calibration.discrepancy.fit import Problem, fit
    from calibration.discrepancy.model import Packing
    from calibration.discrepancy.noise import Whitener
    from calibration.discrepancy.screening import (
        detectable_range,
        fingerprints,
        minimum_detectable,
        strength_at,
    )

    model, layout = _two_level_model()
    y = model.predict(np.array([0.4]), {}, layout)
    W = Whitener(np.diag(np.full(layout.n_obs, 1e-4)), np.flatnonzero(layout.train))
    problem = Problem(Packing(model, ()), layout, y, W)
    base = fit(problem, np.random.default_rng(0), 2, max_nfev=50)
    fps = {f.name: f for f in fingerprints(problem, base, model.candidates)}
    grid, g = fps["rolling_resistance"].curve
    for phi, want in ((0.1, 0.5), (0.2, 1.0), (0.35, 2 / 3), (0.5, 1 / 3)):
        assert np.interp(phi, grid, g) == pytest.approx(want, rel=1e-9)  # the knots are grid points
    grid, g = fps["bond_strength_scatter"].curve
    np.testing.assert_allclose(g, (grid / 0.4) ** 2, rtol=1e-9, atol=1e-12)
    by = {c.name: c for c in model.candidates}
    f, c = fps["rolling_resistance"], by["rolling_resistance"]
    assert strength_at(f, c, 0.5) == pytest.approx(0.1, rel=1e-9)  # on the rising segment
    assert strength_at(f, c, 0.9) == pytest.approx(0.18, rel=1e-9)
    assert strength_at(f, c, 1.2) == pytest.approx(0.5 * 1.2 * 3, rel=1e-9)  # never reached: law from g(0.5)
    minimum_detectable(list(fps.values()), model.candidates)
    nf = float(np.linalg.norm(f.F))
    need = norm.ppf(1 - 0.05 / 2) + norm.ppf(0.8)
    assert f.mde == pytest.approx(strength_at(f, c, need / (nf * 0.2)), rel=1e-12)
    # the response rises to 1 at 0.2 and falls to 1/3 at 0.5: g >= 0.5 from 0.1 to 0.425 only
    assert detectable_range(f, 0.5) == pytest.approx((0.1, 0.425), rel=1e-9)
    assert detectable_range(f, 0.2) == pytest.approx((0.04, 0.5), rel=1e-9)
    assert detectable_range(f, 1.2) is None
    f.curve = (grid, -g)  # a response that only ever points away
    assert strength_at(f, c, 0.5) is None


def test_verdict_summary_shows_the_detectable_range():
    """The candidates table of the verdict report gives each candidate's detectable range, '-' where
    no strength in range reaches the plain MDE's signal."""
    from calibration.discrepancy_report import summary_markdown

    cands = {"rolling_resistance": {"testable": True, "mde": 0.1, "detectable_range": [0.1, 0.425],
                                    "probe_levels": [0.2, 0.5]},
             "plasticity": {"testable": True, "mde": 1.2, "detectable_range": None}}  # fmt: skip
    md = summary_markdown({"decision": "none", "effect": None, "candidates": cands})
    row = {ln.split("|")[1].strip(): ln for ln in md.splitlines() if ln.startswith("| ")}
    assert "detectable range" in md and "| 0.1-0.425 | 0.2, 0.5 |" in row["rolling_resistance"]
    assert "| - |" in row["plasticity"]


def test_a_packing_seed_that_cannot_be_placed_is_replaced_reproducibly():
    """At the tiny scale with 23 um primaries packing seed 18003 cannot place its 5 granules
    (a Tier-B data replicate stopped on it); placeable_config takes the next seed of its
    sequence that places them and keeps a seed that places as it is."""
    import copy

    from calibration.dem_config import point_config
    from calibration.pipeline.dem_stage import apply_overrides
    from calibration.synthesize import PLACEMENT_STEP, placeable_config
    from dem.config import ConfigError, config_from_dict

    setup = yaml.safe_load((ROOT / "config/discrepancy/tiny.yaml").read_text())["model"]
    base = apply_overrides(yaml.safe_load(TEMPLATE.read_text()),
                           {**setup["overrides"], "particles.primary_radius": 2.3e-5})  # fmt: skip
    with pytest.raises(ConfigError, match="placed only"):  # the premise: this seed does not place
        config_from_dict(copy.deepcopy(point_config(base, {**off_values(), "seed": 18003})))
    cfg = placeable_config(base, off_values(), 18003)
    assert cfg["seed"] == 18003 + PLACEMENT_STEP
    assert placeable_config(base, off_values(), 18003)["seed"] == cfg["seed"]  # reproducible
    assert placeable_config(base, off_values(), 18001)["seed"] == 18001
    with pytest.raises(ValueError, match="packing seed 18003: no random placement in 1 tries"):
        placeable_config(base, off_values(), 18003, tries=1)


def _conditional_model():
    """Plasticity probed at 0.5 (transmission ratio -0.2 x 0.3); adhesion probed at 0.8 with
    plasticity on at 0.5 (the same ratio, and the unloading recovery 11 times that of the
    plasticity runs)."""
    U = np.linspace(0, 1, 7)[:, None]
    design = [_curves(u, 0.0, 0) for u in U[:, 0]]
    seeds = (-1, 0, 1)
    refs = [_curves(0.5, 0.0, k) for k in seeds]
    probes = {"plasticity": [_curves(0.5, 0.3, k) for k in seeds],
              "adhesion": [_curves(0.5, 0.3, k, gain=10.0) for k in seeds]}  # fmt: skip
    model = DEMModel(_space(), U, design, refs, probes, {"plasticity": 0.5, "adhesion": 0.8}, np.array([0.5]),
                     conditional={"adhesion": ("plasticity", 0.5, 1 / 3)})  # fmt: skip
    cfg = {"loading_segments": {"S1": [0.03, 0.1], "S2": [0.1, 0.4], "S3": [0.4, 0.95]}}
    layout = Layout.from_measured(curveset_of([_curves(0.4, 0.2, k) for k in seeds]), cfg)
    return model, layout, probes


@pytest.mark.parametrize("phi_p", [0.0, 0.125, 0.5, 0.8])
def test_a_conditional_effect_acts_with_the_effect_it_needs_by_the_eepa_power_law(phi_p):
    """r_adhesion(phi; phi_p) = (phi_p / 0.5)^(1/3) (phi / 0.8) D, D the adhesion probe runs minus
    the plasticity probe runs of the same seeds; nothing while plasticity is off."""
    model, layout, probes = _conditional_model()
    assert {c.name: c.needs for c in model.candidates} == {"plasticity": (), "adhesion": ("plasticity",)}
    th = np.array([0.4])
    v = {k: layout.mean_vector(curveset_of(r)) for k, r in probes.items()}
    D = v["adhesion"] - v["plasticity"]
    unl = layout.observable == "unloading_volume_reduction"
    assert np.all(np.abs(D[unl]) > 0) and np.max(np.abs(D[~unl])) < 1e-12
    plastic = model.predict(th, {"plasticity": phi_p}, layout)
    got = model.predict(th, {"plasticity": phi_p, "adhesion": 0.4}, layout) - plastic
    np.testing.assert_allclose(got, (phi_p / 0.5) ** (1 / 3) * 0.5 * D, atol=1e-12)


@pytest.mark.parametrize("phi_p", [0.25, 0.5, 0.675, 0.85, 0.9])
def test_a_conditional_effect_follows_its_response_measured_at_the_needed_effects_levels(phi_p):
    """Plasticity probed at 0.5 and 0.85, adhesion at both: its response D2 at 0.85 is a fifth of
    D1 at 0.5 (unloading gain 2 against 10: the tablet-scale response falls, as measured on the
    DEM, where the EEPA law says it grows by 1.19).  r(0.4; phi_p) is (phi_p/0.5)^(1/3) 0.5 D1
    below 0.5, linear from D1 to D2 between the levels, and 0.5 D2 above 0.85."""
    model0, layout, probes = _conditional_model()
    seeds = (-1, 0, 1)
    plast2 = [_curves(0.5, 0.51, k) for k in seeds]
    adh2 = [_curves(0.5, 0.51, k, gain=2.0) for k in seeds]
    U = np.linspace(0, 1, 7)[:, None]
    design, refs = [_curves(u, 0.0, 0) for u in U[:, 0]], [_curves(0.5, 0.0, k) for k in seeds]
    model = DEMModel(_space(), U, design, refs, probes, {"plasticity": 0.5, "adhesion": 0.8}, np.array([0.5]),
                     levels={"plasticity": [(0.85, plast2)]},
                     conditional={"adhesion": ("plasticity", 0.5, 1 / 3)},
                     conditional_levels={"adhesion": [(0.85, adh2, plast2)]})  # fmt: skip
    v = {k: layout.mean_vector(curveset_of(r)) for k, r in probes.items()}
    D1 = v["adhesion"] - v["plasticity"]
    D2 = layout.mean_vector(curveset_of(adh2)) - layout.mean_vector(curveset_of(plast2))
    unl = layout.observable == "unloading_volume_reduction"
    np.testing.assert_allclose(D2[unl], 0.2 * D1[unl], rtol=1e-9)  # recovery gains 2 against 10
    if phi_p <= 0.5:
        want = (phi_p / 0.5) ** (1 / 3) * D1
    else:
        w = min((phi_p - 0.5) / 0.35, 1.0)
        want = (1 - w) * D1 + w * D2
    th = np.array([0.4])
    got = model.predict(th, {"plasticity": phi_p, "adhesion": 0.4}, layout) - model.predict(
        th, {"plasticity": phi_p}, layout)
    np.testing.assert_allclose(got, 0.5 * want, atol=1e-12)
    if phi_p <= 0.5:  # the same as without the second level
        alone = model0.predict(th, {"plasticity": phi_p, "adhesion": 0.4}, layout)
        np.testing.assert_allclose(got, alone - model0.predict(th, {"plasticity": phi_p}, layout), atol=1e-12)
    with pytest.raises(ValueError, match="levels of the effect adhesion needs must rise"):
        DEMModel(_space(), U, design, refs, probes, {"plasticity": 0.5, "adhesion": 0.8}, np.array([0.5]),
                 conditional={"adhesion": ("plasticity", 0.5, 1 / 3)},
                 conditional_levels={"adhesion": [(0.4, adh2, plast2)]})  # fmt: skip


def test_a_conditional_effect_is_untestable_until_the_effect_it_needs_is_in_the_model():
    from calibration.discrepancy.fit import Problem, fit
    from calibration.discrepancy.model import Packing
    from calibration.discrepancy.noise import Whitener
    from calibration.discrepancy.screening import fingerprints

    model, layout, _ = _conditional_model()
    y = model.predict(np.array([0.4]), {"plasticity": 0.3, "adhesion": 1.0}, layout)
    W = Whitener(np.diag(np.full(layout.n_obs, 1e-4)), np.flatnonzero(layout.train))
    for added, testable in (((), False), (("plasticity",), True)):
        problem = Problem(Packing(model, added), layout, y, W)
        base = fit(problem, np.random.default_rng(0), 2, max_nfev=50)
        f = {f.name: f for f in fingerprints(problem, base, model.candidates)}["adhesion"]
        assert f.testable is testable, f.reason
        if not testable:
            assert f.reason.startswith("acts only with plasticity in the model")
            assert not np.any(f.G)  # exactly no signal while plasticity is off
        else:
            assert f.iota > 0.5  # the unloading: apart from theta's and plasticity's directions
    with pytest.raises(ValueError, match="conditional effect adhesion needs probe runs"):
        u = np.linspace(0, 1, 7)
        DEMModel(_space(), u[:, None], [_curves(x, 0, 0) for x in u], [_curves(0.5, 0, k) for k in (0, 1)],
                 {"adhesion": [_curves(0.5, 0, 0)]}, {"adhesion": 0.8}, np.array([0.5]),
                 conditional={"adhesion": ("plasticity", 0.5, 1 / 3)})  # fmt: skip


@pytest.mark.parametrize("adhesion", [1.0, 0.0])
def test_the_workflow_names_the_needed_effect_then_the_one_that_needs_it(adhesion):
    """Data made by the model's own law (plasticity 0.25; adhesion 1.0 J/m2 acting through it, or
    none): the first iteration can only name plasticity (adhesion has no signal without it), the
    second names adhesion at its hidden strength, or finds nothing more when there is none."""
    from calibration.discrepancy.workflow import run_discrepancy

    model, _, _ = _conditional_model()
    gain = (0.25 / 0.5) ** (1 / 3) * (adhesion / 0.8) * 10.0  # the model's response (test above)
    measured = curveset_of([_curves(0.4, 0.3 * 0.25 / 0.5, k, gain=gain) for k in (-1, 0, 1)])
    cfg = {"layout": {"loading_segments": {"S1": [0.03, 0.1], "S2": [0.1, 0.4], "S3": [0.4, 0.95]}},
           "bootstrap": {"B": 100}}  # fmt: skip
    v = run_discrepancy(model, measured, cfg, seed=1)
    first = v["iterations"][0]
    assert first["decision"]["effect"] == "plasticity"
    assert first["candidates"]["adhesion"]["testable"] is False
    assert v["decision"] == "named", v["reason"]
    want = ["plasticity", "adhesion"] if adhesion else ["plasticity"]
    assert v["effects"] == want and list(v["strengths"]) == want
    assert v["iterations"][1]["candidates"]["adhesion"]["testable"] is True
    assert v["theta_after"]["plasticity"] == pytest.approx(0.25, abs=0.01)
    if adhesion:
        s = v["strengths"]["adhesion"]
        assert s["low"] < adhesion < s["high"] and s["value"] == pytest.approx(adhesion, rel=0.02)
    else:
        assert v["iterations"][1]["decision"]["decision"] == "none"


def test_a_probe_seed_that_stopped_is_left_out_with_its_reference():
    """Probe seed 2 of 3 stopped early (None): the fingerprint and its noise are those of seeds 1
    and 3 against references 1 and 3 alone; the seed scatter still has all three references."""
    U = np.linspace(0, 1, 7)[:, None]
    design = [_curves(u, 0.0, 0) for u in U[:, 0]]
    refs = [_curves(0.5, 0.0, k) for k in (-1, 0, 1)]
    probes = [_curves(0.5, 0.3 * (1 + dk), k) for dk, k in zip((-0.5, 0, 0.5), (-1, 0, 1), strict=True)]
    gap = DEMModel(_space(), U, design, refs, {"wall_friction": [probes[0], None, probes[2]]},
                   {"wall_friction": 0.3}, np.array([0.5]))  # fmt: skip
    two = DEMModel(_space(), U, design, [refs[0], refs[2]], {"wall_friction": [probes[0], probes[2]]},
                   {"wall_friction": 0.3}, np.array([0.5]))  # fmt: skip
    cfg = {"loading_segments": {"S1": [0.03, 0.1], "S2": [0.1, 0.4], "S3": [0.4, 0.95]}}
    layout = Layout.from_measured(curveset_of([_curves(0.4, 0.2, k) for k in (-1, 0, 1)]), cfg)
    th = np.array([0.4])
    d_gap = gap.predict(th, {"wall_friction": 0.2}, layout) - gap.predict(th, {}, layout)
    d_two = two.predict(th, {"wall_friction": 0.2}, layout) - two.predict(th, {}, layout)
    np.testing.assert_allclose(d_gap, d_two, atol=1e-12)
    ratio = layout.observable == "transmission_ratio"
    np.testing.assert_allclose(d_gap[ratio], -0.2 * 0.2, atol=1e-12)  # mean of 0.5x and 1.5x the effect
    np.testing.assert_allclose(gap.fingerprint_noise(layout)["wall_friction"],
                               two.fingerprint_noise(layout)["wall_friction"], atol=1e-12)  # fmt: skip
    with pytest.raises(ValueError, match="effect wall_friction: no probe run finished"):
        DEMModel(_space(), U, design, refs, {"wall_friction": [None, None, None]}, {"wall_friction": 0.3},
                 np.array([0.5]))  # fmt: skip
