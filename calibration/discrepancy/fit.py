"""Whitened least-squares fits on the training entries.

``z(x) = L^-1 (y - m(x))[train]`` with ``x`` = theta plus any free effect strengths (see
:class:`~calibration.discrepancy.model.Packing`), fitted in unit-box coordinates by
``scipy.optimize.least_squares`` within bounds, multi-start (the centre of the box and
``n_starts - 1`` seeded uniform starts; a warm start from the previous iteration alone).  The
whitened Jacobian ``J = -dz/du`` (central differences, one-sided at the bounds) gives the projector
``P_perp = I - Q Q^T`` (``Q`` an orthonormal basis of span(J)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from calibration.discrepancy.model import Packing
from calibration.discrepancy.noise import Whitener

FIT_DEFAULTS = {"n_starts": 4, "max_nfev": 200, "lr_tol": 1e-6}


@dataclass
class Problem:
    """What a fit needs: the packing, the layout, the data ``y (n_obs,)`` and the whitener of
    the training entries."""

    packing: Packing
    layout: object
    y: np.ndarray
    white: Whitener

    def residual_u(self, u: np.ndarray) -> np.ndarray:
        return self.white(self.y - self.packing.predict(self.packing.to_x(u), self.layout))


@dataclass
class FitResult:
    x: np.ndarray  # parameters (SI) in packing order
    u: np.ndarray  # unit-box coordinates
    chi2: float
    z: np.ndarray  # whitened training residual
    J: np.ndarray  # -dz/du (n_train, n_par)
    m: np.ndarray  # full prediction (n_obs,)
    names: list
    dm_du: np.ndarray | None = None  # raw dm/du (n_obs, n_par), every entry (J is its whitened training rows)


def model_jacobian(packing: Packing, layout, u: np.ndarray, h: float = 1e-4) -> np.ndarray:
    """``dm/du`` (n_obs, n_par) of the prediction: central differences, one-sided at the box edges."""
    cols = []
    for j in range(len(u)):
        up, dn = u.copy(), u.copy()
        a, b = min(h, 1.0 - u[j]), min(h, u[j])
        up[j] += a
        dn[j] -= b
        cols.append(
            (packing.predict(packing.to_x(up), layout) - packing.predict(packing.to_x(dn), layout)) / (a + b)
        )
    return np.column_stack(cols)


def _fit(problem: Problem, starts, max_nfev: int) -> FitResult:
    best = None
    n = len(problem.packing.low)
    for u0 in starts:
        u0 = np.clip(np.asarray(u0, float), 0.0, 1.0)
        r = least_squares(
            problem.residual_u,
            u0,
            bounds=(np.zeros(n), np.ones(n)),
            method="trf",
            x_scale=1.0,
            max_nfev=max_nfev,
            xtol=1e-10,
            ftol=1e-10,
            gtol=1e-10,
        )
        chi2 = float(r.fun @ r.fun)
        if best is None or chi2 < best[0]:
            best = (chi2, r.x)
    u = best[1]
    x = problem.packing.to_x(u)
    z = problem.residual_u(u)
    dm_du = model_jacobian(problem.packing, problem.layout, u)
    return FitResult(
        x,
        u,
        float(z @ z),
        z,
        problem.white(dm_du),
        problem.packing.predict(x, problem.layout),
        problem.packing.names,
        dm_du,
    )


def fit(
    problem: Problem,
    rng: np.random.Generator,
    n_starts: int = 4,
    warm: np.ndarray | None = None,
    max_nfev: int = 200,
) -> FitResult:
    """Multi-start fit; ``warm`` (SI parameters, e.g. the previous iteration's extended fit) is
    then the only start."""
    n = len(problem.packing.low)
    starts = [np.full(n, 0.5)]
    if warm is not None:
        starts = [problem.packing.to_u(warm)]
        n_starts = 1
    starts += [rng.random(n) for _ in range(max(n_starts - len(starts), 0))]
    return _fit(problem, starts, max_nfev)


def extended_fit(
    problem: Problem,
    base: FitResult,
    candidate,
    rng: np.random.Generator,
    lr_tol: float = 1e-6,
    max_nfev: int = 200,
    score_step: float | None = None,
) -> FitResult:
    """Fit (theta, free effects, phi_k) warm-started from ``base`` at phi_k = 0, the probe and
    ``score_step`` (a linearised estimate); asserts ``chi2_0 - chi2_k >= -lr_tol (1 + chi2_0)``."""
    ub = problem.packing.to_u(np.append(base.x, 0.0))[:-1]
    steps = {0.0, candidate.probe / candidate.upper}
    if score_step is not None and np.isfinite(score_step):
        steps.add(float(np.clip(score_step / candidate.upper, 0.0, 1.0)))
    starts = [np.append(ub, s) for s in sorted(steps)]
    res = _fit(problem, starts, max_nfev)
    lr = base.chi2 - res.chi2
    if lr < -lr_tol * (1.0 + base.chi2):
        raise AssertionError(
            f"extended fit with {candidate.name} raised chi2 ({base.chi2:.6g} -> {res.chi2:.6g}); "
            "the warm start at phi = 0 should make that impossible"
        )
    return res


def joint_fit(problem: Problem, fit_a: FitResult, fit_b: FitResult, max_nfev: int = 200) -> FitResult:
    """Fit with the last two effects (a, b) of the packing both free, warm-started from the fit
    with a alone (b = 0) and the fit with b alone (a = 0); chi2 <= both by construction."""
    pk = problem.packing
    xa = np.append(fit_a.x, 0.0)
    xb = np.insert(fit_b.x, len(fit_b.x) - 1, 0.0)
    return _fit(problem, [pk.to_u(xa), pk.to_u(xb)], max_nfev)


def profile_chi2(problem: Problem, fixed_value: float, candidate, warm: FitResult, steps: int = 4) -> float:
    """chi2 minimised over the other parameters with the last one (phi_k) held at ``fixed_value``:
    ``steps`` Gauss-Newton steps with the Jacobian frozen at ``warm`` (the extended fit), within
    the bounds; the smallest chi2 met is returned (an upper bound of the profile)."""
    pk = problem.packing
    x = np.array(warm.x, float)
    x[-1] = fixed_value
    u = pk.to_u(x)
    J = warm.J[:, :-1]
    z = problem.residual_u(u)
    best = float(z @ z)
    for _ in range(steps):
        u[:-1] = np.clip(u[:-1] + np.linalg.lstsq(J, z, rcond=None)[0], 0.0, 1.0)
        z = problem.residual_u(u)
        best = min(best, float(z @ z))
    return best


def projector_basis(J: np.ndarray, rtol: float = 1e-10) -> np.ndarray:
    """Orthonormal basis ``Q`` of span(J) (rank-revealing SVD)."""
    if J.size == 0:
        return np.zeros((J.shape[0], 0))
    U, s, _ = np.linalg.svd(J, full_matrices=False)
    return U[:, s > rtol * max(s[0], 1e-300)]


def perp(Q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``P_perp v = v - Q Q^T v``."""
    return v - Q @ (Q.T @ v)
