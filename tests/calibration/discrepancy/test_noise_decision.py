"""Noise covariance, config checks and the naming rules on hand-made inputs."""

import numpy as np
import pytest

from calibration.discrepancy.decision import detect, name_effect
from calibration.discrepancy.noise import measurement_covariance, total_covariance
from calibration.discrepancy.observations import Layout
from calibration.discrepancy.toy_model import synthesize
from calibration.discrepancy.workflow import resolve_config


@pytest.fixture(scope="module")
def data():
    cs = synthesize({}, seed=5, n_load=200, n_unload=100)
    lay = Layout.from_measured(cs)
    return cs, lay, lay.vectors(cs)


def test_sigma_positive_definite_and_floor(data):
    cs, lay, rows = data
    s = total_covariance(measurement_covariance(rows, lay), None, rows.mean(0), lay)
    assert np.all(np.linalg.eigvalsh(s) > 0)
    sel = lay.observable == "strength_log_sd"
    np.testing.assert_allclose(np.diag(s)[sel], lay.fixed_variance[sel] * (1 + 1e-9))
    # identical replicates: the floor keeps Sigma regular
    flat = np.repeat(rows[:1], 6, axis=0)
    s0 = total_covariance(measurement_covariance(flat + 1e-15, lay), None, flat[0], lay)
    assert np.all(np.linalg.eigvalsh(s0) > 0)


def test_sigma_matches_generator_noise(data):
    cs, lay, rows = data
    s = measurement_covariance(rows, lay)
    sel = lay.observable == "loading_volume_reduction"
    sd_rep = np.sqrt(np.diag(s)[sel] * rows.shape[0])  # SD of one replicate
    assert 0.003 < np.median(sd_rep) < 0.008  # generator: white 0.004 plus offset / slope 0.002


def test_one_replicate_needs_fallback(data):
    cs, lay, rows = data
    with pytest.raises(ValueError, match="fallback_sd"):
        measurement_covariance(rows[:1], lay)
    fb = {o: 0.01 for o in set(lay.observable.tolist())}
    s = measurement_covariance(rows[:1], lay, {"fallback_sd": fb})
    assert np.all(np.diag(s) > 0)


@pytest.mark.parametrize(
    "cfg,match",
    [
        ({"bootstrap": {"B": 10}}, "bootstrap.B"),
        ({"bootstrap": {"B": 50}}, "3 / decision.alpha"),
        ({"decision": {"alpha": 0.9}}, "decision.alpha"),
        ({"decision": {"max_additions": 3}}, "decision.max_additions"),
        ({"decision": {"adequacy_alpha": 0.9}}, "decision.adequacy_alpha"),
        ({"fit": {"n_starts": 0}}, "fit.n_starts"),
        ({"decision": {"typo": 1}}, "unknown decision config key"),
        ({"noise": {"floor": {"strength_mean": -1}}}, "noise.floor"),
        ({"nope": {}}, "unknown config section"),
    ],
)
def test_bad_config_names_key_and_range(cfg, match):
    with pytest.raises(ValueError, match=match):
        resolve_config(cfg)


def _c(name, lr, testable=True, phi=0.1, p=0.001, dsse=1.0, margin=None, adequacy=None):
    d = {
        "name": name,
        "testable": testable,
        "LR": lr,
        "phi": phi,
        "upper": 1.0,
        "heldout": {"p": p, "dSSE": dsse},
        "reason": "r",
    }
    if margin is not None:
        d["margin_lr"] = margin
    if adequacy is not None:
        d["adequacy"] = {"p": adequacy}
    return d


def test_naming_rules():
    assert detect(0.01, 0.5, 0.5, 0.05) and not detect(0.03, 0.04, 0.02, 0.05)
    named = name_effect([_c("a", 50, margin=20), _c("b", 10)], 9.0, 6.0, 0.05)
    assert named["decision"] == "named" and named["effect"] == "a"
    amb = name_effect([_c("a", 50, margin=3), _c("b", 48)], 9.0, 6.0, 0.05)
    assert amb["decision"] == "ambiguous" and set(amb["alternatives"]) == {"a", "b"}
    assert name_effect([_c("a", 5), _c("b", 4)], 9.0, 6.0, 0.05)["decision"] == "unexplained"
    assert name_effect([_c("a", 50, p=0.4, margin=20)], 9.0, 6.0, 0.05)["decision"] == "unexplained"
    assert name_effect([_c("a", 50, phi=1.0, margin=20)], 9.0, 6.0, 0.05)["decision"] == "unexplained"
    unt = name_effect([_c("a", 30, margin=10), _c("r", 80, testable=False)], 9.0, 6.0, 0.05)
    assert unt["decision"] == "untestable" and unt["effect"] is None


def test_heldout_adequacy_rule():
    """Rule (f): a name stands only if the held-out remainder after it is noise."""
    ok = name_effect([_c("a", 50, margin=20, adequacy=0.2)], 9.0, 6.0, 0.05, 0.05)
    assert ok["decision"] == "named" and ok["checks"]["f_heldout_adequate"]
    bad = name_effect([_c("a", 50, margin=20, adequacy=0.01)], 9.0, 6.0, 0.05, 0.05)
    assert bad["decision"] == "unexplained" and bad["alternatives"] == ["a"]
    assert "f_heldout_adequate" in bad["reason"] and "0.01" in bad["reason"]
    # alpha 0 turns the rule off
    assert name_effect([_c("a", 50, margin=20, adequacy=0.01)], 9.0, 6.0, 0.05, 0.0)["decision"] == "named"


def test_heldout_adequacy_is_the_chi2_tail():
    from scipy.stats import chi2

    from calibration.discrepancy.gap import heldout_adequacy

    cs = synthesize({}, seed=5, n_load=200, n_unload=100)
    lay = Layout.from_measured(cs)
    idx = np.flatnonzero(lay.heldout != "")
    sigma = np.diag(np.full(lay.n_obs, 4.0))
    m = np.zeros(lay.n_obs)
    y = np.zeros(lay.n_obs)
    y[idx] = 2.0 * 1.5  # every held-out z = 1.5
    a = heldout_adequacy(y, m, sigma, lay)
    assert a["n"] == len(idx) and a["R"] == pytest.approx(1.5)
    assert a["p"] == pytest.approx(chi2.sf(len(idx) * 2.25, len(idx)), rel=1e-12)
    # a fitted parameter that moves every held-out entry alike (dm/du = 1, Var(u) = 0.5): S = 4 I
    # + 0.5 1 1^T, so r = 3 (all entries) gives r^T S^-1 r = 9 n / (4 + 0.5 n)
    n = len(idx)
    b = heldout_adequacy(y, m, sigma, lay, np.ones((lay.n_obs, 1)), np.array([[0.5]]))
    assert b["p"] == pytest.approx(chi2.sf(9 * n / (4 + 0.5 * n), n), rel=1e-9)


def test_heldout_adequacy_with_a_null_is_its_bootstrap_pvalue():
    """With the bootstrap draws of the held-out chi2, p = (1 + #{q* >= q}) / (B + 1); p_chi2 keeps
    the chi2 tail."""
    from scipy.stats import chi2

    from calibration.discrepancy.gap import heldout_adequacy

    cs = synthesize({}, seed=5, n_load=200, n_unload=100)
    lay = Layout.from_measured(cs)
    idx = np.flatnonzero(lay.heldout != "")
    n = len(idx)
    sigma = np.eye(lay.n_obs)
    y, m = np.zeros(lay.n_obs), np.zeros(lay.n_obs)
    y[idx] = 1.2  # q = 1.44 n
    q = 1.44 * n
    null = np.array([0.5 * q, 0.9 * q, 1.1 * q, 2.0 * q, 3.0 * q])  # 3 of 5 at or above q
    a = heldout_adequacy(y, m, sigma, lay, null=null)
    assert a["null"] == "bootstrap" and a["p"] == pytest.approx(4 / 6, rel=1e-12)
    assert a["p_chi2"] == pytest.approx(chi2.sf(q, n), rel=1e-12)
    b = heldout_adequacy(y, m, sigma, lay)
    assert b["null"] == "chi2" and b["p"] == b["p_chi2"]
