"""Micromechanics at the characteristic points (calibration/studies/characteristic.py): the
values at F1's boundaries and the rank correlations of hardness with them."""

import itertools
import math

import numpy as np
import pytest
from scipy.stats import spearmanr

from calibration.studies.characteristic import hardness_correlations, point_times, point_values


def test_values_are_those_of_the_nearest_record_that_has_the_quantity():
    t0 = 2.0
    t = t0 + np.arange(11) * 0.1  # records every 0.1 s after compaction start
    chains = np.where(np.arange(11) % 3 == 0, np.arange(11) * 10.0, np.nan)  # every 3rd record
    comp = {
        "time": t,
        "solid_fraction": 0.2 + 0.03 * np.arange(11),
        "force_chains": chains,
        "intact_bonds": np.linspace(100, 0, 11),
        "intact_bonds_a-a": np.linspace(60, 0, 11),
        "intact_bonds_a-b": np.linspace(40, 0, 11),
    }
    times = point_times({"rearrangement_end_time": 0.41, "breakage_end_time": 0.8, "loading_end_time": 1.0})
    np.testing.assert_allclose(times, [0.0, 0.41, 0.8, 1.0])
    v = point_values(comp, t0, times, {"a-a": 60, "a-b": 40})
    np.testing.assert_allclose(v["solid_fraction"], [0.2, 0.32, 0.44, 0.5])  # records 0, 4, 8, 10
    # force chains only on records 0, 3, 6, 9: nearest to 0.41 s is record 3, to 0.8 s record 9
    np.testing.assert_allclose(v["force_chains"], [0.0, 30.0, 90.0, 90.0])
    np.testing.assert_allclose(v["intact_fraction"], [1.0, 0.6, 0.2, 0.0])
    np.testing.assert_allclose(v["intact_fraction_a-b"], [1.0, 0.6, 0.2, 0.0])
    assert "coordination_number" not in v  # not recorded: left out, not invented


def test_a_point_that_was_not_detected_gives_nan():
    comp = {"time": np.arange(5.0), "solid_fraction": np.arange(5.0)}
    times = point_times({"rearrangement_end_time": math.nan})
    v = point_values(comp, 0.0, times, {})
    assert v["solid_fraction"][0] == 0.0 and np.isnan(v["solid_fraction"][1:]).all()
    assert np.isnan(v["intact_fraction"]).all()  # no bonds at compaction start


def test_rank_correlation_matches_scipy_and_the_exact_permutation_p():
    rng = np.random.default_rng(3)
    h = rng.normal(size=12)
    x = np.round(h + rng.normal(size=12), 1)  # with ties
    res = hardness_correlations(h, {"x": x})
    assert res["x"]["rho"] == pytest.approx(spearmanr(h, x).statistic, abs=1e-12)
    # hardness vs a monotone quantity on 5 runs: the exact two-sided p is 2 / 5! = 0.0167
    res5 = hardness_correlations(np.arange(5.0), {"m": np.arange(5.0)[::-1] ** 3}, n_resamples=19999)
    assert res5["m"]["rho"] == pytest.approx(-1.0)
    assert res5["m"]["p"] == pytest.approx(2 / 120, abs=0.004)  # binomial sd 0.0009


def test_no_correlation_gives_p_one_and_holm_never_lowers_p():
    # a permutation of 1..5 whose Spearman rho is exactly 0
    perms = itertools.permutations(range(5))
    perm = next(p for p in perms if sum((a - b) ** 2 for a, b in enumerate(p)) == 20)
    res = hardness_correlations(
        np.arange(5.0), {"zero": np.array(perm, float), "one": np.arange(5.0), "flat": np.ones(5)}
    )
    assert res["zero"]["rho"] == pytest.approx(0.0, abs=1e-12)
    assert res["zero"]["p"] == pytest.approx(1.0)
    assert math.isnan(res["flat"]["rho"]) and res["flat"]["n"] == 5  # a constant quantity: undefined
    for r in res.values():
        if np.isfinite(r["p"]):
            assert r["p_holm"] >= r["p"] - 1e-15
    assert res["one"]["p_holm"] == pytest.approx(min(1.0, 2 * res["one"]["p"]))  # 2 tests: Holm x 2
    with pytest.raises(ValueError, match="'short' has 3 values for 5 tablets"):
        hardness_correlations(np.arange(5.0), {"short": np.arange(3.0)})


def test_within_stratum_correlation_removes_the_strata_levels():
    """Two shapes: within each, hardness falls as the quantity rises (rho -1), but the harder
    shape also has more of the quantity, so the pooled rank correlation is positive.  The
    within-shape rho is -1; permuting within the shapes only (3! x 3! = 36 pairings, two of
    them with |rho| = 1) gives the exact p 2/36."""
    h = np.array([1.0, 2.0, 3.0, 11.0, 12.0, 13.0])
    x = np.array([3.0, 2.0, 1.0, 13.0, 12.0, 11.0])
    shape = np.array(["dual"] * 3 + ["quad"] * 3)
    pooled = hardness_correlations(h, {"x": x})["x"]
    assert pooled["rho"] > 0.4
    within = hardness_correlations(h, {"x": x}, strata=shape, n_resamples=19999)["x"]
    assert within["rho"] == pytest.approx(-1.0)
    assert within["p"] == pytest.approx(2 / 36, abs=0.006)  # binomial sd 0.0016
    # a shape with one finite tablet says nothing within itself: left out
    x1 = np.array([3.0, 2.0, 1.0, 13.0, np.nan, np.nan])
    one = hardness_correlations(h, {"x": x1}, strata=shape)["x"]
    assert one["n"] == 3 and one["rho"] == pytest.approx(-1.0)
    with pytest.raises(ValueError, match="2 strata labels for 6 tablets"):
        hardness_correlations(h, {"x": x}, strata=["a", "b"])
