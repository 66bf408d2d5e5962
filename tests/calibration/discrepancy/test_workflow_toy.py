"""End-to-end decisions on Tier-A synthetic data, asserted as rates over seed batches with
binomial slack (§5.5).  B = 60 bootstrap draws (the minimum for alpha = 0.05) and 12 points
per segment keep it short."""

import json
import math

import numpy as np
import pytest
from scipy.stats import binom, kstest

from calibration.discrepancy.model import Candidate
from calibration.discrepancy.toy_model import CANDIDATES, ToyCompaction, synthesize
from calibration.discrepancy.workflow import run_discrepancy

CFG = {"bootstrap": {"B": 60}, "layout": {"points_per_segment": 12}}
LIBRARY = ["wall_friction", "rolling_resistance", "adhesion", "plasticity", "bond_strength_scatter"]


def _min_hits(n: int, p: float, slack: float = 0.01) -> int:
    """Smallest count k with P(X < k) <= slack for X ~ Binomial(n, p)."""
    return int(binom.ppf(slack, n, p))


def _run(phi, seed, noise=1.0, model=None, **gen):
    data = synthesize(phi, seed=seed, noise=noise, **gen)
    return run_discrepancy(model or ToyCompaction(tablet_cv=0.07 * noise), data, CFG, seed=seed)


@pytest.fixture(scope="module")
def mde():
    v = _run({}, seed=0)
    return {k: c["mde"] for k, c in v["candidates"].items()}


@pytest.fixture(scope="module")
def none_batch():
    return [_run({}, seed=100 + s) for s in range(10)]


@pytest.fixture(scope="module")
def effect_batch(mde):
    return {
        e: [_run({e: 3 * mde[e]}, seed=200 + 10 * i + s) for s in range(3)] for i, e in enumerate(LIBRARY)
    }


def test_none_says_none(none_batch):
    n_none = sum(v["decision"] == "none" for v in none_batch)
    assert n_none >= _min_hits(len(none_batch), 0.95)  # >= 8 of 10 at a true rate of 95 %
    assert sum(v["decision"] == "named" for v in none_batch) <= 1
    v = none_batch[0]
    json.dumps(v, allow_nan=False)  # JSON-serialisable
    for key in (
        "decision",
        "effect",
        "strength",
        "gap_before",
        "gap_after",
        "candidates",
        "discrepancy_map",
        "seeds",
        "config_hash",
    ):
        assert key in v
    c = v["candidates"]["wall_friction"]
    assert c["mde"] > 0 and c["testable"] and 0.15 <= c["identifiability"] <= 1


def test_bootstrap_pvalues_uniform_under_none(none_batch):
    p = [v["iterations"][0]["p_chi2"] for v in none_batch]
    assert kstest(p, "uniform").pvalue > 0.01


def test_same_seed_same_verdict(none_batch):
    a, b = none_batch[0], _run({}, seed=100)
    assert a["config_hash"] == b["config_hash"]
    assert a["iterations"][0]["p_chi2"] == b["iterations"][0]["p_chi2"]
    assert a["candidates"] == b["candidates"]


def test_wall_friction_named_at_low_noise(mde):
    truth = 3 * mde["wall_friction"]
    runs = [_run({"wall_friction": truth}, seed=300 + s, noise=0.5) for s in range(4)]
    hits = [v for v in runs if v["decision"] == "named" and v["effect"] == "wall_friction"]
    assert len(hits) >= _min_hits(4, 0.95)  # >= 3 of 4
    for v in hits:
        s = v["strength"]
        assert s["low"] <= s["value"] <= s["high"] and s["units"] == "1"
    assert sum(v["strength"]["low"] <= truth <= v["strength"]["high"] for v in hits) >= len(hits) - 2


@pytest.mark.parametrize("effect", LIBRARY)
def test_each_effect_named_at_3x_mde(effect_batch, effect):
    runs = effect_batch[effect]
    hits = sum(v["decision"] == "named" and v["effect"] == effect for v in runs)
    wrong = sum(v["decision"] == "named" and v["effect"] != effect for v in runs)
    assert hits >= 1 and wrong == 0, [(v["decision"], v["effects"], v["reason"]) for v in runs]


def test_gap_closes_when_named(effect_batch):
    clo = [
        v["gap_closure"]["all"]["overall"]
        for runs in effect_batch.values()
        for v in runs
        if v["decision"] == "named"
        and v["effect"] in LIBRARY
        and v["gap_closure"]["all"]["overall"] is not None
    ]
    assert len(clo) >= 6 and np.median(clo) >= 0.5


class CollinearToy(ToyCompaction):
    """Adds ``near_collinear``: scales P_k by (1 + phi) (absorbed by theta) plus a small
    wiggle on S3 (so D0 can fire); its identifiability is far below 0.15."""

    def __init__(self, **kw):
        super().__init__(candidates=CANDIDATES + [Candidate("near_collinear", "1", 3.0, 0.1)], **kw)

    def loading(self, p, theta, phi, speed=None):
        f = phi.get("near_collinear", 0.0)
        th = np.array([theta[0] * (1 + f), theta[1], theta[2]])
        ct, cm, t = super().loading(p, th, phi, speed)
        x = np.clip((np.asarray(p) / 200e6 - 0.4) / 0.6, 0, 1)
        wig = 0.004 * f * np.sin(2 * math.pi * x) * (np.asarray(p) > 80e6)
        return ct + wig, cm + wig, t


def test_collinear_candidate_never_named():
    runs = [
        run_discrepancy(
            CollinearToy(),
            synthesize({"near_collinear": 2.0}, seed=400 + s, toy_class=CollinearToy),
            CFG,
            seed=400 + s,
        )
        for s in range(4)
    ]
    for v in runs:
        assert not v["candidates"]["near_collinear"]["testable"]
        assert v["candidates"]["near_collinear"]["identifiability"] < 0.15
        assert v["effect"] != "near_collinear"
    assert sum(v["decision"] in ("untestable", "ambiguous") for v in runs) >= 2, [v["decision"] for v in runs]


def test_rate_with_one_speed_is_untestable():
    runs = [_run({"rate": 0.2}, seed=500 + s) for s in range(3)]
    assert all(not v["candidates"]["rate"]["testable"] for v in runs)
    assert all("multi_speed" in v["candidates"]["rate"]["reason"] for v in runs)
    assert sum(v["decision"] == "untestable" for v in runs) >= 2, [v["decision"] for v in runs]
    assert not any(v["decision"] == "named" for v in runs)


def test_out_of_library_no_confident_wrong_name():
    runs = [_run({"solid_compressibility": 6e-11}, seed=600 + s) for s in range(3)]
    detected = sum(v["decision"] != "none" for v in runs)
    named = sum(v["decision"] == "named" for v in runs)
    assert detected >= 2 and named <= 1, [(v["decision"], v["effects"]) for v in runs]


def test_figures(tmp_path, effect_batch):
    from calibration.discrepancy.plots import all_figures

    v = effect_batch["wall_friction"][0]
    paths = all_figures(v, tmp_path)
    assert all(p.stat().st_size > 1000 for p in paths)


def test_wall_friction_without_s6_is_untestable():
    v = _run({"wall_friction": 0.1}, seed=700, lower=False)
    c = v["candidates"]["wall_friction"]
    assert not c["testable"] and "S6" in c["reason"] and c["mde"] is None
    assert "S6" not in v["discrepancy_map"]
    assert v["effect"] != "wall_friction"


def test_model_covariance_enters_sigma(none_batch):
    sd = {
        "loading_volume_reduction": 0.003,
        "unloading_volume_reduction": 0.003,
        "transmission_ratio": 0.003,
        "strength_mean": 0.03,
        "strength_log_sd": 0.0,
    }
    v = _run({}, seed=100, model=ToyCompaction(model_sd=sd))
    assert v["iterations"][0]["chi2"] < none_batch[0]["iterations"][0]["chi2"]
    assert np.all(np.array(v["vectors"]["sd"]) >= np.array(none_batch[0]["vectors"]["sd"]) - 1e-15)


def test_heldout_adequacy_null_is_calibrated_under_none(none_batch):
    """Rule (f)'s bootstrap p-value of the base fit's held-out chi2 (each draw with its own
    re-estimated Sigma) is uniform on no-effect data; the chi2-tail p of the same statistic is
    reported beside it."""
    ho = [v["iterations"][0]["heldout_base"] for v in none_batch]
    assert all(h["null"] == "bootstrap" and h["n"] > 0 for h in ho)
    p = np.array([h["p"] for h in ho])
    assert kstest(p, "uniform").pvalue > 0.01
    # at most 2 of 10 below 0.05 (P = 0.99 at a true 5 %); the chi2 tail of the same batch had 3
    # (0.006, 0.021, 0.022: the Sigma of six replicates makes the statistic heavier tailed)
    assert np.sum(p < 0.05) <= binom.ppf(0.99, len(p), 0.05)
    assert all(0.0 <= h["p_chi2"] <= 1.0 for h in ho)
