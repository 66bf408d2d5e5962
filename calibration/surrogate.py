"""Kriging surrogate of response curves (Gaussian-process regression on a reduced basis).

A response curve is sampled on a fixed grid (e.g. tensile strength [Pa] at fixed compaction
pressures), so a run gives ``Y (m,)``.  :class:`CurveSurrogate`

1. standardises each grid column over the runs (``(Y - mean) / std``; a constant column keeps
   ``std = 1``);
2. projects onto the principal components of the standardised curves (SVD), keeping the fewest
   that explain ``variance_fraction`` (default 99.9 %) of their variance, at most ``n - 1``;
   ``basis="none"`` skips this and models every grid column;
3. fits one ``GaussianProcessRegressor`` per retained score, on scores scaled to unit variance,
   with the kernel ``ConstantKernel * Matern(nu=2.5, one length scale per input) + WhiteKernel``
   (the white term is the DEM run-to-run scatter; ``noise=False`` drops it);
4. predicts by mapping the GP means back; the variances of independent scores add.

Inputs are unit-cube coordinates (see :class:`calibration.parameters.ParameterSpace`).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.linalg import cho_solve
from sklearn.base import BaseEstimator
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern, WhiteKernel

LENGTH_SCALE_BOUNDS = (1e-2, 1e2)  # unit-cube units; the upper bound means "input irrelevant"
NOISE_BOUNDS = (1e-8, 1.0)  # variance, relative to a unit-variance score
AMPLITUDE_BOUNDS = (1e-2, 1e2)


def _as_2d(a, what: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"{what} must be 1-D or 2-D, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} contains non-finite values")
    return a


class CurveSurrogate(BaseEstimator):
    """Gaussian-process surrogate of curve-valued responses.

    Parameters
    ----------
    noise : bool
        Add a ``WhiteKernel`` (fitted noise variance) to every GP.
    n_restarts : int
        Extra optimiser restarts of the marginal likelihood per GP (sklearn's
        ``n_restarts_optimizer``).
    seed : int
        Seed of the restarts.
    basis : {"pca", "none"}
        Reduced basis of the standardised curves, or one GP per grid column.
    variance_fraction : float
        Fraction of the standardised-curve variance the PCA basis keeps.
    kernel : {"matern", "rbf"}
        Matern(nu = 2.5) or squared-exponential correlation, anisotropic in both cases.

    Attributes (after ``fit``)
    --------------------------
    gps_ : list of GaussianProcessRegressor, one per basis component
    n_components_ : int
    explained_variance_ratio_ : ndarray (n_components_,)
    length_scales_ : ndarray (n_components_, d), unit-cube units
    noise_std_ : ndarray (m,), fitted scatter per grid point, in the units of ``Y``
    sensitivity_ : ndarray (d,), ``sum_c w_c / l_c`` over components, weights ``w_c`` the
        explained variance ratios; large means the input matters.
    """

    def __init__(
        self,
        noise: bool = True,
        n_restarts: int = 2,
        seed: int = 0,
        basis: str = "pca",
        variance_fraction: float = 0.999,
        kernel: str = "matern",
    ):
        self.noise = noise
        self.n_restarts = n_restarts
        self.seed = seed
        self.basis = basis
        self.variance_fraction = variance_fraction
        self.kernel = kernel

    # --- fitting ---------------------------------------------------------------------------------
    def _kernel(self, d: int):
        if self.kernel == "matern":
            corr = Matern(length_scale=np.full(d, 0.3), length_scale_bounds=LENGTH_SCALE_BOUNDS, nu=2.5)
        elif self.kernel == "rbf":
            corr = RBF(length_scale=np.full(d, 0.3), length_scale_bounds=LENGTH_SCALE_BOUNDS)
        else:
            raise ValueError(f"kernel must be 'matern' or 'rbf', got {self.kernel!r}")
        k = ConstantKernel(1.0, AMPLITUDE_BOUNDS) * corr
        if self.noise:
            k = k + WhiteKernel(1e-2, NOISE_BOUNDS)
        return k

    def fit(self, U, Y) -> CurveSurrogate:
        """Fit to ``U (n, d)`` in the unit cube and curves ``Y (n, m)`` (or ``(n,)``)."""
        U = _as_2d(U, "U")
        Y = _as_2d(Y, "Y")
        n, d = U.shape
        if Y.shape[0] != n:
            raise ValueError(f"U has {n} rows but Y has {Y.shape[0]}")
        if n < 3:
            raise ValueError(f"need at least 3 runs to fit a surrogate, got {n}")
        if self.basis not in ("pca", "none"):
            raise ValueError(f"basis must be 'pca' or 'none', got {self.basis!r}")
        if not 0.0 < self.variance_fraction <= 1.0:
            raise ValueError(f"variance_fraction must be in (0, 1], got {self.variance_fraction}")
        self.U_, self.Y_ = U, Y
        self.y_mean_ = Y.mean(axis=0)
        std = Y.std(axis=0, ddof=1)
        self.y_scale_ = np.where(std > 1e-12 * (np.abs(self.y_mean_) + 1.0), std, 1.0)
        Z = (Y - self.y_mean_) / self.y_scale_
        if self.basis == "pca":
            _, s, vt = np.linalg.svd(Z, full_matrices=False)
            var = s**2
            if var.sum() <= 0.0:
                raise ValueError("Y is constant over the runs: nothing to model")
            ratio = var / var.sum()
            k = int(np.searchsorted(np.cumsum(ratio), self.variance_fraction - 1e-12) + 1)
            k = min(k, n - 1, len(s))
            self.components_ = vt[:k]  # (k, m), orthonormal rows
            self.explained_variance_ratio_ = ratio[:k]
        else:
            self.components_ = np.eye(Y.shape[1])
            var = Z.var(axis=0) + 1e-300
            self.explained_variance_ratio_ = var / var.sum()
        scores = Z @ self.components_.T  # (n, k)
        sd = scores.std(axis=0, ddof=1)
        self.score_scale_ = np.where(sd > 1e-12, sd, 1.0)
        T = scores / self.score_scale_
        self.n_components_ = T.shape[1]
        self.gps_ = []
        with warnings.catch_warnings():
            # A length scale at its upper bound is the expected verdict for an inert input.
            warnings.simplefilter("ignore", ConvergenceWarning)
            for c in range(self.n_components_):
                gp = GaussianProcessRegressor(
                    kernel=self._kernel(d),
                    alpha=1e-10,
                    normalize_y=False,  # scores are already zero-mean, unit-variance
                    n_restarts_optimizer=self.n_restarts,
                    random_state=self.seed + c,
                )
                self.gps_.append(gp.fit(U, T[:, c]))
        return self

    def _check_fitted(self):
        if not hasattr(self, "gps_"):
            raise RuntimeError("CurveSurrogate is not fitted; call fit(U, Y) first")

    # --- fitted properties -----------------------------------------------------------------------
    def _parts(self, gp):
        """(amplitude, correlation kernel, noise variance) of a fitted GP."""
        k = gp.kernel_
        if self.noise:
            k, white = k.k1, k.k2
            noise = white.noise_level
        else:
            noise = 0.0
        return k.k1.constant_value, k.k2, noise

    @property
    def length_scales_(self) -> np.ndarray:
        self._check_fitted()
        d = self.U_.shape[1]
        return np.array([np.broadcast_to(self._parts(gp)[1].length_scale, (d,)) for gp in self.gps_])

    @property
    def length_scales(self) -> np.ndarray:
        """Alias of :attr:`length_scales_`."""
        return self.length_scales_

    @property
    def sensitivity_(self) -> np.ndarray:
        return self.explained_variance_ratio_ @ (1.0 / self.length_scales_)

    def _to_output_variance(self, score_var) -> np.ndarray:
        """Variances of independent unit scores ``(..., k)`` -> variances of ``Y`` ``(..., m)``."""
        return (score_var * self.score_scale_**2) @ (self.components_**2) * self.y_scale_**2

    @property
    def noise_variance_(self) -> np.ndarray:
        """Per-component fitted white-noise variance, in unit-score units."""
        self._check_fitted()
        return np.array([self._parts(gp)[2] for gp in self.gps_])

    @property
    def noise_std_(self) -> np.ndarray:
        return np.sqrt(self._to_output_variance(self.noise_variance_))

    # --- prediction ------------------------------------------------------------------------------
    def predict(self, U, return_std: bool = False, include_noise: bool = False):
        """Predict curves at ``U (k, d)``.

        Returns ``mean (k, m)`` and, with ``return_std``, ``std (k, m)``: the uncertainty of the
        mean response, plus the fitted run-to-run scatter when ``include_noise``.  Truncated
        basis components are not part of the std.
        """
        self._check_fitted()
        U = _as_2d(U, "U")
        if U.shape[1] != self.U_.shape[1]:
            raise ValueError(f"U must have {self.U_.shape[1]} columns, got {U.shape[1]}")
        means, variances = [], []
        for gp in self.gps_:
            if return_std:
                mu, sd = gp.predict(U, return_std=True)
                var = sd**2
                if not include_noise:
                    var = np.maximum(var - self._parts(gp)[2], 0.0)
                variances.append(var)
            else:
                mu = gp.predict(U)
            means.append(mu)
        T = np.column_stack(means)
        mean = self.y_mean_ + (T * self.score_scale_) @ self.components_ * self.y_scale_
        if not return_std:
            return mean
        return mean, np.sqrt(self._to_output_variance(np.column_stack(variances)))

    # --- validation ------------------------------------------------------------------------------
    def leave_one_out(self) -> dict:
        """Closed-form leave-one-out metrics (Rasmussen & Williams 2006, eq. 5.12).

        For each GP with its fitted kernel held fixed, the prediction at run ``i`` from the others
        is ``t_i - [K^-1 t]_i / [K^-1]_ii`` with variance ``1 / [K^-1]_ii`` (``K`` includes the
        noise term).  The standardisation and basis are those of the full fit.  Returns the
        :func:`metrics` dict against the stored ``Y``, plus ``"prediction"`` and ``"std"``
        ``(n, m)`` (the latter includes the noise, as the left-out run is a noisy observation).
        """
        self._check_fitted()
        n = self.U_.shape[0]
        T_loo = np.empty((n, self.n_components_))
        var_loo = np.empty_like(T_loo)
        for c, gp in enumerate(self.gps_):
            k_inv = cho_solve((gp.L_, True), np.eye(n))
            diag = np.diag(k_inv)
            t = gp.y_train_
            T_loo[:, c] = t - gp.alpha_ / diag
            var_loo[:, c] = 1.0 / diag
        prediction = self.y_mean_ + (T_loo * self.score_scale_) @ self.components_ * self.y_scale_
        std = np.sqrt(self._to_output_variance(var_loo))
        out = metrics(self.Y_, prediction, std)
        out["prediction"], out["std"] = prediction, std
        return out


def metrics(Y_true, Y_pred, Y_std=None) -> dict:
    """Agreement of predicted with simulated curves, both ``(n, m)``.

    ``R2`` overall is ``1 - SSE / SST`` summed over all grid points (``SST`` about each grid
    point's mean), ``RMSE`` overall is the root mean square over all entries; both are also
    given per grid point (``R2_per_output`` is NaN where the simulated values are constant).
    With ``Y_std``, ``coverage_95`` is the fraction of values within ``1.96 std``.
    """
    Y_true, Y_pred = _as_2d(Y_true, "Y_true"), _as_2d(Y_pred, "Y_pred")
    if Y_true.shape != Y_pred.shape:
        raise ValueError(f"shapes differ: {Y_true.shape} vs {Y_pred.shape}")
    if Y_true.shape[0] < 2:
        raise ValueError("need at least 2 points to compute R2")
    resid = Y_true - Y_pred
    sse = np.sum(resid**2, axis=0)
    sst = np.sum((Y_true - Y_true.mean(axis=0)) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        r2_out = np.where(sst > 0.0, 1.0 - sse / sst, np.nan)
    out = {
        "R2": float(1.0 - sse.sum() / sst.sum()) if sst.sum() > 0 else float("nan"),
        "RMSE": float(np.sqrt(np.mean(resid**2))),
        "R2_per_output": r2_out,
        "RMSE_per_output": np.sqrt(np.mean(resid**2, axis=0)),
        "n_points": int(Y_true.shape[0]),
    }
    if Y_std is not None:
        Y_std = _as_2d(Y_std, "Y_std")
        out["coverage_95"] = float(np.mean(np.abs(resid) <= 1.96 * Y_std))
    return out


def validate(surrogate: CurveSurrogate, U_test, Y_test) -> dict:
    """:func:`metrics` of ``surrogate`` on held-out runs ``U_test (k, d)``, ``Y_test (k, m)``;
    also returns ``"prediction"`` and ``"std"`` (with the noise term) for a predicted-vs-
    simulated plot."""
    mean, std = surrogate.predict(U_test, return_std=True, include_noise=True)
    out = metrics(Y_test, mean, std)
    out["prediction"], out["std"] = mean, std
    return out


def quality_flag(metrics: dict, r2_min: float = 0.8) -> str:
    """``"poor"`` when the overall ``R2`` is below ``r2_min`` (or not finite), else ``"good"``."""
    r2 = metrics["R2"]
    return "good" if np.isfinite(r2) and r2 >= r2_min else "poor"
