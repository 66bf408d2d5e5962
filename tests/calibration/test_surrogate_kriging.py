"""CurveSurrogate on analytic functions: Branin (scalar), noisy Branin, a saturating curve family;
closed-form leave-one-out against explicit refits; the quality flag on pure noise."""

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor

from calibration.design import optimal_latin_hypercube
from calibration.surrogate import CurveSurrogate, metrics, quality_flag, validate


def branin(u):
    """Branin-Hoo on [-5, 10] x [0, 15], from unit-cube coordinates."""
    x1, x2 = -5.0 + 15.0 * u[:, 0], 15.0 * u[:, 1]
    b, c, t = 5.1 / (4 * np.pi**2), 5.0 / np.pi, 1.0 / (8 * np.pi)
    return (x2 - b * x1**2 + c * x1 - 6.0) ** 2 + 10.0 * (1 - t) * np.cos(x1) + 10.0


PRESSURE = np.linspace(0.0, 1.0, 40)  # grid of the curve family [1]


def saturating(u):
    """y(p; a, b) = a p / (1 + b p), a in [1, 3], b in [0.5, 5]: rows are curves on PRESSURE."""
    a, b = 1.0 + 2.0 * u[:, :1], 0.5 + 4.5 * u[:, 1:2]
    return a * PRESSURE / (1.0 + b * PRESSURE)


TEST_U = np.random.default_rng(123).random((200, 2))


def test_branin_is_reproduced_from_35_runs():
    """Measured: test R2 = 0.9982, LOO R2 = 0.9981 with 35 points."""
    U = optimal_latin_hypercube(35, 2, seed=0, iterations=30)
    model = CurveSurrogate(noise=False, n_restarts=1, seed=0).fit(U, branin(U))
    assert model.n_components_ == 1
    result = validate(model, TEST_U, branin(TEST_U))
    assert result["R2"] > 0.99
    assert result["prediction"].shape == (200, 1)
    assert model.leave_one_out()["R2"] > 0.98
    mean, std = model.predict(TEST_U, return_std=True)
    assert mean.shape == std.shape == (200, 1) and np.all(std >= 0)


def test_noise_level_is_recovered_and_the_mean_still_fits():
    """5 % noise = standard deviation 0.05 x std of Branin over the test points (2.68).
    Measured with 80 runs: fitted noise std 2.14 (ratio 0.80), R2 vs noise-free 0.9979,
    95 % coverage of noisy repeats 0.92."""
    U = optimal_latin_hypercube(80, 2, seed=0, iterations=20)
    sigma = 0.05 * branin(TEST_U).std()
    Y = branin(U) + sigma * np.random.default_rng(0).standard_normal(len(U))
    model = CurveSurrogate(noise=True, n_restarts=1, seed=0).fit(U, Y)
    assert 0.5 < model.noise_std_[0] / sigma < 2.0
    assert validate(model, TEST_U, branin(TEST_U))["R2"] > 0.95
    # Predictive std with the scatter covers noisy repeats about 95 % of the time.
    noisy = branin(TEST_U) + sigma * np.random.default_rng(1).standard_normal(200)
    assert 0.85 < validate(model, TEST_U, noisy)["coverage_95"] <= 1.0


def test_curve_family_is_recovered_on_a_reduced_basis():
    """Measured: 2 PCA components keep 99.94 %, test R2 = 0.9992, RMSE 0.0056 (curves up to 1.8);
    the basis truncation (0.06 % of the variance) is most of the error."""
    U = optimal_latin_hypercube(25, 2, seed=2, iterations=20)
    model = CurveSurrogate(noise=True, n_restarts=1, seed=0).fit(U, saturating(U))
    # the basis is the smallest PCA basis of the standardised curves keeping 99.9 % (independent SVD)
    y = saturating(U)
    z = (y - y.mean(0)) / np.where(y.std(0) > 0, y.std(0), 1.0)
    share = np.cumsum(np.linalg.svd(z, compute_uv=False) ** 2)
    assert model.n_components_ == int(np.searchsorted(share / share[-1], 0.999) + 1)
    assert model.explained_variance_ratio_.sum() >= 0.999
    result = validate(model, TEST_U, saturating(TEST_U))
    assert result["R2"] > 0.998
    assert result["RMSE"] < 0.01
    assert quality_flag(result) == "good"
    # The p = 0 column is constant (all zero): no R2 there, but predicted exactly.
    assert np.isnan(result["R2_per_output"][0])
    np.testing.assert_allclose(result["prediction"][:, 0], 0.0, atol=1e-9)
    # Both inputs matter; the length scales are per input (anisotropic).
    assert model.length_scales_.shape == (model.n_components_, 2)
    assert np.all(model.sensitivity_ > 0)


def test_inert_input_gets_a_long_length_scale():
    rng = np.random.default_rng(5)
    U = optimal_latin_hypercube(30, 3, seed=5, iterations=10)
    Y = np.sin(6 * U[:, 0]) + 0.01 * rng.standard_normal(30)
    model = CurveSurrogate(noise=True, n_restarts=0, seed=0).fit(U, Y)
    sens = model.sensitivity_
    assert sens[0] > 10 * max(sens[1], sens[2])


def test_closed_form_loo_equals_refits_with_the_kernel_fixed():
    """Oracle: for each run and component, a GP with the fitted kernel frozen, trained on the
    other runs, predicts exactly what the closed form gives (basis and scaling held fixed)."""
    U = optimal_latin_hypercube(15, 2, seed=4, iterations=10)
    Y = saturating(U) + 0.01 * np.random.default_rng(4).standard_normal((15, len(PRESSURE)))
    model = CurveSurrogate(noise=True, n_restarts=0, seed=0).fit(U, Y)
    loo = model.leave_one_out()
    T = np.empty((15, model.n_components_))
    for c, gp in enumerate(model.gps_):
        for i in range(15):
            keep = np.arange(15) != i
            frozen = GaussianProcessRegressor(kernel=gp.kernel_, optimizer=None, alpha=gp.alpha)
            T[i, c] = frozen.fit(U[keep], gp.y_train_[keep]).predict(U[i : i + 1])[0]
    explicit = model.y_mean_ + (T * model.score_scale_) @ model.components_ * model.y_scale_
    np.testing.assert_allclose(loo["prediction"], explicit, rtol=1e-6, atol=1e-8)
    assert loo["R2"] == pytest.approx(metrics(Y, explicit)["R2"], abs=1e-9)


def test_closed_form_loo_agrees_with_full_refits():
    """Each left-out run predicted by a surrogate refitted from scratch (hyperparameters,
    scaling, basis) on the others.  Measured: LOO R2 closed form 0.9868 vs refit 0.9861, RMSE
    5.64 vs 5.79.  (With 20-25 runs the refits can move the hyperparameters and the closed form is
    optimistic by up to 0.05 in R2.)"""
    U = optimal_latin_hypercube(30, 2, seed=6, iterations=10)
    Y = branin(U)
    closed = CurveSurrogate(noise=False, n_restarts=0, seed=0).fit(U, Y).leave_one_out()
    pred = np.empty((30, 1))
    for i in range(30):
        keep = np.arange(30) != i
        refitted = CurveSurrogate(noise=False, n_restarts=0, seed=0).fit(U[keep], Y[keep])
        pred[i] = refitted.predict(U[i : i + 1])
    refit = metrics(Y, pred)
    assert closed["R2"] == pytest.approx(refit["R2"], abs=0.01)
    assert closed["RMSE"] == pytest.approx(refit["RMSE"], rel=0.15)


def test_pure_noise_is_flagged_poor():
    """Measured: LOO R2 = 0.01."""
    rng = np.random.default_rng(9)
    U = rng.random((30, 3))
    Y = rng.standard_normal((30, 4))
    model = CurveSurrogate(noise=True, n_restarts=0, seed=0).fit(U, Y)
    loo = model.leave_one_out()
    assert loo["R2"] < 0.3
    assert quality_flag(loo) == "poor"
    assert quality_flag({"R2": float("nan")}) == "poor"


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="rows"):
        CurveSurrogate().fit(np.zeros((5, 2)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="constant"):
        CurveSurrogate().fit(np.random.default_rng(0).random((5, 2)), np.ones((5, 3)))
    with pytest.raises(RuntimeError, match="not fitted"):
        CurveSurrogate().predict(np.zeros((1, 2)))


def test_per_output_basis_matches_columns_fitted_alone():
    """basis="none": one GP per grid column, the same as fitting each column by itself."""
    U = optimal_latin_hypercube(20, 2, seed=8, iterations=5)
    Y = np.column_stack([branin(U), np.sin(4 * U[:, 0]) + U[:, 1]])
    both = CurveSurrogate(noise=False, n_restarts=0, basis="none").fit(U, Y)
    assert both.n_components_ == 2
    for k in range(2):
        alone = CurveSurrogate(noise=False, n_restarts=0, basis="none").fit(U, Y[:, k])
        np.testing.assert_allclose(both.predict(TEST_U)[:, k], alone.predict(TEST_U)[:, 0],
                                   rtol=1e-6, atol=1e-6)
