"""Fingerprint noise in the screening (calibration.discrepancy.screening): a model that says its
fingerprint estimate is noisy gets a larger noise-aware minimum detectable strength, by the
stated factor, and with ``snr_min`` set one whose fingerprint is mostly noise is untestable with
a reason that says so."""

import numpy as np
import pytest

from calibration.discrepancy.toy_model import THETA_TRUE, ToyCompaction, synthesize
from calibration.discrepancy.workflow import run_discrepancy

CFG = {"bootstrap": {"B": 60}, "layout": {"points_per_segment": 12}}


class NoisyPrint(ToyCompaction):
    """The toy with a rank-one fingerprint noise ``A = c g`` for wall friction, ``g`` its own
    fingerprint per unit strength at the true theta: ``nu ~ c^2 |F|^2``, signal/noise ~ 1 / c^2."""

    def __init__(self, c: float, **kw):
        super().__init__(**kw)
        self.c = c

    def fingerprint_noise(self, layout):
        cand = next(k for k in self.candidates if k.name == "wall_friction")
        on = self.predict(THETA_TRUE, {"wall_friction": cand.probe}, layout)
        g = on - self.predict(THETA_TRUE, {}, layout)
        return {"wall_friction": self.c * g[None, :] / cand.probe}


@pytest.fixture(scope="module")
def data():
    return synthesize({}, seed=7)


def _wall(model, data):
    return run_discrepancy(model, data, CFG, seed=1)["candidates"]["wall_friction"]


def test_noise_raises_the_mde_by_the_lost_signal(data):
    clean = _wall(ToyCompaction(tablet_cv=0.07), data)
    half = _wall(NoisyPrint(0.5, tablet_cv=0.07), data)
    assert clean["fingerprint_snr"] is None and clean["testable"]
    assert clean["mde_noise_aware"] == pytest.approx(clean["mde"], rel=1e-12)
    # snr ~ 1 / 0.25 = 4: the expected score per unit strength is (|F|^2 - nu) / |F| = 0.75 |F|
    assert half["testable"] and half["fingerprint_snr"] == pytest.approx(4.0, rel=0.1)
    assert half["mde"] == pytest.approx(clean["mde"], rel=1e-9)  # |F| itself is unchanged
    assert half["mde_noise_aware"] / clean["mde"] == pytest.approx(1 / 0.75, rel=0.1)


def test_a_fingerprint_that_is_mostly_noise_is_untestable_with_snr_min(data):
    v = _wall(NoisyPrint(1.0, tablet_cv=0.07), data)  # snr_min 0 (default): still testable
    assert v["testable"] and v["fingerprint_snr"] == pytest.approx(1.0, rel=0.1)
    assert v["mde_noise_aware"] is None or v["mde_noise_aware"] > 3 * v["mde"]
    cfg = {**CFG, "decision": {"snr_min": 2.0}}
    gated = run_discrepancy(NoisyPrint(1.0, tablet_cv=0.07), data, cfg, seed=1)["candidates"]["wall_friction"]
    assert not gated["testable"] and gated["mde"] is None
    assert "not resolved" in gated["reason"]
    ok = run_discrepancy(NoisyPrint(0.5, tablet_cv=0.07), data, cfg, seed=1)["candidates"]["wall_friction"]
    assert ok["testable"] and np.isfinite(ok["mde"])


@pytest.mark.parametrize("sig,max_median_bias,coverage", [(0.5, 0.01, 0.95), (1.0, 0.02, 0.94)])
def test_the_attenuation_correction_removes_the_errors_in_variables_bias(sig, max_median_bias, coverage):
    """Data y = phi F_true + N(0, I) fitted on a fingerprint estimated with noise, F = F_true +
    N(0, sig^2 I) (|F_true|^2 = 100, 50 entries; snr 9 and 3): the fit is attenuated by
    |F_true|^2 / E|F|^2 (0.89 and 0.67) and its data-only interval misses the truth (coverage
    0.77 and 0.05); the corrected value is unbiased (median) and its interval covers the truth
    about 95 % of the time (4000 draws: binomial sd 0.0035)."""
    from calibration.discrepancy.screening import Fingerprint, attenuation_corrected

    rng = np.random.default_rng(0)
    n, phi, z = 50, 1.0, 1.959963984540054
    Ft = np.full(n, np.sqrt(100 / n))
    raw, cor, hit_raw, hit = [], [], 0, 0
    for _ in range(4000):
        F = Ft + sig * rng.normal(size=n)
        y = phi * Ft + rng.normal(size=n)
        nf2 = float(F @ F)
        ph = float(F @ y) / nf2
        lo, hi = ph - z / np.sqrt(nf2), ph + z / np.sqrt(nf2)
        f = Fingerprint("x", F, F, F, 1.0, True, "", noise=n * sig**2, noise_along=sig**2 * nf2)
        r = attenuation_corrected(f, ph, lo, hi, 10.0)
        raw.append(ph)
        hit_raw += lo <= phi <= hi
        cor.append(r["value"])
        hit += r["low"] <= phi <= r["high"]
    assert np.mean(raw) == pytest.approx(100 / (100 + n * sig**2), abs=0.02)  # the attenuation
    assert hit_raw / 4000 < 0.8
    assert abs(np.median(cor) - phi) < max_median_bias
    assert hit / 4000 == pytest.approx(coverage, abs=0.015)


def test_an_unresolved_fingerprint_leaves_the_strength_undetermined():
    from calibration.discrepancy.screening import Fingerprint, attenuation_corrected

    F = np.ones(4)
    f = Fingerprint("x", F, F, F, 1.0, True, "", noise=5.0, noise_along=1.0)  # nu > |F|^2 = 4
    assert attenuation_corrected(f, 0.3, 0.2, 0.4, 0.9) == {"value": None, "low": 0.0, "high": 0.9,
                                                             "attenuation": -0.25}  # fmt: skip
    f.noise = 0.0  # no fingerprint noise known: the fit's own value and interval
    assert attenuation_corrected(f, 0.3, 0.2, 0.4, 0.9)["value"] == 0.3
