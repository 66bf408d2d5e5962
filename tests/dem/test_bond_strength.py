"""Weibull scatter of bond strengths (dem.bond_strength): mean, modulus, seed, no-scatter limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from dem.bond_strength import weibull_scale, weibull_strengths
from dem.bonds import B_SIGMA_C, make_bonds

N = 100_000


@pytest.mark.parametrize("modulus", [2.0, 5.0, 12.0])
def test_sample_mean_and_fitted_modulus(modulus):
    """Mean within 1 % and the fitted modulus within 3 %.  Standard errors at n = 1e5: mean
    cv / sqrt(n) <= 0.17 % (cv = 0.52 at m = 2), MLE modulus 0.78 m / sqrt(n) = 0.25 %: the
    tolerances are > 5 standard errors, so they hold for any seed, not just this one."""
    mean = 4.0e6  # [Pa]
    s = weibull_strengths(N, mean, modulus, np.random.default_rng(11))
    assert s.shape == (N,) and np.all(s > 0)
    assert s.mean() == pytest.approx(mean, rel=0.01)
    shape, loc, scale = stats.weibull_min.fit(s, floc=0.0)
    assert shape == pytest.approx(modulus, rel=0.03)
    assert scale == pytest.approx(weibull_scale(mean, modulus), rel=0.01)
    # the Weibull plot ln(-ln(1 - F)) = m ln s - m ln s0 is a line of slope m (median ranks)
    x = np.log(np.sort(s))
    f = (np.arange(1, N + 1) - 0.3) / (N + 0.4)
    slope = np.polyfit(x, np.log(-np.log1p(-f)), 1)[0]
    assert slope == pytest.approx(modulus, rel=0.03)


def test_scale_from_mean():
    assert weibull_scale(1.0, 1.0) == pytest.approx(1.0)  # exponential: mean = scale
    assert weibull_scale(3.0, 2.0) == pytest.approx(3.0 / (math.sqrt(math.pi) / 2))


def test_same_seed_same_strengths():
    a = weibull_strengths(1000, 1e6, 4.0, 7)
    b = weibull_strengths(1000, 1e6, 4.0, np.random.default_rng(7))
    c = weibull_strengths(1000, 1e6, 4.0, 8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("modulus", [None, math.inf])
def test_infinite_modulus_is_the_constant(modulus):
    rng = np.random.default_rng(0)
    s = weibull_strengths(50, 2.5e5, modulus, rng)
    np.testing.assert_array_equal(s, np.full(50, 2.5e5))
    assert rng.random() == np.random.default_rng(0).random()  # no draw was made


def test_scatter_narrows_with_the_modulus():
    cv = [np.std(s) / np.mean(s) for s in (weibull_strengths(N, 1.0, m, 3) for m in (3.0, 30.0))]
    assert cv[0] > 5 * cv[1]


def test_bad_arguments():
    with pytest.raises(ValueError, match="mean"):
        weibull_strengths(3, 0.0, 5.0, 0)
    with pytest.raises(ValueError, match="modulus"):
        weibull_strengths(3, 1.0, -1.0, 0)


def test_per_bond_strengths_reach_the_bond_table():
    """make_bonds takes the drawn arrays, permuted with the bonds it sorts."""
    sig = weibull_strengths(3, 1e6, 5.0, 1)
    b = make_bonds([2, 1, 0], [3, 2, 1], np.ones(4), 1e9, 1e9, sig, 1e6)
    np.testing.assert_array_equal(b.per_bond_table(np.ones(4))[:, B_SIGMA_C], sig[::-1])
    assert b.strength.shape == (3, 2)  # scattered strengths are kept per bond
