"""Noise covariance ``Sigma = Sigma_meas + Sigma_model + floor`` and Cholesky whitening.

``Sigma_meas`` (covariance of the replicate *mean*, SI units of each observable squared):

* variances: per segment, the log sample variances of the replicate rows (``relative``
  observables first divided by the squared mean) are fitted by a quadratic (a line below 8
  entries) in the position along the segment (bias-corrected for the log of a chi-square), so
  a handful of replicates still gives stable variances;
* correlations (``noise.correlation``):

  - ``shrinkage``: Ledoit-Wolf shrinkage towards a scaled identity (the
    ``sklearn.covariance.ledoit_wolf_shrinkage`` formula, inlined for speed) of the standardised
    replicate deviations, with >= ``noise.min_replicates_corr`` replicates (default 4), else
    none (diagonal);
  - ``segment_factor``: a one-factor model with one loading per segment, ``R_ij = l_a l_b``
    (i in segment a, j in b, i != j), fitted by weighted least squares to the segment-block
    means of the pooled sample correlation of the standardised deviations of the replicate
    rows and of any ``pool`` row sets (the model's own packing-seed runs); ``l_a l_b`` is capped
    at ``noise.max_correlation``.  Replicate tablets and DEM packings differ by a shift of the
    whole curve: pooled over the 17 micro-scale Tier-B data sets (51 replicates) the
    deviations correlate 0.8-1.0 across S1-S4 and one eigenvalue holds 70 % of the variance;
    with a few replicates no entry-wise estimate is possible, the block means are steady;
  - ``auto``: ``shrinkage`` with >= ``min_replicates_corr`` replicates, else ``segment_factor``;
    ``none``: diagonal.  The default is ``shrinkage`` (with three replicates, as the DEM cases
    have, a diagonal Sigma): ``auto`` calibrates the null better (on common-mode toy noise the
    chi2 p-values are uniform, where the diagonal piles them up at 1), but on the DEM benchmark
    data it named an effect outside the library unless rule (f) was on, and rule (f) costs
    power on the analytic benchmark (README.md, "Discrepancy workflow", 2026-12-20);
* one replicate: no estimate; ``noise.fallback_sd`` ``{observable: SD of one replicate}`` must
  be given (``strength_mean`` as a coefficient of variation), else ``ValueError``;
* ``strength_log_sd`` entries take the analytic :attr:`Layout.fixed_variance`.

``Sigma_model`` is the model's own ``model_covariance(theta, layout)`` (DEM seed scatter plus
surrogate variance) or None; with ``segment_factor`` its variances take the same correlation
(:func:`model_part`: the model's packing scatter is the same kind of curve shift).  Floor:
every variance is raised to at least ``(noise.floor[observable])^2`` (``strength_mean``:
relative to ``|y|``), times (1 + 1e-9), so Sigma is never singular.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import cholesky, solve_triangular
from scipy.special import digamma

from calibration.discrepancy.observations import NOISE_KIND, Layout

CORRELATIONS = ("auto", "shrinkage", "segment_factor", "none")
NOISE_DEFAULTS = {
    "correlation": "shrinkage",
    "min_replicates_corr": 4,
    "max_correlation": 0.99,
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
    if cfg["correlation"] not in CORRELATIONS:
        raise ValueError(f"noise.correlation = {cfg['correlation']!r}: must be one of {list(CORRELATIONS)}")
    mc = cfg["max_correlation"]
    if not (isinstance(mc, int | float) and not isinstance(mc, bool) and 0.0 <= mc <= 0.999):
        raise ValueError(f"noise.max_correlation = {mc!r}: must be a number in [0, 0.999]")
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


def correlation_mode(config: dict | None, n_rep: int) -> str:
    """The correlation estimator ``noise.correlation`` resolves to with ``n_rep`` replicates."""
    return _mode(check_noise_config(config), n_rep)


def _mode(cfg: dict, n_rep: int) -> str:
    """:func:`correlation_mode` of an already checked config (the bootstrap calls it per draw)."""
    mode = cfg["correlation"]
    if mode == "auto":
        mode = "shrinkage" if n_rep >= cfg["min_replicates_corr"] else "segment_factor"
    return mode


def _standardised(rows: np.ndarray) -> np.ndarray:
    """Deviations from the column means over the per-column sample SD (0 where the SD is 0 or
    an entry is not finite): ``D^T D / (n - 1)`` is the sample correlation."""
    dev = rows - np.nanmean(rows, axis=0)
    sd = np.nanstd(rows, axis=0, ddof=1)
    ok = np.isfinite(dev) & (sd > 0)
    return np.where(ok, dev / np.where(sd > 0, sd, 1.0), 0.0)


def segment_factor(sets: list[np.ndarray], segments: np.ndarray, max_corr: float = 0.99) -> np.ndarray:
    """One-factor correlation ``(m, m)`` with one loading per segment (module docstring) from
    row sets ``(n_k, m)`` of the same entries (sets with n_k < 2 are skipped; without any, the
    identity).  The loadings ``l`` minimise ``sum_ab n_ab (B_ab - l_a l_b)^2``, ``B_ab`` the
    mean sample correlation over the ``n_ab`` entry pairs i in a, j in b, i != j."""
    m = len(segments)
    sets = [s for s in sets if len(s) >= 2]
    dof = sum(len(s) - 1 for s in sets)
    if not dof or m < 2:
        return np.eye(m)
    D = np.vstack([_standardised(s) for s in sets])
    S = D.T @ D / dof
    names = list(dict.fromkeys(segments.tolist()))
    idx = [np.flatnonzero(segments == a) for a in names]
    q = len(names)
    B, W = np.zeros((q, q)), np.zeros((q, q))
    for a, ia in enumerate(idx):
        for b, ib in enumerate(idx):
            blk = S[np.ix_(ia, ib)]
            n = blk.size - (len(ia) if a == b else 0)
            if n > 0:
                B[a, b] = (blk.sum() - (np.trace(blk) if a == b else 0.0)) / n
                W[a, b] = n
    w, v = np.linalg.eigh(B)  # start: the leading eigenpair of the block means
    lam = np.sqrt(max(w[-1], 0.0)) * v[:, -1] * (1.0 if v[:, -1].sum() >= 0 else -1.0)
    for _ in range(100):  # weighted rank-one fit: l_a = sum_b W B l_b / sum_b W l_b^2
        den = W @ lam**2
        new = np.where(den > 0, (W * B) @ lam / np.where(den > 0, den, 1.0), 0.0)
        step, lam = np.max(np.abs(new - lam)), new
        if step < 1e-10:
            break
    lam = np.clip(lam, -np.sqrt(max_corr), np.sqrt(max_corr))
    per = np.empty(m)
    for a, ia in enumerate(idx):
        per[ia] = lam[a]
    R = np.outer(per, per)
    np.fill_diagonal(R, 1.0)
    return R


def _log_var_bias(dof: int) -> float:
    return float(digamma(dof / 2.0) - math.log(dof / 2.0))


def measurement_covariance(
    rows: np.ndarray, layout: Layout, config: dict | None = None, pool: list | None = None
) -> np.ndarray:
    """Covariance ``(n_obs, n_obs)`` of the replicate mean of ``rows (n_rep, n_obs)``; ``pool``:
    further row sets ``(n_k, n_obs)`` of the same scatter that the ``segment_factor``
    correlation pools with the replicates (the model's packing-seed runs)."""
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
        mode = _mode(cfg, n_rep)
        if mode == "segment_factor":
            e = np.flatnonzero(est)
            sets = [rows[:, e]] + [np.asarray(p, float)[:, e] for p in (pool or [])]
            corr[np.ix_(e, e)] = segment_factor(sets, layout.segment[e], cfg["max_correlation"])
        elif mode == "shrinkage" and n_rep >= cfg["min_replicates_corr"]:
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


def model_part(
    sigma_meas: np.ndarray, sigma_model: np.ndarray, layout: Layout, config: dict | None, n_rep: int | None
) -> np.ndarray:
    """``Sigma_model`` as it enters the total: with the ``segment_factor`` correlation (for
    ``n_rep`` replicates) its variances on the estimated entries take the correlation of
    ``sigma_meas`` there; else unchanged."""
    return _model_part(sigma_meas, sigma_model, layout, check_noise_config(config), n_rep)


def _model_part(sigma_meas, sigma_model, layout: Layout, config: dict, n_rep: int | None) -> np.ndarray:
    sm = np.asarray(sigma_model, float)
    if sm.shape != np.shape(sigma_meas):
        raise ValueError(f"model_covariance has shape {sm.shape}, the layout needs {np.shape(sigma_meas)}")
    if n_rep is None or _mode(config, n_rep) != "segment_factor":
        return sm
    e = np.flatnonzero(np.isnan(layout.fixed_variance))
    sub = np.asarray(sigma_meas, float)[np.ix_(e, e)]
    d = np.sqrt(np.diag(sub))
    R = sub / np.outer(np.where(d > 0, d, 1.0), np.where(d > 0, d, 1.0))
    np.fill_diagonal(R, 1.0)
    out = np.diag(np.diag(sm)).astype(float)
    v = np.sqrt(np.maximum(np.diag(sm)[e], 0.0))
    out[np.ix_(e, e)] = R * np.outer(v, v)
    return out


def total_covariance(
    sigma_meas: np.ndarray,
    sigma_model: np.ndarray | None,
    y: np.ndarray,
    layout: Layout,
    config: dict | None = None,
    n_rep: int | None = None,
) -> np.ndarray:
    """``Sigma_meas + Sigma_model`` (:func:`model_part`, given ``n_rep``) with the stated floor
    (module docstring)."""
    cfg = check_noise_config(config)
    sigma = np.array(sigma_meas, float, copy=True)
    if sigma_model is not None:
        sigma += _model_part(sigma, sigma_model, layout, cfg, n_rep)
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
