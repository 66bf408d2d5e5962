"""punch_curves.csv reader / writer and the frozen layout."""

import numpy as np
import pytest

from calibration.discrepancy.observations import (
    Layout,
    read_curveset,
    read_punch_curves,
    write_curveset,
)
from calibration.discrepancy.toy_model import synthesize
from calibration.measured import MeasuredDataError


@pytest.fixture(scope="module")
def cs():
    return synthesize({}, seed=3, n_rep=3, n_load=60, n_unload=40)


def test_round_trip(tmp_path, cs):
    write_curveset(tmp_path, cs, "synthetic, seed 3")
    back = read_curveset(tmp_path, punch_speed=cs.punch_speed)
    assert back.n_replicates == cs.n_replicates
    for (u0, l0, c0), (u1, l1, c1) in zip(cs.loading, back.loading, strict=True):
        np.testing.assert_allclose(u1, u0, rtol=1e-8)
        np.testing.assert_allclose(l1, l0, rtol=1e-8, atol=1e-3)
        np.testing.assert_allclose(c1, c0, atol=1e-8)
    for (u0, c0), (u1, c1) in zip(cs.unloading, back.unloading, strict=True):
        np.testing.assert_allclose(u1, u0, rtol=1e-8)
        np.testing.assert_allclose(c1, c0, atol=1e-8)
    lay = Layout.from_measured(cs)
    np.testing.assert_allclose(lay.mean_vector(back), lay.mean_vector(cs), rtol=1e-5, atol=1e-6)
    assert (tmp_path / "punch_curves.csv").read_text().startswith("# synthetic, seed 3\nphase,replicate,")


GOOD = """# test
phase,replicate,upper_pressure [MPa],lower_pressure [MPa],volume_reduction [1]
loading,1,0,0,0
loading,1,10,9,0.2
loading,1,20,18,0.3
unloading,1,20,0,0.3
unloading,1,0,0,0.28
"""


def _write(tmp_path, text):
    p = tmp_path / "punch_curves.csv"
    p.write_text(text)
    return p


def test_reads_good_file(tmp_path):
    loading, unloading = read_punch_curves(_write(tmp_path, GOOD))
    assert len(loading) == 1 and len(unloading) == 1
    np.testing.assert_allclose(loading[0][0], [0, 10e6, 20e6])
    np.testing.assert_allclose(loading[0][1], [0, 9e6, 18e6])
    np.testing.assert_allclose(unloading[0][1], [0.3, 0.28])


@pytest.mark.parametrize(
    "old,new,row,column",
    [
        ("loading,1,10,9,0.2", "loadin,1,10,9,0.2", 4, "phase"),
        ("loading,1,10,9,0.2", "loading,1,ten,9,0.2", 4, "upper_pressure [MPa]"),
        ("loading,1,20,18,0.3", "loading,1,5,18,0.3", 5, "upper_pressure [MPa]"),
        ("loading,1,20,18,0.3", "loading,1,20,18,1.3", 5, "volume_reduction [1]"),
        ("unloading,1,0,0,0.28", "unloading,1,30,0,0.28", 7, "upper_pressure [MPa]"),
        ("upper_pressure [MPa]", "upper_pressure [mm]", 2, "upper_pressure [mm]"),
    ],
)
def test_broken_files_name_file_row_column(tmp_path, old, new, row, column):
    p = _write(tmp_path, GOOD.replace(old, new))
    with pytest.raises(MeasuredDataError) as e:
        read_punch_curves(p)
    assert e.value.row == row and e.value.column == column
    assert str(p) in str(e.value) and f"row {row}" in str(e.value) and column in str(e.value)


def test_missing_column_named(tmp_path):
    p = _write(tmp_path, GOOD.replace("volume_reduction [1]", "vr [1]"))
    with pytest.raises(MeasuredDataError, match="missing column 'volume_reduction"):
        read_punch_curves(p)


def test_layout_blocks_contiguous_and_heldout_never_single(cs):
    lay = Layout.from_measured(cs)
    assert lay.n_obs == lay.vectors(cs).shape[1]
    for s in ("S1", "S2", "S3", "S4", "S6"):
        idx = np.flatnonzero(lay.segment == s)
        assert np.all(np.diff(idx) == 1)
        blocks = lay.block[idx]
        assert np.all(np.diff(blocks) >= 0)  # contiguous: block ids never go back
        held = lay.heldout[idx] == "block"
        assert held.any()
        for b in np.unique(blocks[held]):
            sel = blocks == b
            assert sel.sum() >= 2 and np.all(held[sel])  # whole blocks, never single points
        assert np.all(np.diff(lay.x[idx]) > 0)
    cond = lay.heldout == "condition"
    assert set(lay.condition[cond]) == {f"level{len(lay.level_pressure) - 1}"}
    assert set(lay.segment[cond]) == {"S5", "S5v"}
    labels = lay.labels()[0]
    assert set(labels) == {"observable", "segment", "block", "condition", "x", "heldout"}


def test_layout_frozen_from_measured_pmax(cs):
    lay = Layout.from_measured(cs, {"loading_segments": {"S1": [0, 0.2], "S2": [0.2, 0.5], "S3": [0.5, 1]}})
    s1 = lay.x[lay.segment == "S1"]
    assert s1.max() < 0.2 * lay.peak_pressure and s1.min() > 0


def test_missing_observables_are_absent():
    cs = synthesize({}, seed=1, n_rep=3, lower=False, unloading=False, n_load=60, n_unload=40)
    lay = Layout.from_measured(cs)
    assert "S6" not in lay.features and "S4" not in lay.features
    assert lay.vectors(cs).shape == (3, lay.n_obs)


@pytest.mark.parametrize(
    "cfg,match",
    [
        ({"block_size": 1}, "layout.block_size"),
        ({"points_per_segment": 2}, "layout.points_per_segment"),
        ({"heldout_fraction": 0.9}, "layout.heldout_fraction"),
        ({"nonsense": 1}, "unknown layout config key"),
    ],
)
def test_bad_layout_config_names_key(cs, cfg, match):
    with pytest.raises(ValueError, match=match):
        Layout.from_measured(cs, cfg)


def test_interpolation_tolerates_a_slightly_shorter_run_and_no_more():
    """A model run whose loading stops 0.08 % or 0.6 % below the grid's top (force-control
    overshoot of the measured curves: seen both) is read with its end value held; a run 10 %
    short is an error naming both ranges."""
    from calibration.discrepancy.observations import TOP_TOLERANCE, _interp

    x = np.linspace(0.0, 0.1276e6, 50)
    y = 2.0 * x
    grid = np.array([0.05e6, 0.1277e6])
    assert 0.1277 / 0.1276 - 1 < TOP_TOLERANCE
    assert _interp(x, y, grid, "r").tolist() == pytest.approx([0.1e6, 2.0 * 0.1276e6])
    x = np.linspace(0.0, 0.125e6, 50)
    assert _interp(x, 2.0 * x, np.array([0.1257e6]), "r").tolist() == pytest.approx([2.0 * 0.125e6])
    with pytest.raises(ValueError, match=r"samples span \[0, 0.125\] MPa, the layout grid needs"):
        _interp(x, 2.0 * x, np.array([0.05e6, 0.1375e6]), "r")


@pytest.mark.parametrize("dof", [2, 5, 20])
def test_log_sd_variance_is_the_sampling_variance_of_the_bias_corrected_log_sd(dof):
    """ln s of Gaussian samples (sigma 3, ``dof + 1`` values each, the layout's bias correction
    applied): its variance over 200 000 samples is ``psi'(dof/2)/4`` within 2 % (standard
    error 0.3-0.5 %), and its mean ln sigma within 0.01; the large-dof ``1 / (2 dof)`` is 39 %
    low at dof 2, 18 % at 5."""
    from scipy.special import digamma

    from calibration.discrepancy.observations import log_sd_variance

    x = np.random.default_rng(dof).normal(0.0, 3.0, (200_000, dof + 1))
    ln_s = 0.5 * (np.log(x.var(axis=1, ddof=1)) - (digamma(dof / 2) - np.log(dof / 2)))
    assert abs(ln_s.mean() - np.log(3.0)) < 0.01
    np.testing.assert_allclose(ln_s.var(), log_sd_variance(dof), rtol=0.02)
    if dof <= 5:
        assert abs(ln_s.var() - 1 / (2 * dof)) > 0.15 * ln_s.var()
    assert np.isnan(log_sd_variance(0)) and np.isnan(log_sd_variance(0.5))


def test_an_unloading_curve_may_end_above_the_grid_by_its_release_and_no_more():
    """A run whose last unloading record is 13.6 kPa (of 127) before the punch leaves: the grid
    from 9.7 kPa holds the release value there (3 % of the peak < RELEASE_TOLERANCE); a curve
    that stops at 20 % of its peak is still an error."""
    from calibration.discrepancy.observations import RELEASE_TOLERANCE, _interp

    x = np.linspace(13.6e3, 127e3, 30)
    y = 0.7 - 1e-7 * x
    grid = np.array([9.7e3, 50e3])
    got = _interp(x, y, grid, "unloading", low_tol=RELEASE_TOLERANCE)
    assert got.tolist() == pytest.approx([0.7 - 1e-7 * 13.6e3, 0.7 - 1e-7 * 50e3])
    with pytest.raises(ValueError, match="samples span"):
        _interp(x, y, grid, "loading")  # the loading curve keeps the 0.5 % tolerance
    with pytest.raises(ValueError, match="samples span"):
        _interp(np.linspace(25.4e3, 127e3, 30), y, grid, "unloading", low_tol=RELEASE_TOLERANCE)
