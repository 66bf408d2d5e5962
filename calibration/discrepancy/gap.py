"""Held-out gap (§4.8) and the held-out improvement test of rule (c).

Whitened RMSE ``R = sqrt(mean z^2)`` of a set of held-out entries (whitened with the Cholesky
factor of their own Sigma block, so correlated neighbours count once); ``R ~ 1`` is the noise
floor.  Excess discrepancy ``D = sqrt(max(R^2 - 1, 0))``, gap closure ``1 - D_after / D_before``
(None when ``D_before = 0``); rule (f): the held-out chi2 of the extended model, counting the
uncertainty of its fitted parameters (:func:`heldout_adequacy`).  Reported per segment and
overall, for held-out blocks (interpolation) and the held-out condition (a strength level,
extrapolation) separately, with the raw-unit RMSE (where the entries share one observable).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2, norm

from calibration.discrepancy.noise import Whitener


def _rd(y, m, sigma, idx, observable) -> dict:
    z = Whitener(sigma, idx)(y - m)
    r = float(np.sqrt(np.mean(z**2)))
    one = len(set(observable[idx].tolist())) == 1  # raw RMSE only within one observable's units
    return {
        "R": r,
        "D": float(np.sqrt(max(r * r - 1.0, 0.0))),
        "n": int(len(idx)),
        "rmse_raw": float(np.sqrt(np.mean((y - m)[idx] ** 2))) if one else None,
    }


def heldout_gap(y: np.ndarray, m: np.ndarray, sigma: np.ndarray, layout) -> dict:
    """``{kind: {"overall": {R, D, n, rmse_raw}, "segments": {segment: {...}}}}`` for kind in
    ``block``, ``condition``, ``all``."""
    out = {}
    for kind in ("block", "condition", "all"):
        mask = layout.heldout != "" if kind == "all" else layout.heldout == kind
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            continue
        segs = {}
        for s in dict.fromkeys(layout.segment[idx].tolist()):
            segs[str(s)] = _rd(y, m, sigma, idx[layout.segment[idx] == s], layout.observable)
        out[kind] = {"overall": _rd(y, m, sigma, idx, layout.observable), "segments": segs}
    return out


def closure(before: dict, after: dict) -> dict:
    """Gap closure ``1 - D_after / D_before`` for every entry present in both."""

    def one(b, a):
        return None if b["D"] <= 0 else float(1.0 - a["D"] / b["D"])

    out = {}
    for kind, b in before.items():
        a = after[kind]
        out[kind] = {
            "overall": one(b["overall"], a["overall"]),
            "segments": {s: one(v, a["segments"][s]) for s, v in b["segments"].items()},
        }
    return out


def heldout_improvement(y, m0, mk, sigma, layout) -> dict:
    """Rule (c): paired one-sided test that the extended model's held-out change ``delta``
    moves towards the data.  With ``r0 = L_h^-1 (y - m0)`` and ``d = L_h^-1 (mk - m0)`` on all
    held-out entries, ``T = r0^T d / |d| ~ N(0, 1)`` when the change is unrelated to the
    held-out data (they are not used by the fits); the whitened SSE drops by ``2 r0^T d - |d|^2``."""
    idx = np.flatnonzero(layout.heldout != "")
    if idx.size == 0:
        return {"T": None, "p": None, "dSSE": None, "passed": False}
    W = Whitener(sigma, idx)
    r0, d = W(y - m0), W(mk - m0)
    nd = float(np.linalg.norm(d))
    if nd == 0:
        return {"T": 0.0, "p": 1.0, "dSSE": 0.0, "passed": False}
    t = float(r0 @ d) / nd
    dsse = float(2 * r0 @ d - nd * nd)
    return {"T": t, "p": float(norm.sf(t)), "dSSE": dsse}


def heldout_chi2(y, m, sigma, layout, jac=None, cov_u=None) -> tuple[float, int]:
    """``(r^T S^-1 r, n)`` on the held-out entries: ``r = y - m`` there, ``S = Sigma_h + J_h Cov(u)
    J_h^T`` (``jac``: ``dm/du`` (n_obs, n_par) at the fit, ``cov_u``: the fit's ``(J^T J)^-1``;
    without them Sigma_h alone); ``(0, 0)`` with nothing held out."""
    idx = np.flatnonzero(layout.heldout != "")
    if idx.size == 0:
        return 0.0, 0
    S = np.asarray(sigma, float)[np.ix_(idx, idx)]
    if jac is not None and cov_u is not None:
        Jh = np.asarray(jac, float)[idx]
        S = S + Jh @ np.asarray(cov_u, float) @ Jh.T
    z = Whitener(S)(np.asarray(y - m, float)[idx])
    return float(z @ z), int(idx.size)


def heldout_adequacy(y, m, sigma, layout, jac=None, cov_u=None, null=None) -> dict:
    """Rule (f): is what the fitted model ``m`` leaves on the held-out entries noise?  The held-out
    entries are in no fit, so ``q = r^T S^-1 r`` (:func:`heldout_chi2`) is chi2_n when Sigma is
    known; ``p_chi2`` is that upper tail.  Sigma estimated from a few replicates makes q heavier
    tailed, so with ``null`` (the bootstrap draws of q under the base fit, each with its own
    re-estimated Sigma: ``Null.heldout``) ``p`` is the bootstrap p-value, else ``p_chi2``.
    ``R`` is the RMS of the whitened r."""
    q, n = heldout_chi2(y, m, sigma, layout, jac, cov_u)
    if n == 0:
        return {"R": None, "n": 0, "p": None, "p_chi2": None, "null": None}
    p_chi2 = float(chi2.sf(q, n))
    if null is not None and len(null):
        p, kind = float((1 + np.sum(np.asarray(null) >= q)) / (len(null) + 1)), "bootstrap"
    else:
        p, kind = p_chi2, "chi2"
    return {"R": float(np.sqrt(q / n)), "n": n, "p": p, "p_chi2": p_chi2, "null": kind}
