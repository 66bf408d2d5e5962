"""EEPA normal law (physics reference §1) driven along prescribed overlap histories.

The law is evaluated step by step through the engine's kernel ``eepa_normal`` and compared
with closed-form values of each branch of Thakur et al. (2014):
virgin loading f0 + k1 d^n, unloading f0 + k2 (d^n - dp^n) with dp = lam^(1/n) d_max,
adhesive f0 - k_adh d^chi with f_min = f0 - 1.5 pi dgamma sqrt(2 R* dp), and reloading from
the adhesive branch on a new k2 line through the turning point.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from dem.contact_laws import H_DPN, N_HIST, eepa_normal
from dem.materials import Interaction, Material, pair_table

R_EFF = 0.5e-4  # R* [m] of two 100 um spheres
M_EFF = 1e-9  # [kg] (damping is not exercised: v_n = 0)


def make_table(**kw):
    it = Interaction(restitution=0.5, **kw)
    mat = Material("pgs", 1500.0, 1.0e8, 0.257, it)
    return pair_table([mat]), mat


def k1_of(table):
    return (4.0 / 3.0) * table[0, 0, 0] * math.sqrt(R_EFF)


def drive(table, path):
    """Force along an overlap path (v_n = 0, so no damping)."""
    hist = np.zeros((1, N_HIST))
    out = []
    for d in path:
        f, fd, _ = eepa_normal(table, 0, 0, hist, 0, d, 0.0, R_EFF, M_EFF)
        assert fd == 0.0
        out.append(f)
    return np.array(out), hist


@pytest.mark.parametrize("n", [1.5, 1.0, 2.0])
def test_loading_unloading_and_plastic_overlap(n):
    lam, f0 = 0.8, -0.0092
    table, _ = make_table(plasticity_ratio=lam, pull_off_force=f0, slope_exponent=n)
    k1 = (2.0 * table[0, 0, 0] * R_EFF) if n == 1.0 else k1_of(table)
    k2 = k1 / (1 - lam)
    dmax = 2e-6
    up = np.linspace(1e-9, dmax, 400)
    down = np.linspace(dmax, 0.05 * dmax, 400)
    f_up, hist = drive(table, up)
    np.testing.assert_allclose(f_up, f0 + k1 * up**n, rtol=1e-12)
    f, _ = drive(table, np.r_[up, down])
    f_down = f[len(up):]
    dp = lam ** (1 / n) * dmax  # physics §1.2: dp = lam^(1/n) d_max
    hist_dp = drive(table, np.r_[up, down])[1][0, H_DPN] ** (1 / n)
    assert hist_dp == pytest.approx(dp, rel=1e-12)
    above = down >= dp
    np.testing.assert_allclose(f_down[above], f0 + k2 * (down[above] ** n - dp**n), rtol=1e-10, atol=1e-15)
    # no surface energy: below dp the contact sits on the constant pull-off force f0
    np.testing.assert_allclose(f_down[~above], f0, rtol=1e-12)
    # continuity at d_max: loading and unloading lines meet at f0 + k1 d_max^n
    assert f0 + k2 * (dmax**n - dp**n) == pytest.approx(f0 + k1 * dmax**n, rel=1e-12)


def test_elastic_reloading_retraces_unloading_line():
    lam = 0.9
    table, _ = make_table(plasticity_ratio=lam, pull_off_force=-0.01)
    k1 = k1_of(table)
    k2 = k1 / (1 - lam)
    path = np.r_[
        np.linspace(1e-9, 3e-6, 300), np.linspace(3e-6, 2.85e-6, 50), np.linspace(2.85e-6, 2.98e-6, 50)
    ]
    f, _ = drive(table, path)
    dpn = lam * 3e-6**1.5
    assert 2.85e-6 > dpn ** (1 / 1.5)  # the path stays above dp (no adhesive branch)
    tail = path[-50:]
    np.testing.assert_allclose(f[-50:], -0.01 + k2 * (tail**1.5 - dpn), rtol=1e-10)
    # going past d_max again continues on the virgin line
    f2, _ = drive(table, np.r_[path, np.linspace(2.98e-6, 4e-6, 60)])
    assert f2[-1] == pytest.approx(-0.01 + k1 * 4e-6**1.5, rel=1e-12)


def test_adhesive_branch_and_reloading_from_it():
    lam, f0, dgamma, n, chi = 0.8, -0.002, 0.05, 1.5, 1.5
    table, _ = make_table(plasticity_ratio=lam, pull_off_force=f0, surface_energy=dgamma,
                          slope_exponent=n, tensile_exponent=chi)
    k1 = k1_of(table)
    k2 = k1 / (1 - lam)
    dmax = 3e-6
    dpn = lam * dmax**n
    dp = dpn ** (1 / n)
    well = 1.5 * math.pi * dgamma * math.sqrt(2 * R_EFF * dp)  # f0 - f_min
    assert well < 0.5 * k2 * dpn  # the cap of §1.3 item 5 is not active here
    f_min = f0 - well
    dmin = (dpn - well / k2) ** (1 / n)
    kadh = well / dmin**chi
    up = np.linspace(1e-9, dmax, 300)
    down = np.linspace(dmax, 0.3 * dmin, 600)
    f, _ = drive(table, np.r_[up, down])
    fd = f[len(up):]
    expect = np.where(down > dmin, f0 + k2 * (down**n - dpn), f0 - kadh * down**chi)
    np.testing.assert_allclose(fd, expect, rtol=1e-9, atol=1e-14)
    # the most tensile force of the cycle is f_min, reached at d_min
    assert fd.min() == pytest.approx(f_min, rel=2e-3)
    # reload from the adhesive branch: a new k2 line through the turning point d_r
    d_r = down[-1]
    re = np.linspace(d_r, 0.9 * dmax, 200)[1:]
    f_all, hist = drive(table, np.r_[up, down, re])
    dpn_new = d_r**n + (kadh / k2) * d_r**chi
    # the first reloading step evaluates the reset at the turning point (LIGGGHTS convention)
    np.testing.assert_allclose(f_all[len(up) + len(down)], f0 + k2 * (re[0] ** n - dpn_new), rtol=1e-9)
    # the line keeps slope k2 (elastic reloading); the plastic history was partly forgotten
    assert hist[0, H_DPN] < dpn
    later = f_all[-1]
    assert later == pytest.approx(f0 + k2 * (re[-1] ** n - hist[0, H_DPN]), rel=1e-9)


def test_reduces_to_hertz_without_plasticity_and_adhesion():
    """EEPA with lam = 0, f0 = 0, n = 1.5 is the Hertz law (4/3) E* sqrt(R*) d^1.5."""
    table, _ = make_table()
    d = np.linspace(1e-9, 5e-6, 100)
    f, _ = drive(table, np.r_[d, d[::-1]])
    e_eff = table[0, 0, 0]
    np.testing.assert_allclose(f, (4 / 3) * e_eff * math.sqrt(R_EFF) * np.r_[d, d[::-1]] ** 1.5, rtol=1e-12)


@pytest.mark.parametrize("n", [1.0, 1.5])  # at n = 2 this contact is at the cap 0.5 k2 dp^n
def test_adhesive_well_grows_as_the_plasticity_ratio_to_one_over_2n(n):
    """The discrepancy workflow scales adhesion's response with plasticity by (lam / lam_probe)^e,
    e = 1 / (2 n) (calibration.discrepancy_runs.needs_power): the well f0 - f_min of a loaded
    and unloaded contact at a fixed d_max, at plasticity ratios 0.2 and 0.4 (uncapped well)."""
    from calibration.discrepancy_runs import DiscrepancySetup, needs_power

    f0, dgamma, dmax = -0.002, 0.05, 3e-6
    wells = []
    for lam in (0.2, 0.4):
        table, _ = make_table(plasticity_ratio=lam, pull_off_force=f0, surface_energy=dgamma,
                              slope_exponent=n, tensile_exponent=1.5)  # fmt: skip
        f, _ = drive(table, np.r_[np.linspace(1e-9, dmax, 300), np.linspace(dmax, 1e-9, 4000)])
        wells.append(f0 - f.min())
    assert wells[1] / wells[0] == pytest.approx(2.0 ** (1 / (2 * n)), rel=5e-3)
    template = Path(__file__).resolve().parents[2] / "data/reference/templates/pgs.yaml"
    space = [{"name": "g", "low": 6e6, "high": 2.5e7, "units": "Pa", "scale": "log",
              "target": "species.pgs.shear_modulus"}]  # fmt: skip
    over = {"species.pgs.interaction.slope_exponent": n}
    setup = DiscrepancySetup.from_dict({"template": str(template), "parameters": space, "overrides": over})
    assert needs_power(setup, "adhesion") == pytest.approx(1 / (2 * n))
