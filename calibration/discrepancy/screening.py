"""Candidate fingerprints, testability, scores and minimum detectable strengths (§4.4-4.5).

``G_k = L^-1 (m(theta0, phi_k = probe) - m(theta0, 0)) / probe`` (one-sided finite probe;
whitened, training entries), ``F_k = P_perp G_k``, identifiability ``iota_k = |F_k| / |G_k|``,
one-sided score ``t_k = F_k^T z / |F_k|`` (only phi >= 0 counts), confusability
``c_jk = |F_j^T F_k| / (|F_j| |F_k|)``.  Untestable: ``iota_k < iota_min`` (default 0.15), a
required layout feature missing (e.g. ``S6`` for wall friction, ``multi_speed`` for rate), an
effect it ``needs`` not in the model yet (adhesion without plasticity), no signal at all, or a
fingerprint not resolved from its own noise.  MDE: the strength whose
orthogonal signal ``|F_k| phi`` (mean kind) or ``|F_k| probe (phi / probe)^2`` (variance kind,
quadratic near 0) reaches ``z_{1 - alpha/K} + z_{power}``, K the number of testable candidates;
in the candidate's units.  Along the curve: the models' responses are not linear in phi (the DEM
model's rolling resistance at 0.5 gave 0.20 times its response at 0.2), so each fingerprint
carries ``g(phi)``, the expected score along ``F_k`` at strength phi in units of its value at
the probe, from the model's own prediction on a grid over ``[0, upper]`` (:func:`response_curve`);
every MDE is the smallest phi where ``g`` reaches the needed signal (:func:`strength_at`),
beyond ``upper`` by the kind's law from ``g(upper)`` (linear, or quadratic for a variance
effect), and None where ``g(upper) <= 0`` (no strength is detectable).  A linear response gives
the closed forms above.

Fingerprint noise: a model may give the covariance of its fingerprint estimates
(``fingerprint_noise(layout) -> {name: A (r, n_obs)}``, ``Cov = A^T A`` per unit phi; the DEM
model's comes from the seed-to-seed scatter of its probe-minus-reference runs and, on the
replicate-scatter entries, from the sampling variance of the probe's and the reference's log
SDs, so a variance-kind fingerprint has its noise too).  Its whitened,
projected trace ``nu_k = |P_perp L^-1 A^T|_F^2`` is the part of ``|F_k|^2`` that noise gives on
average, so ``snr_k = |F_k|^2 / nu_k`` says how much of a fingerprint is signal.  On data with
the effect at phi the score's mean is ``phi (|F_k|^2 - nu_k) / |F_k|`` (the noise is independent
of the data); ``mde_noise_aware`` uses that in place of ``|F_k| phi`` (None when nu_k >= |F_k|^2).
``snr_min`` > 0 makes a candidate with ``snr_k < snr_min`` untestable; the default 0 leaves this
off, because the measured signal/noise does not predict detection well: at the micro scale the
wall-friction fingerprint has snr 0.5-1.0 (correlated whitening) and is still named on 2 of 4
data sets with it hidden, while rolling resistance and plasticity at the tiny scale (snr 1.6-6)
are missed.  An effect that acts during the die fill changes the packing, so its probe runs lose
the common random numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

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
    mde_noise_aware: float | None = None
    mde_bootstrap: float | None = None
    noise: float = 0.0  # nu_k: expected |F_k|^2 from the fingerprint's own noise (0: none given)
    noise_along: float = 0.0  # F^T Cov(F) F (whitened, projected): the noise along F itself
    curve: tuple | None = None  # (phi (m,), g (m,)): response_curve; None: the kind's law
    targets: dict = field(default_factory=dict)  # {mde kind: the g each MDE needs (probe units)}

    @property
    def snr(self) -> float | None:
        return None if self.noise <= 0 else float(self.F @ self.F) / self.noise

    @property
    def signal_norm(self) -> float:
        """The expected score per unit phi, ``max(|F|^2 - nu, 0) / |F|``: the true orthogonal
        signal ``|F_true|`` times the cosine between it and the noisy estimate ``F``."""
        nf2 = float(self.F @ self.F)
        return max(nf2 - self.noise, 0.0) / np.sqrt(nf2) if nf2 > 0 else 0.0


def fingerprints(
    problem: Problem, base: FitResult, candidates, iota_min: float = 0.15, snr_min: float = 0.0
) -> list[Fingerprint]:
    """Fingerprints of the ``candidates`` not already in the packing, at the base fit."""
    pk, lay = problem.packing, problem.layout
    theta, phi = pk.split(base.x)
    m0 = base.m
    Q = projector_basis(base.J)
    get = getattr(pk.model, "fingerprint_noise", None)
    noise = (get(lay) if get is not None else None) or {}
    out = []
    for c in candidates:
        if c.name in pk.free or c.name in pk.fixed:
            continue
        raw = np.asarray(pk.model.predict(theta, {**phi, c.name: c.probe}, lay), float) - m0
        G = problem.white(raw) / c.probe
        F = perp(Q, G)
        ng, nf = float(np.linalg.norm(G)), float(np.linalg.norm(F))
        iota = nf / ng if ng > 0 else 0.0
        nu = nu_f = 0.0
        if noise.get(c.name) is not None:
            B = perp(Q, problem.white(np.asarray(noise[c.name], float).T))  # (n_train, r)
            nu, nu_f = float(np.sum(B**2)), float(np.sum((B.T @ F) ** 2))
        snr = nf * nf / nu if nu > 0 else math.inf
        missing = [r for r in c.requires if r not in lay.features]
        absent = [e for e in c.needs if e not in pk.free and e not in pk.fixed]
        if absent:
            testable, reason = (
                False,
                f"acts only with {' and '.join(absent)} in the model; tested once that is added",
            )
        elif missing:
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
        elif snr < snr_min:
            testable, reason = (
                False,
                (
                    f"fingerprint not resolved from the scatter of its probe runs (|F|^2 = {nf * nf:.3g}, "
                    f"{nu:.3g} of it expected from that scatter: signal/noise {snr:.2f} < {snr_min:g}); "
                    "more probe seeds or a larger die fill"
                ),
            )
        else:
            testable, reason = True, ""
        curve = response_curve(problem, theta, phi, m0, Q, c, F) if testable else None
        out.append(Fingerprint(c.name, raw, G, F, iota, testable, reason, noise=nu, curve=curve,
                               noise_along=nu_f))  # fmt: skip
    return out


def attenuation_corrected(f: Fingerprint, phi: float, low: float, high: float, upper: float) -> dict:
    """The fitted strength corrected for the noise of the fingerprint it was fitted with, and an
    interval that counts that noise (errors in variables).

    The fit regresses the data on the estimated fingerprint F = F_true + eps (whitened,
    projected), so phi comes out attenuated by E|F_true|^2 / E|F|^2 = 1 - nu / |F|^2 = 1 - 1/snr
    (nu = E|eps|^2).  The corrected value is phi / (1 - 1/snr); its relative variance from the
    fingerprint, to first order, is F^T Cov(eps) F / |F_true|^4 with |F_true|^2 = |F|^2 - nu, and
    it adds to the data's part, taken from the profile interval [low, high] (half-width / 1.96,
    scaled by the same factor).  Exact for a linear response whose fingerprint noise is known;
    beyond the first probe level the knots' own noise is not counted.  None (interval [0,
    upper]) when snr <= 1: the fingerprint is not resolved from its noise and the strength is
    undetermined.  Without fingerprint noise (nu = 0) the value and interval are the fit's."""
    nf2 = float(f.F @ f.F)
    if f.noise <= 0 or nf2 <= 0:
        return {"value": phi, "low": low, "high": high, "attenuation": 1.0}
    a = 1.0 - f.noise / nf2
    if a <= 0:
        return {"value": None, "low": 0.0, "high": upper, "attenuation": a}
    v = phi / a
    se_data = 0.5 * (high - low) / 1.959963984540054 / a
    rel = f.noise_along / (nf2 - f.noise) ** 2
    se = math.sqrt(se_data**2 + v * v * rel)
    return {"value": min(v, upper), "low": max(v - 1.959963984540054 * se, 0.0),
            "high": min(v + 1.959963984540054 * se, upper), "attenuation": a}  # fmt: skip


def response_curve(problem: Problem, theta, phi: dict, m0: np.ndarray, Q: np.ndarray, c, F: np.ndarray,
                   n: int = 128) -> tuple | None:  # fmt: skip
    """``(phi (m,), g (m,))``: ``g = F^T P_perp L^-1 (m(phi) - m0) / (|F|^2 probe)``, the expected
    score along ``F`` at strength phi in units of its value at the probe (``g(probe) = 1``), on
    ``n + 1`` even steps over ``[0, upper]`` plus the probe and the model's probe levels
    (``probe_levels``, where the DEM model's piecewise response has its knots).  None when
    ``|F| = 0``."""
    nf2 = float(F @ F)
    if nf2 <= 0:
        return None
    knots = getattr(problem.packing.model, "probe_levels", {}).get(c.name, ())
    grid = np.unique(np.concatenate([np.linspace(0.0, c.upper, n + 1), [c.probe], np.asarray(knots, float)]))
    grid = grid[(grid >= 0) & (grid <= c.upper)]
    g = np.zeros(grid.size)
    for i, v in enumerate(grid):
        if v > 0:
            raw = np.asarray(problem.packing.model.predict(theta, {**phi, c.name: float(v)}, problem.layout),
                             float) - m0  # fmt: skip
            g[i] = float(F @ perp(Q, problem.white(raw))) / (nf2 * c.probe)
    return grid, g


def strength_at(f: Fingerprint, c, s: float) -> float | None:
    """The smallest strength (candidate units) whose expected score along ``F`` is ``s`` times
    its value at the probe: on ``f.curve`` (linear between its grid points), beyond ``upper``
    by the kind's law from the curve's last point; without a curve by the law alone
    (``probe s``, or ``probe sqrt(s)`` for a variance effect).  None when no strength reaches it."""
    if s <= 0:
        return 0.0
    if f.curve is None:
        return float(c.probe * (s if c.kind == "mean" else np.sqrt(s)))
    reach = detectable_range(f, s)
    if reach is not None:
        return reach[0]
    grid, g = f.curve
    if g[-1] <= 0:
        return None
    r = s / g[-1]
    return float(grid[-1] * (r if c.kind == "mean" else np.sqrt(r)))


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
    """Set ``mde`` and ``mde_noise_aware`` (candidate units) on each testable fingerprint (None
    on untestable ones)."""
    by = {c.name: c for c in candidates}
    k = max(1, sum(f.testable for f in fps))
    need = float(norm.ppf(1.0 - alpha / k) + norm.ppf(power))

    def one(f, nf, c, kind):  # the signal at phi is nf probe g(phi)
        if nf <= 0:
            return None
        f.targets[kind] = need / (nf * c.probe)
        return strength_at(f, c, f.targets[kind])

    for f in fps:
        c = by[f.name]
        f.mde = one(f, float(np.linalg.norm(f.F)), c, "mde") if f.testable else None
        f.mde_noise_aware = one(f, f.signal_norm, c, "mde_noise_aware") if f.testable else None


def bootstrap_detectable(fps: list[Fingerprint], candidates, null, alpha: float = 0.05,
                         power: float = 0.8) -> None:
    """Set ``mde_bootstrap`` (candidate units) on each testable fingerprint: the strength at
    which the max-score term of D0 (:func:`calibration.discrepancy.decision.detect`: above the
    bootstrap ``1 - alpha/3`` quantile of ``max_k t_k*``) fires in a fraction ``power`` of the
    bootstrap draws, each draw's score plus the effect's signal in that draw's whitening,
    ``t_b + s |F_b|`` (``s = g(phi)``, :func:`strength_at`; ``phi/probe`` for a linear mean
    effect, ``(phi/probe)^2`` for a quadratic variance effect), times
    the fingerprint's signal share ``(|F|^2 - nu)/|F|^2`` where its noise is known.  The
    Gaussian :func:`minimum_detectable` takes the scores as N(0, 1) at level ``alpha/K``; with a
    covariance estimated from a few replicates the null scores are wider (a noisy whitening) and
    this MDE is larger.  D0's two omnibus terms can fire first, so this is an upper bound on the
    detection MDE; naming asks for more (rules a-d).  None where the fingerprint is noise only;
    beyond the effect's range it is still given (1000 probe steps at most)."""
    by = {c.name: c for c in candidates}
    q = float(np.quantile(null.max_score, 1.0 - alpha / 3.0)) if len(null.max_score) else math.inf
    for k, f in enumerate(fps):
        f.mde_bootstrap = None
        nf2 = float(f.F @ f.F)
        if not f.testable or null.fnorm is None or nf2 <= 0:
            continue
        gain = null.fnorm[:, k] * max(nf2 - f.noise, 0.0) / nf2
        t0 = null.scores[:, k]
        # draw b fires once s > r_b = (q - t0_b) / gain_b; the power point is an order statistic
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(gain > 0, (q - t0) / gain, np.where(t0 > q, -np.inf, np.inf))
        s = max(float(np.sort(r)[math.ceil(power * len(r)) - 1]), 0.0)
        if not s <= 1e3:
            continue
        f.targets["mde_bootstrap"] = s
        f.mde_bootstrap = strength_at(f, by[f.name], s)


def detectable_range(f: Fingerprint, s: float | None) -> tuple[float, float] | None:
    """``(low, high)``: the first and last strength within ``[0, upper]`` whose expected score
    along ``F`` reaches ``s`` probe units (``f.curve``; a response that rises and falls back is
    detectable only in between, and strengths beyond ``high`` are not "well above the MDE");
    None without a curve or when no strength in range reaches it."""
    if f.curve is None or s is None:
        return None
    grid, g = f.curve
    hit = np.flatnonzero(g >= s)
    if not hit.size:
        return None

    def cross(i, j):  # where g crosses s between grid points i (below) and j (at or above)
        return float(grid[i] + (s - g[i]) / (g[j] - g[i]) * (grid[j] - grid[i]))

    a, b = int(hit[0]), int(hit[-1])
    lo = float(grid[a]) if a == 0 else cross(a - 1, a)
    hi = float(grid[b]) if b == grid.size - 1 else cross(b + 1, b)
    return lo, hi


def segment_profile(fp: Fingerprint, segments: np.ndarray) -> dict:
    """Share of ``|F_k|^2`` in each segment (training entries)."""
    tot = max(float(fp.F @ fp.F), 1e-300)
    return {str(s): float(np.sum(fp.F[segments == s] ** 2) / tot) for s in dict.fromkeys(segments.tolist())}
