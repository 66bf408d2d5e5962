"""Candidate fingerprints, testability, scores and minimum detectable strengths (§4.4-4.5).

``G_k = L^-1 (m(theta0, phi_k = probe) - m(theta0, 0)) / probe`` (one-sided finite probe;
whitened, training entries), ``F_k = P_perp G_k``, identifiability ``iota_k = |F_k| / |G_k|``,
one-sided score ``t_k = F_k^T z / |F_k|`` (only phi >= 0 counts), confusability
``c_jk = |F_j^T F_k| / (|F_j| |F_k|)``.  Untestable: ``iota_k < iota_min`` (default 0.15), a
required layout feature missing (e.g. ``S6`` for wall friction, ``multi_speed`` for rate), or no
signal at all.  MDE: the strength whose orthogonal signal ``|F_k| phi`` (mean kind) or
``|F_k| probe (phi / probe)^2`` (variance kind, quadratic near 0) reaches
``z_{1 - alpha/K} + z_{power}``, K the number of testable candidates; in the candidate's units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import norm

from calibration.discrepancy.fit import FitResult, Problem, perp, projector_basis


@dataclass
class Fingerprint:
    name: str
    raw: np.ndarray  # m(probe) - m(0), full layout (n_obs,), SI units, per probe
    G: np.ndarray  # whitened, per unit phi (training entries)
    F: np.ndarray  # P_perp G
    iota: float
    testable: bool
    reason: str
    score: float = 0.0
    mde: float | None = None


def fingerprints(problem: Problem, base: FitResult, candidates, iota_min: float = 0.15) -> list[Fingerprint]:
    """Fingerprints of the ``candidates`` not already in the packing, at the base fit."""
    pk, lay = problem.packing, problem.layout
    theta, phi = pk.split(base.x)
    m0 = base.m
    Q = projector_basis(base.J)
    out = []
    for c in candidates:
        if c.name in pk.free or c.name in pk.fixed:
            continue
        raw = np.asarray(pk.model.predict(theta, {**phi, c.name: c.probe}, lay), float) - m0
        G = problem.white(raw) / c.probe
        F = perp(Q, G)
        ng, nf = float(np.linalg.norm(G)), float(np.linalg.norm(F))
        iota = nf / ng if ng > 0 else 0.0
        missing = [r for r in c.requires if r not in lay.features]
        if missing:
            testable, reason = (
                False,
                f"data lack {', '.join(missing)}: {c.experiment or 'add that measurement'}",
            )
        elif ng == 0 or not np.isfinite(ng):
            testable, reason = False, "no signal in these observables"
        elif iota < iota_min:
            testable, reason = (
                False,
                (
                    f"collinear with the calibrated parameters (iota = {iota:.3f} < {iota_min}); "
                    f"{c.experiment or 'add a separating measurement'}"
                ),
            )
        else:
            testable, reason = True, ""
        out.append(Fingerprint(c.name, raw, G, F, iota, testable, reason))
    return out


def scores(fps: list[Fingerprint], z: np.ndarray) -> np.ndarray:
    """One-sided scores ``t_k`` (0 where |F_k| = 0)."""
    return np.array(
        [float(f.F @ z) / max(float(np.linalg.norm(f.F)), 1e-300) if np.any(f.F) else 0.0 for f in fps]
    )


def confusability(fps: list[Fingerprint]) -> np.ndarray:
    F = np.column_stack([f.F for f in fps]) if fps else np.zeros((0, 0))
    n = np.linalg.norm(F, axis=0)
    n[n == 0] = 1.0
    return np.abs(F.T @ F) / np.outer(n, n)


def minimum_detectable(fps: list[Fingerprint], candidates, alpha: float = 0.05, power: float = 0.8) -> None:
    """Set ``mde`` (candidate units) on each testable fingerprint (None on untestable ones)."""
    by = {c.name: c for c in candidates}
    k = max(1, sum(f.testable for f in fps))
    need = float(norm.ppf(1.0 - alpha / k) + norm.ppf(power))
    for f in fps:
        nf = float(np.linalg.norm(f.F))
        c = by[f.name]
        if not f.testable or nf == 0:
            f.mde = None
        elif c.kind == "mean":
            f.mde = need / nf
        else:  # signal |F| probe (phi/probe)^2 with F per unit phi at the probe
            f.mde = c.probe * float(np.sqrt(need / (nf * c.probe)))


def segment_profile(fp: Fingerprint, segments: np.ndarray) -> dict:
    """Share of ``|F_k|^2`` in each segment (training entries)."""
    tot = max(float(fp.F @ fp.F), 1e-300)
    return {str(s): float(np.sum(fp.F[segments == s] ** 2) / tot) for s in dict.fromkeys(segments.tolist())}
