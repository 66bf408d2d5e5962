"""Parametric bootstrap null (§4.4), seeded (``numpy.random.default_rng``).

Each draw simulates *replicate rows* around the base fit, ``row*_r = m0(theta0) + C eps_r``
(``C C^T = n_rep Sigma_meas``; ``strength_log_sd`` entries one common draw of their analytic
variance), adds the model term ``L_model eps`` to the mean, so ``y* = m0 + L eps*`` as in §4.4,
and then *re-estimates* Sigma from the simulated rows with the same estimator as for the data
(pooled with the same model packing-seed rows for the segment-factor correlation), so the null
includes the error of a covariance estimated from a few replicates.  The model term is drawn
with the correlation the data's Sigma gives it (:func:`~calibration.discrepancy.noise.model_part`).
theta (and effects already added) are refitted on each y* by ``refit_steps`` frozen-Jacobian Gauss-Newton
steps from theta0 within the bounds.  Statistics per draw: chi2_0, per-segment standardised
chi2 ``(chi2_s - n_s) / sqrt(2 n_s)`` and their max, the one-sided scores t_k of the
candidates, their max over testable candidates, and ``max_k LR*_k`` with the one-step
(score) approximation ``LR_k = max(t_k, 0)^2``, exact for a model linear in theta and phi_k
(or in phi_k^2 for variance-kind effects); and the held-out chi2 of the refit in the draw's own
Sigma (:func:`~calibration.discrepancy.gap.heldout_chi2`), the null of rule (f).  That null is
the base model's: rule (f) asks it of the extended model, which fits one strength more, but
the held-out entries are in neither fit and both count their fitted parameters' uncertainty.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cholesky

from calibration.discrepancy.fit import FitResult, Problem, projector_basis
from calibration.discrepancy.gap import heldout_chi2
from calibration.discrepancy.noise import Whitener, measurement_covariance, model_part, total_covariance

BOOTSTRAP_DEFAULTS = {"B": 200, "refit_steps": 3}


@dataclass
class Null:
    chi2: np.ndarray  # (B,)
    seg: np.ndarray  # (B, n_seg) standardised segment chi2
    segments: list
    scores: np.ndarray  # (B, K)
    max_score: np.ndarray  # (B,)
    max_lr: np.ndarray  # (B,)
    fnorm: np.ndarray | None = None  # (B, K) |F_k| per probe step in each draw's whitening
    heldout: np.ndarray | None = None  # (B,) held-out chi2 of the refit (rule (f)'s null)

    @staticmethod
    def pvalue(null: np.ndarray, observed: float) -> float:
        return float((1 + np.sum(null >= observed)) / (len(null) + 1))

    def quantile(self, name: str, alpha: float) -> float:
        return float(np.quantile(getattr(self, name), 1.0 - alpha))


def segment_stats(z: np.ndarray, segments: np.ndarray, order: list) -> np.ndarray:
    out = np.empty(len(order))
    for j, s in enumerate(order):
        v = z[segments == s]
        out[j] = (float(v @ v) - len(v)) / np.sqrt(2.0 * len(v))
    return out


def _row_factor(sigma_meas: np.ndarray, est: np.ndarray, n_rep: int) -> np.ndarray:
    sub = n_rep * sigma_meas[np.ix_(est, est)]
    sub = sub + np.diag(np.diag(sub)) * 1e-10
    return cholesky(sub, lower=True)


def _regular(s: np.ndarray) -> np.ndarray:
    """``s`` with its diagonal raised by 1e-10 of itself (and a tiny absolute term) so a
    Cholesky factor exists for a covariance with zero entries."""
    return s + np.eye(len(s)) * 1e-300 + np.diag(np.diag(s)) * 1e-10


def bootstrap_null(
    problem: Problem,
    base: FitResult,
    fps,
    sigma_meas: np.ndarray,
    sigma_model,
    n_rep: int,
    noise_cfg: dict,
    rng: np.random.Generator,
    B: int = 200,
    refit_steps: int = 3,
    pool: list | None = None,
) -> Null:
    """The null distribution of every statistic under the base model at its fit (``pool``: the
    model's packing-seed row sets, as given to :func:`measurement_covariance`)."""
    lay, pk, train = problem.layout, problem.packing, problem.white.idx
    segs = lay.segment[train]
    order = list(dict.fromkeys(segs.tolist()))
    fixed = ~np.isnan(lay.fixed_variance)
    est = np.flatnonzero(~fixed)
    fix = np.flatnonzero(fixed)
    C = _row_factor(sigma_meas, est, n_rep)
    Lm = (
        None
        if sigma_model is None
        else cholesky(_regular(model_part(sigma_meas, sigma_model, lay, noise_cfg, n_rep)), lower=True)
    )
    Jraw = base.dm_du
    raws = [f.raw for f in fps]
    npar = Jraw.shape[1]
    testable = np.array([f.testable for f in fps], bool)
    chi2 = np.empty(B)
    seg = np.empty((B, len(order)))
    sc = np.zeros((B, len(fps)))
    fn = np.zeros((B, len(fps)))
    ho = np.zeros(B)
    for b in range(B):
        rows = np.repeat(base.m[None, :], n_rep, axis=0)
        rows[:, est] += rng.standard_normal((n_rep, len(est))) @ C.T
        rows[:, fix] += rng.standard_normal(len(fix)) * np.sqrt(lay.fixed_variance[fix])
        y = rows.mean(axis=0)
        if Lm is not None:
            y = y + Lm @ rng.standard_normal(len(y))
        sm = measurement_covariance(rows, lay, noise_cfg, pool)
        sig = total_covariance(sm, sigma_model, y, lay, noise_cfg, n_rep)
        W = Whitener(sig, train)
        stacked = W(np.column_stack([Jraw] + raws)) if raws else W(Jraw)
        J, G = stacked[:, :npar], stacked[:, npar:]
        u, m = base.u.copy(), base.m
        for _ in range(refit_steps):
            z = W(y - m)
            du = np.linalg.lstsq(J, z, rcond=None)[0]
            u = np.clip(u + du, 0.0, 1.0)
            m = pk.predict(pk.to_x(u), lay)
        z = W(y - m)
        chi2[b] = z @ z
        seg[b] = segment_stats(z, segs, order)
        ho[b] = heldout_chi2(y, m, sig, lay, Jraw, np.linalg.pinv(J.T @ J))[0]
        if raws:
            Q = projector_basis(J)
            F = G - Q @ (Q.T @ G)
            nf = np.linalg.norm(F, axis=0)
            fn[b] = nf
            sc[b] = np.where(nf > 0, (F.T @ z) / np.where(nf > 0, nf, 1.0), 0.0)
    tsc = sc[:, testable] if testable.any() else np.zeros((B, 1))
    max_score = tsc.max(axis=1)
    max_lr = (np.maximum(tsc, 0.0) ** 2).max(axis=1)
    return Null(chi2, seg, order, sc, max_score, max_lr, fn, ho)
