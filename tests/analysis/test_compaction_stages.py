"""Compaction stages on constructed piecewise curves with known breakpoints plus noise."""

import math

import numpy as np
import pytest
from scipy.special import erf

from dem.analysis.compaction_stages import bilinear_breakpoint, compaction_stages

T = np.linspace(0.0, 1.0, 1001)  # [s], 1 ms a sample
P_MAX = 200e6  # [Pa]


def ramp_pressure(noise=0.0, seed=0):
    """P = 0 until 0.2 s, then linear to 200 MPa at 1 s (2 % of the peak at 0.216 s)."""
    p = P_MAX * np.clip((T - 0.2) / 0.8, 0.0, None)
    return p + np.random.default_rng(seed).normal(0.0, noise * P_MAX, T.size)


def test_box_breakage_rate_gives_its_corners():
    """N_b = 1000 until 0.3 s, linear to 200 at 0.6 s, constant after (integer counts), 0.2 %
    pressure noise: b1 at 0.216 s and b2 at 0.6 s within 0.006 s, onset 0.3 s within 0.006 s."""
    nb = np.round(np.interp(T, [0.0, 0.3, 0.6, 1.0], [1000, 1000, 200, 200]))
    for seed in range(3):
        st = compaction_stages(T, ramp_pressure(2e-3, seed), intact_bonds=nb)
        assert st.method == "bond_rate"
        assert st.rearrangement_end_time == pytest.approx(0.216, abs=0.006)
        assert st.breakage_end_time == pytest.approx(0.6, abs=0.006)
        assert T[st.breakage_onset] == pytest.approx(0.3, abs=0.006)
        assert st.loading_end_time == pytest.approx(1.0, abs=0.01)


def test_gaussian_breakage_rate_falls_below_ten_percent_where_expected():
    """Rate ~ Gaussian (0.45 s, 0.05 s): below 10 % of the peak from 0.45 + 0.05 sqrt(2 ln 10)
    = 0.5573 s; found within 0.003 s."""
    nb = np.round(1000 - 800 * 0.5 * (1 + erf((T - 0.45) / (0.05 * math.sqrt(2)))))
    st = compaction_stages(T, ramp_pressure(), intact_bonds=nb)
    assert st.breakage_end_time == pytest.approx(0.45 + 0.05 * math.sqrt(2 * math.log(10)), abs=0.003)
    assert T[st.breakage_onset] == pytest.approx(0.45 - 0.05 * math.sqrt(2 * math.log(10)), abs=0.003)


def test_no_breakage_means_an_empty_breakage_stage():
    st = compaction_stages(T, ramp_pressure(), intact_bonds=np.full(T.size, 500.0))
    assert st.breakage_end == st.rearrangement_end and st.breakage_onset is None


def test_heckel_slope_change_without_bond_counts():
    """ln 1/(1-D) = 0.5 + 3 P/P_max up to P* = 0.5 P_max, slope 1 after (continuous), 1e-3
    noise: the bilinear breakpoint lies within 0.02 P_max of P* (measured below)."""
    p = ramp_pressure()
    x = p / P_MAX
    y = np.where(x < 0.5, 0.5 + 3 * x, 2.0 + (x - 0.5)) + np.random.default_rng(3).normal(0, 1e-3, T.size)
    st = compaction_stages(T, p, solid_fraction=1 - np.exp(-y), smoothing_window=1)
    assert st.method == "heckel_bilinear"
    assert p[st.breakage_end] / P_MAX == pytest.approx(0.5, abs=0.02)


def test_bilinear_breakpoint_exact_on_clean_data():
    x = np.linspace(0, 1, 101)
    assert bilinear_breakpoint(x, np.where(x < 0.3, x, 0.3 + 4 * (x - 0.3))) == 30


def test_argument_checks():
    with pytest.raises(ValueError, match="give intact_bonds or solid_fraction"):
        compaction_stages(T, ramp_pressure())
    with pytest.raises(ValueError, match="rate_fraction must lie in"):
        compaction_stages(T, ramp_pressure(), intact_bonds=np.ones(T.size), rate_fraction=0.0)
    with pytest.raises(ValueError, match="time must be strictly increasing"):
        compaction_stages(T[::-1], ramp_pressure(), intact_bonds=np.ones(T.size))
