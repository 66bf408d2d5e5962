"""Latin hypercube designs: stratification, space-filling criteria, reproducibility."""

import numpy as np
import pytest
from scipy.stats import qmc

from calibration.design import (
    _CD2,
    _PhiP,
    centred_l2_discrepancy,
    latin_hypercube,
    maximin_distance,
    optimal_latin_hypercube,
    phi_p,
)


def assert_latin(u):
    n, d = u.shape
    assert np.all((u >= 0.0) & (u <= 1.0))
    strata = np.floor(u * n).astype(int)
    for k in range(d):
        np.testing.assert_array_equal(np.sort(strata[:, k]), np.arange(n))


@pytest.mark.parametrize("n, d", [(1, 1), (2, 3), (7, 1), (10, 2), (33, 5), (64, 8)])
def test_random_lhs_has_one_point_per_stratum(n, d):
    assert_latin(latin_hypercube(n, d, np.random.default_rng(n + d)))


@pytest.mark.parametrize("criterion", ["maximin", "cd2"])
@pytest.mark.parametrize("n, d", [(2, 2), (5, 1), (12, 3), (30, 6)])
def test_optimal_lhs_has_one_point_per_stratum(n, d, criterion):
    assert_latin(optimal_latin_hypercube(n, d, seed=3, criterion=criterion, iterations=5))


def test_cd2_matches_scipy_and_incremental_updates_match_full_recompute():
    rng = np.random.default_rng(0)
    u = rng.random((15, 4))
    assert centred_l2_discrepancy(u) ** 2 == pytest.approx(qmc.discrepancy(u, method="CD"), rel=1e-12)
    # phi_p -> 1 / maximin distance for large p.
    assert phi_p(u, p=400) == pytest.approx(1.0 / maximin_distance(u), rel=0.02)
    n, k = 12, 1
    L = np.argsort(rng.random((n, 3)), axis=0).astype(float)
    i = rng.integers(0, n, 25)
    j = (i + rng.integers(1, n, 25)) % n
    for crit in (_PhiP(50), _CD2()):
        value, cache = crit.state(L)
        fast = crit.exchange(L, value, cache, k, i, j)
        slow = []
        for a, b in zip(i, j, strict=True):
            L2 = L.copy()
            L2[[a, b], k] = L2[[b, a], k]
            slow.append(crit.state(L2)[0])
        np.testing.assert_allclose(fast, slow, rtol=1e-10)


@pytest.mark.parametrize("n, d", [(20, 2), (40, 5)])
def test_optimal_lhs_beats_random_lhs(n, d):
    """Measured (maximin distance / CD2; optimal vs median and best of 50 random LHS):
    (20, 2): 0.206 vs 0.065, 0.120 / 0.0280 vs 0.0469, 0.0387;
    (40, 5): 0.568 vs 0.200, 0.305 / 0.0578 vs 0.1058, 0.0912."""
    random = [latin_hypercube(n, d, np.random.default_rng(s)) for s in range(50)]
    mm = [maximin_distance(u) for u in random]
    cd = [centred_l2_discrepancy(u) for u in random]
    u_mm = optimal_latin_hypercube(n, d, seed=1, criterion="maximin", iterations=20)
    u_cd = optimal_latin_hypercube(n, d, seed=1, criterion="cd2", iterations=20)
    assert maximin_distance(u_mm) > np.max(mm)
    assert centred_l2_discrepancy(u_cd) < np.min(cd)
    assert maximin_distance(u_mm) > 1.5 * np.median(mm)


def test_optimal_lhs_is_reproducible_from_seed():
    a = optimal_latin_hypercube(15, 3, seed=7, iterations=5)
    b = optimal_latin_hypercube(15, 3, seed=7, iterations=5)
    c = optimal_latin_hypercube(15, 3, seed=8, iterations=5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    np.testing.assert_array_equal(latin_hypercube(9, 2, 4), latin_hypercube(9, 2, 4))


@pytest.mark.parametrize(
    "kwargs, error",
    [
        ({"n": 1, "d": 2}, ValueError),
        ({"n": 10, "d": 0}, ValueError),
        ({"n": 10.0, "d": 2}, TypeError),
        ({"n": 10, "d": 2, "criterion": "minimax"}, ValueError),
        ({"n": 10, "d": 2, "iterations": 0}, ValueError),
    ],
)
def test_degenerate_inputs_are_rejected(kwargs, error):
    with pytest.raises(error):
        optimal_latin_hypercube(**kwargs)


def test_criteria_reject_degenerate_designs():
    with pytest.raises(ValueError):
        latin_hypercube(0, 2)
    with pytest.raises(ValueError):
        maximin_distance(np.zeros((1, 2)))
    with pytest.raises(ValueError):
        centred_l2_discrepancy(np.full((3, 2), 1.5))
    assert phi_p(np.zeros((2, 2))) == np.inf
