"""Noise covariance ``Sigma = Sigma_meas + Sigma_model + floor`` and Cholesky whitening.

``Sigma_meas`` (covariance of the replicate *mean*, SI units of each observable squared):

* variances: per segment, the log sample variances of the replicate rows (``relative``
  observables first divided by the squared mean) are fitted by a quadratic (a line below 8
  entries) in the position along the segment (bias-corrected for the log of a chi-square), so
  a handful of replicates still gives stable variances;
* correlations: Ledoit-Wolf shrinkage towards a scaled identity (the
  ``sklearn.covariance.ledoit_wolf_shrinkage`` formula, inlined for speed) of the standardised
  replicate deviations with >= ``noise.min_replicates_corr`` replicates (default 4), else none
  (diagonal);
* one replicate: no estimate; ``noise.fallback_sd`` ``{observable: SD of one replicate}`` must
  be given (``strength_mean`` as a coefficient of variation), else ``ValueError``;
* ``strength_log_sd`` entries take the analytic :attr:`Layout.fixed_variance`.

``Sigma_model`` is the model's own ``model_covariance(theta, layout)`` (DEM seed scatter plus
surrogate variance) or None.  Floor: every variance is raised to at least
``(noise.floor[observable])^2`` (``strength_mean``: relative to ``|y|``), times (1 + 1e-9), so
Sigma is never singular.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import cholesky, solve_triangular
from scipy.special import digamma

from calibration.discrepancy.observations import NOISE_KIND, Layout

NOISE_DEFAULTS = {
    "min_replicates_corr": 4,
    "fallback_sd": None,
    "floor": {
        "loading_volume_reduction": 1e-5,
        "unloading_volume_reduction": 1e-5,
        "strength_mean": 1e-4,
        "strength_log_sd": 1e-3,
        "transmission_ratio": 1e-5,
    },
}


def check_noise_config(config: dict | None) -> dict:
    config = dict(config or {})
    unknown = set(config) - set(NOISE_DEFAULTS)
    if unknown:
        raise ValueError(f"unknown noise config key(s) {sorted(unknown)}; allowed: {sorted(NOISE_DEFAULTS)}")
    cfg = {**NOISE_DEFAULTS, **config}
    cfg["floor"] = {**NOISE_DEFAULTS["floor"], **(config.get("floor") or {})}
    m = cfg["min_replicates_corr"]
    if not isinstance(m, int) or m < 3:
        raise ValueError(f"noise.min_replicates_corr = {m!r}: must be an integer >= 3")
    for k, v in cfg["floor"].items():
        if not (isinstance(v, int | float) and v > 0):
            raise ValueError(f"noise.floor[{k!r}] = {v!r}: must be > 0")
    return cfg


def _lw_shrinkage(x: np.ndarray) -> float:
    """Ledoit-Wolf (2004) shrinkage intensity of centred samples ``x (n, p)`` (as sklearn)."""
    n, p = x.shape
    emp = x.T @ x / n
    mu = np.trace(emp) / p
    delta = np.sum((emp - mu * np.eye(p)) ** 2) / p
    x2 = x**2
    beta = min(np.sum((x2.T @ x2) / n - emp**2) / (p * n), delta)
    return float(beta / delta) if delta > 0 else 1.0


def _log_var_bias(dof: int) -> float:
    return float(digamma(dof / 2.0) - math.log(dof / 2.0))


def measurement_covariance(rows: np.ndarray, layout: Layout, config: dict | None = None) -> np.ndarray:
    """Covariance ``(n_obs, n_obs)`` of the replicate mean of ``rows (n_rep, n_obs)``."""
    cfg = check_noise_config(config)
    n_rep, m = rows.shape
    mean = rows.mean(axis=0)
    fixed = ~np.isnan(layout.fixed_variance)
    est = ~fixed
    scale = np.ones(m)
    rel = np.array([NOISE_KIND[o] == "relative" for o in layout.observable])
    scale[rel] = np.abs(mean[rel])
    var_row = np.zeros(m)
    if n_rep == 1:
        fb = cfg["fallback_sd"]
        if not fb:
            raise ValueError(
                "one replicate: Sigma_meas cannot be estimated; give noise.fallback_sd "
                "{observable: SD of one replicate} (strength_mean as a CV)"
            )
        for i in np.flatnonzero(est):
            o = str(layout.observable[i])
            if o not in fb:
                raise ValueError(f"noise.fallback_sd has no entry for observable {o!r}")
            var_row[i] = (fb[o] * scale[i]) ** 2
        corr = np.eye(m)
    else:
        dof = n_rep - 1
        s2 = rows.var(axis=0, ddof=1) / scale**2
        for segment in np.unique(layout.segment[est]):
            idx = np.flatnonzero(est & (layout.segment == segment))
            ls = np.log(np.maximum(s2[idx], 1e-300)) - _log_var_bias(dof)
            t = np.linspace(0.0, 1.0, len(idx))
            if len(idx) >= 3:
                deg = 2 if len(idx) >= 8 else 1
                V = np.vander(t - 0.5, deg + 1)
                fitted = V @ np.linalg.lstsq(V, ls, rcond=None)[0]
            else:
                fitted = np.full(len(idx), ls.mean())
            var_row[idx] = np.exp(fitted) * scale[idx] ** 2
        floor = np.array([cfg["floor"][str(o)] for o in layout.observable]) * scale
        var_row = np.maximum(var_row, floor**2)
        corr = np.eye(m)
        if n_rep >= cfg["min_replicates_corr"]:
            e = np.flatnonzero(est)
            std = (rows[:, e] - mean[e]) / np.sqrt(var_row[e])
            std = std - std.mean(axis=0)
            emp = std.T @ std / n_rep
            lam = _lw_shrinkage(std)
            c = (1.0 - lam) * emp + lam * np.trace(emp) / len(e) * np.eye(len(e))
            d = np.sqrt(np.diag(c))
            if np.all(d > 0):  # else (no scatter at all) keep the identity
                corr[np.ix_(e, e)] = c / np.outer(d, d)
    sd = np.sqrt(var_row)
    sigma = corr * np.outer(sd, sd) / n_rep
    sigma[fixed, :] = 0.0
    sigma[:, fixed] = 0.0
    sigma[fixed, fixed] = layout.fixed_variance[fixed]
    return sigma


def total_covariance(
    sigma_meas: np.ndarray,
    sigma_model: np.ndarray | None,
    y: np.ndarray,
    layout: Layout,
    config: dict | None = None,
) -> np.ndarray:
    """``Sigma_meas + Sigma_model`` with the stated floor (module docstring)."""
    cfg = check_noise_config(config)
    sigma = np.array(sigma_meas, float, copy=True)
    if sigma_model is not None:
        sm = np.asarray(sigma_model, float)
        if sm.shape != sigma.shape:
            raise ValueError(f"model_covariance has shape {sm.shape}, the layout needs {sigma.shape}")
        sigma += sm
    floor = np.array([cfg["floor"][str(o)] for o in layout.observable])
    rel = np.array([NOISE_KIND[o] == "relative" for o in layout.observable])
    floor[rel] *= np.abs(y[rel])
    d = np.diag(sigma)
    sigma[np.diag_indices_from(sigma)] = np.maximum(d, floor**2) * (1.0 + 1e-9)
    return sigma


class Whitener:
    """``z = L^-1 r`` for ``Sigma = L L^T`` (lower Cholesky) of a sub-block ``idx`` of Sigma."""

    def __init__(self, sigma: np.ndarray, idx: np.ndarray | None = None):
        self.idx = np.arange(len(sigma)) if idx is None else np.asarray(idx)
        sub = sigma[np.ix_(self.idx, self.idx)]
        self.L = cholesky(sub, lower=True)

    def __call__(self, r: np.ndarray) -> np.ndarray:
        """Whiten ``r`` (full-length vector or (n_full, k) matrix) restricted to ``idx``."""
        return solve_triangular(self.L, np.asarray(r)[self.idx], lower=True)

    def whiten_sub(self, r_sub: np.ndarray) -> np.ndarray:
        return solve_triangular(self.L, r_sub, lower=True)
