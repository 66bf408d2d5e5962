"""Tablet mechanics (physics.md §7, §9.1) against hand calculations and constructed curves."""

import math

import numpy as np
import pytest

from dem.analysis import tablet_strength as ts


def test_fell_newton_hand_value():
    """F = 100 N, D = 10 mm, t = 3 mm: 2 F / (pi D t) = 2.1220659e6 Pa."""
    assert ts.fell_newton_tensile_strength(100.0, 0.01, 0.003) == pytest.approx(2.1220659e6, rel=1e-7)


def test_pitt_hand_value_and_band_check():
    """F = 100 N, D = 10 mm, t = 4 mm, W = 2 mm: bracket 1.524, sigma = 3.1830989e6 / 1.524."""
    sigma = ts.pitt_tensile_strength(100.0, 0.01, 0.004, 0.002)
    assert sigma == pytest.approx(1000.0 / (math.pi * 1e-4) / 1.524, rel=1e-12)
    assert sigma == pytest.approx(2.0886476e6, rel=1e-7)
    with pytest.raises(ValueError, match="band_thickness"):
        ts.pitt_tensile_strength(100.0, 0.01, 0.002, 0.003)


def test_tablet_volumes_three_ways():
    """D = 10 mm, W = 2 mm, cup depth 1 mm (= cup radius 13 mm = overall thickness 4 mm):
    pi D^2 W / 4 + 2 pi h (3 a^2 + h^2) / 6 = 1.5708e-7 + 7.9587e-8 = 2.3667e-7 m3."""
    v_hand = math.pi * 1e-4 * 0.002 / 4 + 2 * math.pi * 0.001 * (3 * 25e-6 + 1e-6) / 6
    assert v_hand == pytest.approx(2.3666665e-7, rel=1e-6)
    for kw in (dict(cup_depth=0.001), dict(cup_radius=0.013), dict(thickness=0.004)):
        assert ts.convex_tablet_volume(0.01, 0.002, **kw) == pytest.approx(v_hand, rel=1e-12)
    assert ts.convex_tablet_volume(0.01, 0.003, cup_depth=0.0) == pytest.approx(
        ts.flat_tablet_volume(0.01, 0.003), rel=1e-14)  # fmt: skip
    assert ts.flat_tablet_volume(0.01, 0.003) == pytest.approx(2.3561945e-7, rel=1e-7)
    with pytest.raises(ValueError, match="exactly one"):
        ts.convex_tablet_volume(0.01, 0.002, cup_depth=0.001, thickness=0.004)
    with pytest.raises(ValueError, match="cup_radius"):
        ts.convex_tablet_volume(0.01, 0.002, cup_radius=0.004)


def test_density_definitions():
    """1/rho = 0.6/1500 + 0.4/1000 -> 1250 kg m-3; m = 0.2 g in 2e-7 m3 -> D_r = 0.8, eps = 0.2."""
    rho = ts.true_density([0.6, 0.4], [1500.0, 1000.0])
    assert rho == pytest.approx(1250.0, rel=1e-14)
    d = ts.relative_density(2e-4, rho, 2e-7)
    assert d == pytest.approx(0.8, rel=1e-14)
    assert ts.porosity(d) == pytest.approx(0.2, rel=1e-12)
    assert ts.volume_reduction(3e-7, 4e-7) == pytest.approx(0.25, rel=1e-14)
    with pytest.raises(ValueError, match="mass_fractions must sum to 1"):
        ts.true_density([0.6, 0.5], [1500.0, 1000.0])
    with pytest.raises(ValueError, match=r"relative_density must lie in \[0.0, 1.0\]"):
        ts.porosity(1.2)


def _load_unload():
    """Linear loading 5 -> 3 mm up to 10 kN, linear unloading to zero at 3.3 mm, then zero; a
    sample sits on the kink at 3.3 mm, so linear interpolation and the trapezoid rule are exact."""
    h_load = np.linspace(5e-3, 3e-3, 41)
    f_load = 1e4 * (5e-3 - h_load) / 2e-3
    h_un = np.sort(np.r_[np.arange(3e-3, 3.6e-3, 0.07e-3)[1:], 3.3e-3])
    f_un = np.clip(1e4 * (1 - (h_un - 3e-3) / 0.3e-3), 0.0, None)
    return np.r_[h_load, h_un], np.r_[f_load, f_un]


def test_in_die_elastic_recovery_interpolates_the_zero_crossing():
    """H_min = 3 mm; F falls to F_max/2 at 3.15 mm -> ER = 0.05; default threshold 1e-3 F_max at
    3.2997 mm -> ER = 0.0999 (linear unloading, so the interpolation is exact)."""
    h, f = _load_unload()
    assert ts.in_die_elastic_recovery(h, f, zero_force=5e3) == pytest.approx(0.05, abs=1e-12)
    assert ts.in_die_elastic_recovery(h, f) == pytest.approx(0.0999, abs=1e-12)
    assert ts.elastic_recovery(3.3e-3, 3e-3) == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(ValueError, match="unloading incomplete"):
        ts.in_die_elastic_recovery(h[:45], f[:45])


def test_work_terms_of_triangular_cycle():
    """W_c = 0.5 * 10 kN * 2 mm = 10 J, W_e = 0.5 * 10 kN * 0.3 mm = 1.5 J, net 8.5 J, PI 0.85."""
    h, f = _load_unload()
    w = ts.compaction_work(h, f)
    assert (w.compaction, w.elastic, w.net, w.plasticity_index) == pytest.approx((10.0, 1.5, 8.5, 0.85),
                                                                                  rel=1e-9)  # fmt: skip


def test_heckel_fit_recovers_yield_pressure_in_window():
    """ln 1/(1-D) = P / 80 MPa + 0.5 above 40 MPa, a different (rearrangement) curve below:
    the 40-200 MPa window gives P_y = 80 MPa to 1e-9; with 1e-3 noise within 1 %."""
    p = np.linspace(0.0, 200e6, 201)
    y = np.where(p >= 40e6, p / 80e6 + 0.5, 0.5 + 1.0 * (p / 40e6) ** 2)
    d = 1.0 - np.exp(-y)
    fit = ts.heckel_fit(p, d, pressure_range=(40e6, 200e6))
    assert fit.yield_pressure == pytest.approx(80e6, rel=1e-9)
    assert fit.intercept == pytest.approx(0.5, abs=1e-9)
    assert fit.n_points == 161
    assert ts.heckel_fit(p, d).yield_pressure > 1.02 * 80e6  # the whole curve is biased
    noisy = 1.0 - np.exp(-(y + np.random.default_rng(0).normal(0, 1e-3, p.size)))
    assert ts.heckel_fit(p, noisy, (40e6, 200e6)).yield_pressure == pytest.approx(80e6, rel=0.01)
    with pytest.raises(ValueError, match="needs >= 3"):
        ts.heckel_fit(p, d, pressure_range=(10e6, 11e6))


def test_kawakita_fit_recovers_a_and_b():
    """C = a b P / (1 + b P) with a = 0.6, 1/b = 20 MPa."""
    p = np.linspace(0.0, 200e6, 101)
    c = 0.6 * p / 20e6 / (1 + p / 20e6)
    fit = ts.kawakita_fit(p, c)
    assert (fit.a, fit.b) == pytest.approx((0.6, 1 / 20e6), rel=1e-9)
    assert fit.n_points == 100  # P = 0 left out


def test_transmission_ratio_and_janssen_round_trip():
    """F_L = F_U exp(-4 mu K H / D), mu = 0.3, K = 0.4, H = 5 mm, D = 10 mm: PTR = exp(-0.24)."""
    fu = 10e3
    fl = fu * math.exp(-4 * 0.3 * 0.4 * 5e-3 / 0.01)
    assert ts.pressure_transmission_ratio(fu, fl) == pytest.approx(math.exp(-0.24), rel=1e-14)
    assert ts.janssen_wall_friction(fu, fl, 0.01, 5e-3, 0.4) == pytest.approx(0.3, rel=1e-12)
    with pytest.raises(ValueError, match="lower_force must lie in"):
        ts.janssen_wall_friction(fl, fu, 0.01, 5e-3, 0.4)
    with pytest.raises(ValueError, match="stress_ratio must be > 0"):
        ts.janssen_wall_friction(fu, fl, 0.01, 5e-3, 0.0)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: ts.fell_newton_tensile_strength(1.0, -0.01, 0.003), "diameter must be > 0"),
        (lambda: ts.fell_newton_tensile_strength(-1.0, 0.01, 0.003), "force must be >= 0"),
        (lambda: ts.relative_density(1.0, 1000.0, 0.0), "volume must be > 0"),
        (lambda: ts.true_density([0.5, 0.5], [1000.0]), "same shape"),
        (lambda: ts.heckel_fit([0, 1, 2], [0.5, 0.6, 1.0]), "relative_density must lie in"),
        (lambda: ts.compaction_work([1.0, 2.0, 3.0], [1.0, 2.0]), "force must have 3 samples"),
        (lambda: ts.flat_tablet_volume(np.nan, 1.0), "diameter must be finite"),
    ],
)
def test_invalid_inputs_name_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()
