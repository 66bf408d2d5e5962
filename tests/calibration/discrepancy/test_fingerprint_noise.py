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
