"""Micromechanics at the characteristic points of compaction (issue #7: the source study's
Table 2 and Fig. 10 for the mixture, Figs. 14-15 for the special-shaped particles).

The points are those F1 detects in each run (:func:`dem.analysis.compaction_stages`): the start
of compaction, the end of rearrangement, the end of breakage and the pressure peak.  The value
of a quantity at a point is that of the compaction record nearest in time at which the quantity
was recorded (force chains are taken on every ``chain_every``-th record only).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["POINTS", "QUANTITIES", "point_times", "point_values", "hardness_correlations"]

#: (key, label) of the characteristic points, in time order
POINTS = (
    ("start", "compaction start"),
    ("rearranged", "end of rearrangement"),
    ("broken", "end of breakage"),
    ("peak", "pressure peak"),
)

#: record variables tabulated at the points: (name, units, label)
QUANTITIES = (
    ("upper_punch_pressure", "Pa", "punch pressure"),
    ("upper_punch_force", "N", "punch force"),
    ("solid_fraction", "1", "solid fraction"),
    ("coordination_number", "1", "coordination number"),
    ("force_chains", "1", "force chains"),
    ("fraction_in_force_chains", "1", "fraction of particles in force chains"),
    ("strong_fabric_zz", "1", "<n_z^2> of the strong network"),
    ("intact_fraction", "1", "intact bonds / bonds at compaction start"),
)


def point_times(metrics: dict) -> np.ndarray:
    """Times of :data:`POINTS` after compaction start [s] from a run's :func:`run_metrics`
    (NaN where F1 found no boundary)."""
    return np.array(
        [
            0.0,
            metrics.get("rearrangement_end_time", math.nan),
            metrics.get("breakage_end_time", math.nan),
            metrics.get("loading_end_time", math.nan),
        ],
        float,
    )


def _nearest_finite(t, v, when) -> float:
    ok = np.isfinite(v)
    if not np.isfinite(when) or not ok.any():
        return math.nan
    k = int(np.argmin(np.abs(t[ok] - when)))
    return float(v[ok][k])


def point_values(compaction: dict, t0: float, times, bonds_at_start: dict) -> dict:
    """``{quantity: (len(times),)}`` at ``times`` after ``t0`` [s] from the compaction records
    ``compaction`` (arrays by variable name, with ``time`` [s]); ``bonds_at_start
    {pair: n}`` gives the intact fractions per species pair (``intact_fraction_<pair>``) and
    over all bonds (``intact_fraction``)."""
    t = compaction["time"] - t0
    times = np.asarray(times, float)
    out = {}
    for name, _, _ in QUANTITIES:
        if name in compaction:
            out[name] = np.array([_nearest_finite(t, compaction[name], w) for w in times])
    n0 = sum(bonds_at_start.values())
    series = {"intact_fraction": (compaction.get("intact_bonds"), n0)}
    for pair, n in bonds_at_start.items():
        series[f"intact_fraction_{pair}"] = (compaction.get(f"intact_bonds_{pair}"), n)
    for name, (v, n) in series.items():
        if v is not None and n > 0:
            out[name] = np.array([_nearest_finite(t, v / n, w) for w in times])
        else:
            out[name] = np.full(times.size, math.nan)
    return out


def hardness_correlations(hardness, values: dict, n_resamples: int = 9999, seed: int = 0,
                          strata=None) -> dict:  # fmt: skip
    """Spearman rank correlation of ``hardness (n,)`` with each ``values[name] (n,)`` over the
    runs, its two-sided permutation p-value (the pairings permuted ``n_resamples`` times; p =
    (k + 1) / (n_resamples + 1) with k the permutations at least as extreme) and the Holm
    adjustment over all the names; NaN entries left out, NaN rho below 3 pairs or with a
    constant variable.  Returns ``{name: {"rho", "p", "p_holm", "n"}}``.

    ``strata (n,)`` (labels, e.g. the particle shape): the within-stratum correlation instead.
    Both variables are ranked within each stratum and the ranks centred there (a stratum's own
    level, such as a shape's hardness, drops out), rho is the correlation of those centred
    ranks pooled over the strata, and the permutations shuffle the pairings within each stratum
    only.  Strata with fewer than 2 finite pairs are left out."""
    from scipy.stats import rankdata

    h = np.asarray(hardness, float)
    g = np.zeros(h.shape, int) if strata is None else np.unique(np.asarray(strata), return_inverse=True)[1]
    if g.shape != h.shape:
        raise ValueError(f"hardness_correlations: {g.size} strata labels for {h.size} tablets")
    rng = np.random.default_rng(seed)
    out = {}
    for name, v in values.items():
        v = np.asarray(v, float)
        if v.shape != h.shape:
            raise ValueError(f"hardness_correlations: {name!r} has {v.size} values for {h.size} tablets")
        ok = np.isfinite(h) & np.isfinite(v)
        ok &= np.bincount(g, weights=ok.astype(float), minlength=g.max() + 1)[g] >= 2
        n = int(ok.sum())
        a, b = np.zeros(n), np.zeros(n)
        groups = [np.flatnonzero(g[ok] == s) for s in np.unique(g[ok])]
        for idx in groups:
            for x, src in ((a, h), (b, v)):
                r = rankdata(src[ok][idx])
                x[idx] = r - r.mean()
        na, nb = np.linalg.norm(a), np.linalg.norm(b)
        if n < 3 or na == 0 or nb == 0:
            out[name] = {"rho": math.nan, "p": math.nan, "n": n}
            continue
        a, b = a / na, b / nb
        rho = float(a @ b)
        shuffled = np.tile(b, (n_resamples, 1))
        for idx in groups:  # permute the pairings within each stratum
            shuffled[:, idx] = rng.permuted(shuffled[:, idx], axis=1)
        k = int(np.sum(np.abs(shuffled @ a) >= abs(rho) - 1e-12))
        out[name] = {"rho": rho, "p": (k + 1) / (n_resamples + 1), "n": n}
    names = [k for k in out if np.isfinite(out[k]["p"])]
    order = sorted(names, key=lambda k: out[k]["p"])
    running = 0.0
    for rank, k in enumerate(order):
        running = max(running, min(1.0, (len(order) - rank) * out[k]["p"]))
        out[k]["p_holm"] = running
    for k in out:
        out[k].setdefault("p_holm", math.nan)
    return out
