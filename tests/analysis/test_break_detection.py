"""Break detection on constructed diametral-compression curves (linear rise, drop, noise)."""

import numpy as np
import pytest

from dem.analysis.break_detection import crack_span_fraction, detect_break, smooth

X = np.linspace(0.0, 2e-3, 401)  # platen displacement [m], 5 um a sample


def brittle_curve(peak_at=1e-3, peak=100.0, residual=30.0, noise=0.0, seed=0):
    """F = peak x / peak_at up to peak_at, then a step down to ``residual`` rising gently."""
    f = np.where(X <= peak_at, peak * X / peak_at, residual + 5e3 * (X - peak_at))
    return f + np.random.default_rng(seed).normal(0.0, noise, X.size)


def test_clean_break_is_found_at_the_peak():
    """Noise-free: peak exactly at sample 200 (1 mm, 100 N), the drop starts at sample 201."""
    b = detect_break(brittle_curve(), X, smoothing_window=1)
    assert (b.peak_index, b.break_index) == (200, 201)
    assert b.peak_position == pytest.approx(1e-3, abs=1e-15)
    assert b.peak_force == pytest.approx(100.0, rel=1e-12)


def test_noisy_break_within_three_samples_and_three_newtons():
    """1 N noise (1 % of the peak; 0.5 N rise a sample), window 5, 20 seeds: peak within 3 samples
    (15 um) of 1 mm (measured 0-3), raw and smoothed peak force within 3 N of 100 N (measured
    1.8 and 2.3 N at worst), break at sample 201 +- 1 (measured always 201)."""
    for seed in range(20):
        b = detect_break(brittle_curve(noise=1.0, seed=seed), X)
        assert abs(b.peak_position - 1e-3) <= 3 * 5e-6 + 1e-12
        assert b.peak_force == pytest.approx(100.0, abs=3.0)
        assert b.smoothed_peak_force == pytest.approx(100.0, abs=3.0)
        assert 200 <= b.break_index <= 202


def test_no_break_when_force_keeps_rising():
    f = 100.0 * X / 1e-3 + np.random.default_rng(1).normal(0.0, 1.0, X.size)
    assert detect_break(f, X) is None


def test_drop_smaller_than_fraction_is_no_break_until_fraction_lowered():
    """A 20 % drop: no break at the default 25 %, a break at drop_fraction 0.15."""
    f = brittle_curve(residual=80.0)
    assert detect_break(f, X) is None
    assert detect_break(f, X, drop_fraction=0.15).peak_index == 200


def test_transient_dip_and_spike_are_ignored():
    """A 2-sample 50 % dip at 0.6 mm and a 1-sample spike to 250 N at 0.4 mm: the median window
    removes both; without smoothing the dip is rejected by min_drop_samples = 3 only."""
    f = brittle_curve()
    f[120:122] *= 0.5
    spiky = f.copy()
    spiky[80] = 250.0
    assert detect_break(spiky, X).peak_index == 200
    assert detect_break(f, X, smoothing_window=1).peak_index == 200
    assert detect_break(f, X, smoothing_window=1, min_drop_samples=2).peak_index == 119


def test_noise_before_contact_is_no_peak():
    """The platen travels 0.5 mm through air (0.5 N noise) before touching: no false break."""
    f = np.where(X < 0.5e-3, 0.0, 100.0 * (X - 0.5e-3) / 1e-3)
    f = f + np.random.default_rng(2).normal(0.0, 0.5, X.size)
    assert detect_break(f, X, smoothing_window=1) is None


def test_drop_must_persist_over_the_span_and_within_the_record():
    """The drop starts 20 um before the end of travel: no break with min_drop_span 50 um (nor
    when the record ends), a break with 10 um."""
    f = brittle_curve(peak_at=X[-5])
    assert detect_break(f, X, min_drop_span=50e-6, min_drop_samples=1) is None
    assert detect_break(f, X, min_drop_span=10e-6, min_drop_samples=1).peak_index == X.size - 5
    assert detect_break(f, X, min_drop_samples=5) is None


def test_argument_checks():
    with pytest.raises(ValueError, match="drop_fraction must lie in"):
        detect_break(brittle_curve(), X, drop_fraction=1.5)
    with pytest.raises(ValueError, match="window must be an odd integer"):
        smooth(brittle_curve(), 4)
    with pytest.raises(ValueError, match="position must be non-decreasing"):
        detect_break(brittle_curve(), X[::-1])


def test_crack_span_fraction():
    """D = 10 mm loaded along z, axis y, bins of 1 mm: bonds broken along x = 0 from z = -5 to 5 mm
    span 1.0; leaving out 2 < z < 5 mm gives 7/10; points 1 mm off the plane do not count."""
    z = np.linspace(-4.95e-3, 4.95e-3, 100)
    full = np.c_[np.zeros_like(z), np.zeros_like(z), z]
    args = dict(centre=(0, 0, 0), diameter=0.01, loading_axis=(0, 0, 1), tablet_axis=(0, 1, 0),
                band_half_width=0.25e-3, bin_width=1e-3)  # fmt: skip
    assert crack_span_fraction(full, **args) == pytest.approx(1.0)
    assert crack_span_fraction(full[z < 2e-3], **args) == pytest.approx(0.7)
    assert crack_span_fraction(full + [1e-3, 0, 0], **args) == 0.0
    assert crack_span_fraction(np.zeros((0, 3)), **args) == 0.0
