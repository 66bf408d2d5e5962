"""curve_misfit on hand-made curves, and CurveObjectives stacking two of them."""

import numpy as np
import pytest

from calibration.objectives import CurveObjectives, curve_misfit

PRESSURE = np.linspace(50e6, 300e6, 6)  # [Pa]
MEASURED = np.array([0.5, 1.1, 1.6, 2.0, 2.3, 2.5]) * 1e6  # tensile strength [Pa]
STD = np.array([0.05, 0.08, 0.1, 0.1, 0.12, 0.15]) * 1e6  # [Pa]


def test_identical_curves_have_zero_misfit():
    assert curve_misfit(MEASURED, MEASURED, STD) == 0.0
    assert curve_misfit(MEASURED, MEASURED) == 0.0
    assert curve_misfit(MEASURED, MEASURED, relative=False) == 0.0


def test_offset_of_one_std_gives_one_and_scales_linearly():
    assert curve_misfit(MEASURED + STD, MEASURED, STD) == pytest.approx(1.0)
    assert curve_misfit(MEASURED - 2.5 * STD, MEASURED, STD) == pytest.approx(2.5)
    # One point off by 2 std, the other five exact: sqrt(4 / 6).
    sim = MEASURED.copy()
    sim[3] += 2 * STD[3]
    assert curve_misfit(sim, MEASURED, STD) == pytest.approx(np.sqrt(4 / 6))


def test_range_form_and_absolute_form():
    span = MEASURED.max() - MEASURED.min()
    offset = 0.1 * span
    assert curve_misfit(MEASURED + offset, MEASURED) == pytest.approx(0.1)
    assert curve_misfit(MEASURED + offset, MEASURED, relative=False) == pytest.approx(offset)


def test_misfit_is_invariant_to_units_and_symmetric_in_sign():
    rng = np.random.default_rng(0)
    sim = MEASURED + rng.normal(0, 1, 6) * STD
    for std in (STD, None):
        base = curve_misfit(sim, MEASURED, std)
        # MPa instead of Pa: relative forms do not change.
        scaled_std = None if std is None else std * 1e-6
        assert curve_misfit(sim * 1e-6, MEASURED * 1e-6, scaled_std) == pytest.approx(base)
        # The same deviation with the opposite sign has the same misfit.
        assert curve_misfit(2 * MEASURED - sim, MEASURED, std) == pytest.approx(base)
    assert curve_misfit(sim * 1e-6, MEASURED * 1e-6, relative=False) == pytest.approx(
        1e-6 * curve_misfit(sim, MEASURED, relative=False))


def test_nan_points_are_ignored_and_batches_are_rowwise():
    sim = MEASURED + STD
    sim[[0, 4]] = np.nan
    assert curve_misfit(sim, MEASURED, STD) == pytest.approx(1.0)
    measured = MEASURED.copy()
    measured[1] = np.nan
    std = STD.copy()
    std[2] = np.nan
    assert curve_misfit(MEASURED + 3 * STD, measured, std) == pytest.approx(3.0)
    batch = np.vstack([MEASURED, MEASURED + STD, MEASURED + 2 * STD])
    batch[2, :3] = np.nan
    np.testing.assert_allclose(curve_misfit(batch, MEASURED, STD), [0.0, 1.0, 2.0])


def test_failures_are_explicit():
    with pytest.raises(ValueError, match="no grid point left"):
        curve_misfit(np.full(6, np.nan), MEASURED, STD)
    with pytest.raises(ValueError, match="no grid point left"):
        curve_misfit(np.vstack([MEASURED, np.full(6, np.nan)]), MEASURED, STD)
    with pytest.raises(ValueError, match="do not match"):
        curve_misfit(MEASURED[:5], MEASURED, STD)
    with pytest.raises(ValueError, match="> 0"):
        curve_misfit(MEASURED, MEASURED, np.zeros(6))
    with pytest.raises(ValueError, match="constant"):
        curve_misfit(MEASURED, np.ones(6))
    with pytest.raises(ValueError, match="relative=False"):
        curve_misfit(MEASURED, MEASURED, STD, relative=False)


def test_curve_objectives_stack_one_column_per_curve():
    def tabletability(U):  # strength grows with the first parameter
        return MEASURED[None, :] * (1.0 + U[:, :1])

    def compressibility(U):  # volume reduction [1] depends on the second
        return np.tile(np.linspace(0.2, 0.6, 6), (len(U), 1)) + 0.1 * U[:, 1:2]

    volume = np.linspace(0.2, 0.6, 6)
    objectives = CurveObjectives([(tabletability, MEASURED, STD), (compressibility, volume, None)])
    F = objectives(np.array([[0.0, 0.0], [0.1, 0.4]]))
    assert objectives.n_obj == 2 and F.shape == (2, 2)
    np.testing.assert_allclose(F[0], [0.0, 0.0])
    assert F[1, 0] == pytest.approx(curve_misfit(1.1 * MEASURED, MEASURED, STD))
    assert F[1, 1] == pytest.approx(0.04 / 0.4)
