"""The bootstrap MDE (screening.bootstrap_detectable) against closed forms on constructed nulls."""

import numpy as np
import pytest
from scipy.stats import norm

from calibration.discrepancy.bootstrap import Null
from calibration.discrepancy.model import Candidate
from calibration.discrepancy.screening import Fingerprint, bootstrap_detectable

B, ALPHA, POWER, NORM_F = 40_000, 0.05, 0.8, 4.0


def _null(width: float, k: int = 1, seed: int = 0) -> Null:
    sc = width * np.random.default_rng(seed).standard_normal((B, k))
    return Null(np.zeros(B), np.zeros((B, 1)), ["S1"], sc, sc.max(axis=1), sc.max(axis=1) ** 2,
                np.full((B, k), NORM_F))  # fmt: skip


def _fp(name="wall_friction", noise=0.0, testable=True) -> Fingerprint:
    F = np.array([NORM_F, 0.0])
    return Fingerprint(name, F, F, F, 1.0, testable, "", noise=noise)


def _gaussian_mde(width: float) -> float:
    """s with P(width Z + s |F| > width z_{1-alpha/3}) = power: width (z_{1-a/3} + z_power) / |F|."""
    return width * (norm.ppf(1 - ALPHA / 3) + norm.ppf(POWER)) / NORM_F


@pytest.mark.parametrize("width", [1.0, 2.5])
def test_mean_effect_mde_is_the_gaussian_power_point_of_the_bootstrap_null(width):
    """N(0, width^2) null scores and |F| 4: phi = probe (z_{1-a/3} + z_0.8) width / |F| within
    2 % (sampling error of the quantiles from 40 000 draws ~0.5 %); a null 2.5 times wider
    (a noisy whitening) gives a 2.5 times larger MDE."""
    c = Candidate(name="wall_friction", units="1", upper=0.8, probe=0.3)
    f = _fp()
    bootstrap_detectable([f], [c], _null(width), ALPHA, POWER)
    assert f.mde_bootstrap == pytest.approx(0.3 * _gaussian_mde(width), rel=0.02)


def test_variance_effect_signal_is_quadratic_and_noise_share_and_untestable_are_counted():
    """A variance effect's signal is |F| probe (phi/probe)^2: phi = probe sqrt(s); a fingerprint a
    quarter of whose |F|^2 is noise needs s / 0.75; an untestable one gets None."""
    cands = [Candidate(name="a", units="1", upper=0.8, probe=0.4, kind="variance"),
             Candidate(name="b", units="1", upper=0.8, probe=0.3),
             Candidate(name="c", units="1", upper=0.8, probe=0.3)]  # fmt: skip
    fps = [_fp("a"), _fp("b", noise=0.25 * NORM_F**2), _fp("c", testable=False)]
    null = _null(1.0, k=3)
    # the D0 threshold is the max over the testable candidates' scores
    q = np.quantile(null.max_score, 1 - ALPHA / 3)
    s = (q + norm.ppf(POWER)) / NORM_F
    bootstrap_detectable(fps, cands, null, ALPHA, POWER)
    assert fps[0].mde_bootstrap == pytest.approx(0.4 * np.sqrt(s), rel=0.02)
    assert fps[1].mde_bootstrap == pytest.approx(0.3 * s / 0.75, rel=0.02)
    assert fps[2].mde_bootstrap is None
