"""NSGA-II on ZDT1 (known front), the knee rule on hand-made fronts, identifiability on synthetic
problems where the answer is known."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from calibration.optimise import ParetoFront, identifiability, knee_point, nsga2
from calibration.parameters import Parameter, ParameterSpace


def zdt1(U):
    """Zitzler, Deb & Thiele (2000): Pareto front f2 = 1 - sqrt(f1) at U[:, 1:] = 0."""
    f1 = U[:, 0]
    g = 1.0 + 9.0 * U[:, 1:].mean(axis=1)
    return np.column_stack([f1, g * (1.0 - np.sqrt(f1 / g))])


TRUE_FRONT = cKDTree(np.column_stack([f := np.linspace(0, 1, 20001), 1 - np.sqrt(f)]))


@pytest.mark.parametrize("dim", [5, 10])
def test_nsga2_finds_the_zdt1_front(dim):
    """Measured (100 x 150, seed 1): mean distance d = 5 1.6e-3 (one extreme at f2 = 1.15 gives
    1.5e-3 of it), d = 10 2.3e-4; 0.5 s each."""
    front = nsga2(zdt1, dim, pop_size=100, generations=150, seed=1)
    assert isinstance(front, ParetoFront)
    assert front.U.shape == (len(front.F), dim) and front.F.shape[1] == 2
    assert len(front.F) >= 50
    assert np.all((front.U >= 0) & (front.U <= 1))
    distance = TRUE_FRONT.query(front.F)[0]
    assert distance.mean() < 0.01
    # It spans the front and is sorted by the first objective.
    assert front.F[0, 0] < 0.01 and front.F[-1, 0] > 0.95
    assert np.all(np.diff(front.F[:, 0]) >= 0)
    assert front.evaluated_U.shape == (100 * 150, dim)
    # The knee of f2 = 1 - sqrt(f1) (farthest from f1 + f2 = 1) is at f1 = 1/4, but the distance
    # sqrt(f1) - f1 is flat there (0.246 at f1 = 0.19) and an extreme of the found front sets the
    # normalisation (d = 5: a point at f1 = 3e-12, f2 = 1.15), so measured f1 = 0.19 (d = 5), 0.25.
    assert front.F[front.knee(), 0] == pytest.approx(0.25, abs=0.1)


def test_nsga2_is_reproducible_and_checks_the_objectives():
    a = nsga2(zdt1, 3, pop_size=20, generations=10, seed=4)
    b = nsga2(zdt1, 3, pop_size=20, generations=10, seed=4)
    np.testing.assert_array_equal(a.F, b.F)
    with pytest.raises(ValueError, match="shape"):
        nsga2(lambda U: U[:, :1], 3, pop_size=20, generations=2)


def test_knee_of_a_hand_made_front():
    F = np.array([[0.0, 1.0], [0.1, 0.4], [0.2, 0.25], [0.5, 0.1], [1.0, 0.0]])
    # Distances below the line f1 + f2 = 1: 0, 0.35, 0.39, 0.28, 0 (x sqrt 2).
    assert knee_point(F) == 2
    # Invariant to the units of each objective and to the order of the points.
    assert knee_point(F * [1.0, 1e6]) == 2
    assert knee_point(F[::-1]) == 2
    # A straight front has no knee: the point nearest the utopia point (its middle) is taken.
    line = np.column_stack([np.linspace(0, 1, 5), np.linspace(1, 0, 5)])
    exact = np.column_stack([f1 := np.linspace(0, 1, 1001), 1 - np.sqrt(f1)])
    assert exact[knee_point(exact), 0] == pytest.approx(0.25, abs=1e-3)
    assert knee_point(line) == 2
    assert knee_point(F[:1]) == 0


def two_misfits(U):
    """Both misfits depend only on U[:, 0] (optima at 0.30 and 0.34); U[:, 1] is inert."""
    return np.column_stack([np.hypot(U[:, 0] - 0.30, 0.1), np.hypot(U[:, 0] - 0.34, 0.1)])


SPACE = ParameterSpace([
    Parameter("bond_strength", 1e5, 1e7, "Pa", "log", "bonds.strength"),
    Parameter("friction_coefficient", 0.1, 0.7, "1", "linear", "interactions.friction"),
])


def test_identifiability_separates_the_identified_from_the_inert_parameter():
    """Near-optimal: max misfit <= 1.1 x 0.102, i.e. u0 in [0.289, 0.351] (width 6 %), u1 free."""
    front = nsga2(two_misfits, 2, pop_size=40, generations=30, seed=0)
    result = identifiability(front, SPACE, objectives=two_misfits, rel_tol=0.1, seed=0)
    np.testing.assert_array_equal(result.identified, [True, False])
    assert result.width[0] == pytest.approx(0.062, abs=0.01)
    assert result.width[1] > 0.9
    # Intervals in physical units: the analytic near-optimal set u0 in [0.289, 0.351] (docstring)
    # mapped by the log scale, bond strength = 10^(5 + 2 u0) Pa, within 0.01 in u0.
    assert result.low[0] == pytest.approx(10 ** (5 + 2 * 0.289), rel=np.log(10) * 2 * 0.01)
    assert result.high[0] == pytest.approx(10 ** (5 + 2 * 0.351), rel=np.log(10) * 2 * 0.01)
    assert result.low[1] == pytest.approx(0.1, abs=0.05) and result.high[1] == pytest.approx(0.7, abs=0.05)
    assert result.best == pytest.approx(np.hypot(0.02, 0.1), rel=1e-3)
    assert "bond_strength" in result.table()


def test_a_ridge_leaves_both_parameters_unidentified():
    """Only u0 + u1 matters: each alone is free along the ridge; a cut through the optimum
    would call both identified, the projection of the near-optimal set does not."""

    def ridge(U):
        s = U[:, 0] + U[:, 1]
        return np.column_stack([np.hypot(s - 1.0, 0.05), np.hypot(s - 1.02, 0.05)])

    front = nsga2(ridge, 2, pop_size=40, generations=30, seed=0)
    result = identifiability(front, SPACE, objectives=ridge, seed=0)
    assert not np.any(result.identified)
    # From the samples alone (no exploration) the interval can only be narrower.
    alone = identifiability(front, SPACE)
    assert np.all(alone.width <= result.width + 1e-12)


def test_identifiability_rejects_mismatched_samples():
    with pytest.raises(ValueError, match="do not match"):
        identifiability((np.zeros((4, 3)), np.zeros((4, 2))), SPACE)


class _LineSurrogate:
    """A stand-in curve surrogate: prediction ``a U[:, k]`` on every grid point, std ``sigma``."""

    def __init__(self, k: int, a: float, sigma: float, n_grid: int = 5):
        self.k, self.a, self.sigma, self.n = k, a, sigma, n_grid

    def predict(self, U, return_std=False, include_noise=False):
        mean = self.a * np.repeat(np.atleast_2d(U)[:, [self.k]], self.n, axis=1)
        return (mean, np.full_like(mean, self.sigma)) if return_std else mean


def _implausible_intervals(sigma: float, s: float = 0.02, rule: str = "implausibility", replicates: int = 1):
    """Tabletability follows u0, compressibility u1, u2 inert; data z = 0.5 on both curves with
    std s: the non-implausible set is |0.5 - u| <= 3 sqrt(s^2 + sigma^2) in u0 and u1."""
    from calibration.pipeline.optimise_stage import _identifiability, make_implausibility, make_objectives

    space = ParameterSpace([Parameter(f"p{k}", 0.0, 1.0, "1", "linear", f"x.p{k}") for k in range(3)])
    models = {"tabletability": _LineSurrogate(0, 1.0, sigma),
              "compressibility": _LineSurrogate(1, 1.0, sigma)}  # fmt: skip
    curves = {v: (np.full(5, 0.5), np.full(5, s)) for v in ("tensile_strength", "volume_reduction")}
    objectives = make_objectives(models, curves)
    U = np.array([[0.5, 0.5, 0.5], [0.49, 0.51, 0.2], [0.52, 0.5, 0.9]])
    front = ParetoFront(U=U, F=objectives(U), evaluated_U=U, evaluated_F=objectives(U))
    out = _identifiability(front, space, objectives, {"rule": rule, "n_chains": 40, "n_steps": 150}, seed=1,
                           implausibility=make_implausibility(models, curves, replicates))  # fmt: skip
    return out["near_optimal_unit"][1], out["identified"][1], out["near_optimal_threshold"][1]


@pytest.mark.parametrize("sigma", [0.0, 0.05])
def test_non_implausible_intervals_widen_with_the_surrogate_uncertainty(sigma):
    """sigma 0: half-width 3 x 0.02 = 0.06 (identified, width 0.12 < 0.3); sigma 0.05: half-width
    3 sqrt(0.02^2 + 0.05^2) = 0.162 (width 0.323 > 0.3: not identified); u2 free either way.
    The walks approach the edges of the set from inside: within 0.015 of them."""
    unit, identified, cut = _implausible_intervals(sigma)
    half = 3 * np.hypot(0.02, sigma)
    assert cut == 3.0
    for k in (0, 1):
        assert unit[k, 0] == pytest.approx(0.5 - half, abs=0.015) and unit[k, 0] >= 0.5 - half - 1e-12
        assert unit[k, 1] == pytest.approx(0.5 + half, abs=0.015) and unit[k, 1] <= 0.5 + half + 1e-12
    assert unit[2, 0] < 0.05 and unit[2, 1] > 0.95
    np.testing.assert_array_equal(identified, [sigma == 0.0, sigma == 0.0, False])


def test_replicates_make_the_measured_mean_sharper():
    """Four replicates: the standard error 0.02 / 2 = 0.01, half-width 3 x 0.01 = 0.03."""
    unit, identified, _ = _implausible_intervals(0.0, replicates=4)
    assert unit[0, 0] == pytest.approx(0.47, abs=0.01) and unit[0, 1] == pytest.approx(0.53, abs=0.01)
    assert unit[0, 0] >= 0.47 - 1e-12 and unit[0, 1] <= 0.53 + 1e-12


def test_the_misfit_rule_ignores_the_surrogate_uncertainty():
    """The older cut (within 10 % of the best misfit) gives the same narrow intervals whatever
    the surrogate's std: why it is no longer the default."""
    narrow, *_ = _implausible_intervals(0.0, rule="misfit")
    wide_sigma, *_ = _implausible_intervals(0.05, rule="misfit")
    np.testing.assert_allclose(narrow, wide_sigma)
    assert narrow[0, 1] - narrow[0, 0] < 0.12
