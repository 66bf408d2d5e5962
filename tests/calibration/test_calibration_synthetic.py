"""End to end on a synthetic press model with a known answer: design -> noisy "DEM" runs ->
surrogates of both curves -> held-out validation -> NSGA-II -> knee -> identifiability.

Tabletability sigma_t(P) = s (1 - exp(-k P / P0)) and compressibility (volume reduction)
V(P) = 0.6 k P / P0 / (1 + k P / P0), P0 = 100 MPa: s [Pa] and k [1] are identifiable (k from
V alone, then s from sigma_t), the friction coefficient has no effect and must not be.
"""

import numpy as np

from calibration.design import optimal_latin_hypercube
from calibration.objectives import CurveObjectives
from calibration.optimise import identifiability, nsga2
from calibration.parameters import ParameterSpace
from calibration.surrogate import CurveSurrogate, quality_flag, validate

SPACE = ParameterSpace.from_dict([
    {"name": "bond_strength", "low": 1e5, "high": 1e7, "units": "Pa", "scale": "log", "target": "a"},
    {"name": "hardening", "low": 0.5, "high": 5.0, "units": "1", "scale": "linear", "target": "b"},
    {"name": "friction_coefficient", "low": 0.1, "high": 0.7, "units": "1", "scale": "linear",
     "target": "c"},
])
PRESSURE = np.linspace(25e6, 300e6, 12)  # [Pa]
TRUTH = np.array([1e6, 2.0, 0.4])


def press(x, rng=None, scatter=0.01):
    """Synthetic 'DEM': curves (n, 12) each, with relative run-to-run scatter."""
    s, k = x[:, :1], x[:, 1:2]
    q = k * PRESSURE / 100e6
    strength = s * (1.0 - np.exp(-q))
    volume = 0.6 * q / (1.0 + q)
    if rng is not None:
        strength = strength * (1.0 + scatter * rng.standard_normal(strength.shape))
        volume = volume * (1.0 + scatter * rng.standard_normal(volume.shape))
    return strength, volume


def test_synthetic_calibration_recovers_the_identifiable_parameters():
    """Measured: held-out R2 0.9994 (strength, 2 PCA components) and 0.990 (volume, 7: the 1 %
    scatter sets the ceiling); knee at (1.02e6 Pa, 1.99, 0.10); near-optimal intervals
    bond_strength [0.976e6, 1.019e6] Pa and hardening [1.92, 2.12] (identified), friction
    [0.10, 0.70] (not); 2.5 s."""
    rng = np.random.default_rng(0)
    U = optimal_latin_hypercube(30, SPACE.dim, seed=0, iterations=20)
    strength, volume = press(SPACE.from_unit(U), rng)
    surrogates = [CurveSurrogate(noise=True, n_restarts=0, seed=0).fit(U, Y) for Y in (strength, volume)]

    U_test = rng.random((10, SPACE.dim))  # 10 held-out runs, as in the source study
    for model, Y_test in zip(surrogates, press(SPACE.from_unit(U_test), rng), strict=True):
        result = validate(model, U_test, Y_test)
        assert quality_flag(result, r2_min=0.98) == "good", result["R2"]

    measured = press(TRUTH[None, :], np.random.default_rng(1), scatter=0.02)
    objectives = CurveObjectives([
        (surrogates[0].predict, measured[0][0], 0.02 * measured[0][0]),
        (surrogates[1].predict, measured[1][0], 0.02 * measured[1][0]),
    ])
    front = nsga2(objectives, SPACE.dim, pop_size=40, generations=40, seed=0)
    knee = SPACE.from_unit(front.U[front.knee()])
    np.testing.assert_allclose(knee[:2], TRUTH[:2], rtol=0.1)

    result = identifiability(front, SPACE, objectives=objectives, rel_tol=0.2, n_chains=50,
                             n_steps=100, seed=0)
    np.testing.assert_array_equal(result.identified, [True, True, False])
    assert np.all(result.low[:2] <= TRUTH[:2]) and np.all(TRUTH[:2] <= result.high[:2])
    assert "friction_coefficient" in result.table()
