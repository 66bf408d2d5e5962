"""The segment-factor noise correlation (calibration.discrepancy.noise): known structures
recovered, white noise left nearly uncorrelated, the model part correlated alike, and on
common-mode replicate noise (a shift of the whole curve, as DEM packings and fill weights give)
the bootstrap p-values uniform where a diagonal covariance makes them pile up at 1."""

import numpy as np
import pytest
from scipy.stats import kstest

from calibration.discrepancy import toy_model
from calibration.discrepancy.noise import (
    correlation_mode,
    measurement_covariance,
    model_part,
    segment_factor,
    total_covariance,
)
from calibration.discrepancy.observations import Layout
from calibration.discrepancy.toy_model import ToyCompaction, synthesize
from calibration.discrepancy.workflow import resolve_config, run_discrepancy


def _factor_rows(rng, n, loadings, per=12):
    """Rows ``(n, per * len(loadings))``: entry i of segment a is l_a f + sqrt(1 - l_a^2) e_i."""
    segs = np.repeat([f"S{k + 1}" for k in range(len(loadings))], per)
    lam = np.repeat(np.asarray(loadings, float), per)
    f = rng.standard_normal((n, 1))
    return f * lam + np.sqrt(1 - lam**2) * rng.standard_normal((n, len(lam))), segs, lam


def test_recovers_block_loadings_and_signs():
    rows, segs, lam = _factor_rows(np.random.default_rng(1), 2000, [0.9, 0.7, 0.95, 0.0, -0.5])
    R = segment_factor([rows], segs)
    want = np.outer(lam, lam)
    off = ~np.eye(len(lam), dtype=bool)
    # sampling error of a correlation from 2000 rows ~ (1 - rho^2) / sqrt(2000) <= 0.023
    assert np.max(np.abs(R[off] - want[off])) < 0.05
    assert np.all(np.diag(R) == 1.0)
    assert np.all(np.linalg.eigvalsh(R) > 0)


def test_cap_keeps_it_regular():
    rows, segs, _ = _factor_rows(np.random.default_rng(2), 500, [1.0, 1.0])  # perfectly correlated
    R = segment_factor([rows], segs, max_corr=0.99)
    off = ~np.eye(len(segs), dtype=bool)
    assert np.max(R[off]) == pytest.approx(0.99, abs=1e-12)
    assert np.min(np.linalg.eigvalsh(R)) >= 0.01 - 1e-9


def test_white_noise_stays_nearly_uncorrelated():
    """Three white replicates: a rank-2 sample correlation; the segment means keep |R_ij| small
    (99 % quantile over 200 seeds measured 0.26 when written; bound 0.3 at 95 %)."""
    segs = np.repeat(["S1", "S2", "S3"], 16)
    off = ~np.eye(48, dtype=bool)
    worst = [
        np.abs(segment_factor([np.random.default_rng(s).standard_normal((3, 48))], segs)[off]).max()
        for s in range(100)
    ]
    assert np.quantile(worst, 0.95) < 0.3


def test_pool_sharpens_the_estimate():
    """Three replicates alone against the same three plus 30 pooled packing-seed rows."""
    rng = np.random.default_rng(3)
    rows, segs, lam = _factor_rows(rng, 33, [0.9, 0.6, 0.3])
    want = np.outer(lam, lam)
    off = ~np.eye(len(lam), dtype=bool)
    err_alone = np.abs(segment_factor([rows[:3]], segs)[off] - want[off]).mean()
    err_pool = np.abs(segment_factor([rows[:3], rows[3:]], segs)[off] - want[off]).mean()
    assert err_pool < 0.5 * err_alone
    assert err_pool < 0.1


def test_mode_resolution_and_config_errors():
    assert correlation_mode(None, 3) == "shrinkage"  # the default: diagonal below 4 replicates
    assert correlation_mode({"correlation": "auto"}, 3) == "segment_factor"
    assert correlation_mode({"correlation": "auto"}, 6) == "shrinkage"
    assert correlation_mode({"correlation": "none"}, 3) == "none"
    with pytest.raises(ValueError, match="noise.correlation"):
        resolve_config({"noise": {"correlation": "full"}})
    with pytest.raises(ValueError, match="noise.max_correlation"):
        resolve_config({"noise": {"max_correlation": 1.0}})


def test_model_part_takes_the_measured_correlation():
    cs = synthesize({}, seed=4, n_rep=3, n_load=300, n_unload=150)
    lay = Layout.from_measured(cs, {"points_per_segment": 8})
    rows = lay.vectors(cs)
    cfg = {"correlation": "segment_factor"}
    sm = measurement_covariance(rows, lay, cfg)
    est = np.flatnonzero(np.isnan(lay.fixed_variance))
    d = np.sqrt(np.diag(sm))
    R = sm / np.outer(d, d)
    assert np.max(np.abs(R[np.ix_(est, est)] - np.eye(len(est)))) > 0.3  # the toy's offset is shared
    model = np.diag(np.linspace(1e-6, 2e-6, lay.n_obs))
    mp = model_part(sm, model, lay, cfg, n_rep=3)
    np.testing.assert_allclose(np.diag(mp), np.diag(model), rtol=1e-12)
    v = np.sqrt(np.diag(model))
    got = mp[np.ix_(est, est)] / np.outer(v[est], v[est])
    np.testing.assert_allclose(got, R[np.ix_(est, est)], atol=1e-12)
    fixed = np.flatnonzero(~np.isnan(lay.fixed_variance))
    assert np.all(mp[np.ix_(fixed, est)] == 0)
    # with the diagonal mode nothing is correlated and the total is the plain sum
    np.testing.assert_array_equal(model_part(sm, model, lay, {"correlation": "none"}, 3), model)
    tot = total_covariance(sm, model, rows.mean(0), lay, cfg, n_rep=3)
    assert np.all(np.linalg.eigvalsh(tot) > 0)


def _p_chi2(monkeypatch, correlation, seeds=12):
    # replicate scatter almost all a common shift of the volume-reduction curves
    monkeypatch.setitem(toy_model.NOISE, "vr_white", 0.0005)
    monkeypatch.setitem(toy_model.NOISE, "vr_offset", 0.006)
    monkeypatch.setitem(toy_model.NOISE, "vr_slope", 0.0)
    cfg = {"bootstrap": {"B": 60}, "layout": {"points_per_segment": 12},
           "noise": {"correlation": correlation}}  # fmt: skip
    out = []
    for s in range(seeds):
        data = synthesize({}, seed=300 + s, n_rep=3, n_load=400, n_unload=200)
        out.append(run_discrepancy(ToyCompaction(tablet_cv=0.07), data, cfg, seed=s))
    return out


def test_common_mode_noise_keeps_the_null_calibrated(monkeypatch):
    """No effect hidden, 3 replicates, curve-wide shifts: with the segment factor the p-values of
    chi2 are uniform (KS p > 0.01; 0.80 measured when written) and nothing is named; with a
    diagonal covariance they pile up near 1 (KS p 1.6e-5 measured), the misspecification the
    factor removes."""
    factor = _p_chi2(monkeypatch, "segment_factor")
    p = [v["iterations"][0]["p_chi2"] for v in factor]
    assert kstest(p, "uniform").pvalue > 0.01
    assert not any(v["decision"] == "named" for v in factor)
    diag = _p_chi2(monkeypatch, "none")
    assert kstest([v["iterations"][0]["p_chi2"] for v in diag], "uniform").pvalue < 0.01
