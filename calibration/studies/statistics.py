"""Statistics of the source study's findings (issue #7), each a pure function tested on
constructed inputs (tests/studies/test_statistics.py).

* :func:`strong_fabric_zz` (F3): <n_z^2> over the *strong* contacts (normal force above the
  mean, Radjai et al. 1998) of a contact network; 1/3 for isotropic normals, 1 when all are
  parallel to z.
* :func:`time_at_broken_fraction` (F2): time at which a fraction of a set of bonds has broken,
  from a break log.
* :func:`stage_fractions` (F1): compaction-stage boundaries as fractions of the loading window.
* :func:`arch_fit` (F4): two arches between the loading points of a diametrical test, the
  sag of each side and their symmetry; :func:`crack_metrics` (F4): where the first breaks are
  (distance from the centre) and how the breaks line up along the loading diameter.
* :func:`jonckheere_terpstra` and :func:`pairwise_one_sided` (F5): ordered-alternative trend
  test and Holm-corrected one-sided Welch tests, with :func:`jt_power` and
  :func:`seeds_for_power` (how many seeds the observed trend needs); :func:`tost_equivalence`
  (F6): two one-sided
  tests of equivalence against a margin, all pairs (intersection-union).
* :func:`mean_interval`: mean and Student-t interval over replicate seeds.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import stats

__all__ = [
    "arch_fit",
    "crack_metrics",
    "holm",
    "jonckheere_terpstra",
    "jt_power",
    "mean_interval",
    "pairwise_one_sided",
    "seeds_for_power",
    "stage_fractions",
    "strong_fabric_zz",
    "time_at_broken_fraction",
    "tost_equivalence",
    "uniform_band_fraction",
]


def mean_interval(values, confidence: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high) of the finite ``values``: the Student-t interval of the mean; the
    interval is NaN with fewer than two values."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan, math.nan
    m = float(v.mean())
    if v.size < 2:
        return m, math.nan, math.nan
    h = float(stats.t.ppf(0.5 + confidence / 2, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return m, m - h, m + h


def strong_fabric_zz(positions, i, j, force, axis=(0.0, 0.0, 1.0)) -> float:
    """<(n . axis)^2> over the strong contacts (|f_n| above the mean |f_n|) of pairs ``i, j``
    with ``force (k, 3)`` on i [N] at ``positions (n, 3)`` [m]; the branch vector x_j - x_i is the
    contact normal.  NaN without contacts.  Isotropic: 1/3; all along ``axis``: 1."""
    x = np.asarray(positions, float).reshape(-1, 3)
    i, j = np.asarray(i, np.int64).ravel(), np.asarray(j, np.int64).ravel()
    if i.size == 0:
        return math.nan
    d = x[j] - x[i]
    n = d / np.linalg.norm(d, axis=1)[:, None]
    fn = np.abs(np.einsum("ka,ka->k", np.asarray(force, float).reshape(-1, 3), n))
    strong = fn > fn.mean()
    if not strong.any():
        strong = np.ones_like(fn, bool)
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    return float(np.mean((n[strong] @ u) ** 2))


def time_at_broken_fraction(
    break_times, n_bonds: int, fraction: float = 0.1, start: float = -math.inf
) -> float:
    """Time at which ``fraction`` of ``n_bonds`` bonds (intact at ``start``) have broken, from
    the break times of those bonds [s] (breaks before ``start`` are ignored); NaN when fewer
    broke (censored) or ``n_bonds`` is 0."""
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction!r}")
    t = np.sort(np.asarray(break_times, float))
    t = t[t >= start]
    need = int(math.ceil(fraction * n_bonds - 1e-9))
    if n_bonds <= 0 or need < 1 or t.size < need:
        return math.nan
    return float(t[need - 1])


def stage_fractions(start: float, rearrangement_end: float, breakage_end: float, loading_end: float) -> dict:
    """Stage boundaries as fractions of the loading window [start, loading_end]; ``ordered``
    is True when the three stages are non-empty and in order."""
    span = loading_end - start
    if not span > 0:
        return {"b1": math.nan, "b2": math.nan, "ordered": False}
    b1, b2 = (rearrangement_end - start) / span, (breakage_end - start) / span
    return {"b1": b1, "b2": b2, "ordered": bool(0 < b1 < b2 < 1)}


def arch_fit(points, weights, radius: float) -> dict:
    """Two arches between the loading points (0, +-R) of a disc loaded along its z diameter:
    ``points (k, 2)`` are (y, z) positions in the disc plane [m] (e.g. strong-contact points),
    ``weights (k,)`` (e.g. normal forces).  Each side (y > 0, y < 0) is fitted with the arch
    y = h (1 - z^2 / R^2) through both loading points (weighted least squares in h); returns
    the sags ``h_pos`` (> 0 outward) and ``h_neg`` (< 0 outward) [m], the apex curvatures
    ``curvature = 2 |h| / R^2`` per side and their mean [m-1], and ``symmetry`` =
    1 - |w_pos - w_neg| / (w_pos + w_neg) (1: equal load on both sides)."""
    p = np.asarray(points, float).reshape(-1, 2)
    w = np.asarray(weights, float).reshape(-1)
    y, z = p[:, 0], np.clip(p[:, 1] / radius, -1.0, 1.0)
    g = 1.0 - z**2
    out = {}
    load = {}
    for side, sel in (("pos", y > 0), ("neg", y < 0)):
        den = float(np.sum(w[sel] * g[sel] ** 2))
        out[f"h_{side}"] = float(np.sum(w[sel] * g[sel] * y[sel]) / den) if den > 0 else math.nan
        load[side] = float(np.sum(w[sel]))
    kp, kn = 2 * abs(out["h_pos"]) / radius**2, 2 * abs(out["h_neg"]) / radius**2
    total = load["pos"] + load["neg"]
    out.update(
        curvature_pos=kp,
        curvature_neg=kn,
        curvature=float(np.nanmean([kp, kn])) if total else math.nan,
        symmetry=1.0 - abs(load["pos"] - load["neg"]) / total if total > 0 else math.nan,
    )
    return out


def uniform_band_fraction(band: float) -> float:
    """Fraction of a unit disc's area within |y| < ``band`` (band in (0, 1]): the band
    fraction of breaks scattered uniformly over the disc."""
    b = float(band)
    return (2.0 / math.pi) * (math.asin(b) + b * math.sqrt(1.0 - b * b))


def crack_metrics(points, times, radius: float, first_fraction: float = 0.1, band: float = 0.2) -> dict:
    """Crack of a diametrical test from its break log: ``points (k, 2)`` (y, z) break positions
    in the disc plane relative to the centre [m] (loading along z), ``times (k,)`` [s].

    ``first_distance``: median distance from the centre / R of the first ``first_fraction`` of
    the breaks (at least 3); uniform over the disc it would be sqrt(1/2) = 0.71.
    ``band_fraction``: fraction of all breaks with |y| < ``band`` R (on the loading diameter);
    ``band_expected`` the same for breaks uniform over the disc (:func:`uniform_band_fraction`).
    ``alignment``: (band_fraction - expected) / (1 - expected), 0 for uniform, 1 all on the line.
    """
    p = np.asarray(points, float).reshape(-1, 2)
    t = np.asarray(times, float).reshape(-1)
    exp = uniform_band_fraction(band)
    if p.shape[0] == 0:
        return {
            "first_distance": math.nan,
            "band_fraction": math.nan,
            "band_expected": exp,
            "alignment": math.nan,
            "n_breaks": 0,
        }
    order = np.argsort(t, kind="stable")
    k = min(p.shape[0], max(3, int(math.ceil(first_fraction * p.shape[0]))))
    first = p[order[:k]]
    dist = float(np.median(np.hypot(first[:, 0], first[:, 1]))) / radius
    frac = float(np.mean(np.abs(p[:, 0]) < band * radius))
    return {
        "first_distance": dist,
        "band_fraction": frac,
        "band_expected": exp,
        "alignment": (frac - exp) / (1.0 - exp),
        "n_breaks": int(p.shape[0]),
    }


def jonckheere_terpstra(groups, n_permutations: int = 10000, seed: int = 0) -> dict:
    """Jonckheere-Terpstra test of the ordered alternative ``groups[0] > groups[1] > ...``
    (decreasing medians).  J counts the pairs (a in an earlier group, b in a later one) with
    a > b (ties 1/2); p is the one-sided permutation p-value (exact enumeration when the
    number of distinct arrangements is small, else ``n_permutations`` random ones).  Returns
    ``J``, its null mean ``J_mean``, ``z`` (normal approximation) and ``p``."""
    gs = [np.asarray(g, float)[np.isfinite(np.asarray(g, float))] for g in groups]
    sizes = [g.size for g in gs]
    if len(gs) < 2 or min(sizes) < 1:
        return {"J": math.nan, "J_mean": math.nan, "z": math.nan, "p": math.nan}
    allv = np.concatenate(gs)
    labels = np.repeat(np.arange(len(gs)), sizes)
    # J(lab) = sum over sample pairs (u, v) with lab_u < lab_v of [x_u > x_v] + [x_u == x_v] / 2
    c = (allv[:, None] > allv[None, :]) + 0.5 * (allv[:, None] == allv[None, :])

    def stat(labs):
        labs = np.atleast_2d(labs)
        return np.einsum("puv,uv->p", (labs[:, :, None] < labs[:, None, :]).astype(float), c)

    j = float(stat(labels)[0])
    n = allv.size
    mean = (n * n - sum(s * s for s in sizes)) / 4.0
    var = (n * n * (2 * n + 3) - sum(s * s * (2 * s + 3) for s in sizes)) / 72.0
    z = (j - mean) / math.sqrt(var) if var > 0 else math.nan
    n_arr = math.factorial(n) // math.prod(math.factorial(s) for s in sizes)
    if n_arr <= 20000:
        perms = np.array(list(_arrangements(sizes)))
    else:
        rng = np.random.default_rng(seed)
        perms = np.array([rng.permutation(labels) for _ in range(n_permutations)])
    null = np.concatenate([stat(perms[k : k + 2000]) for k in range(0, len(perms), 2000)])
    p = float(np.mean(null >= j - 1e-9))
    return {"J": j, "J_mean": mean, "z": z, "p": p}


def jt_power(groups, n_per_group: int, alpha: float = 0.05, n_sim: int = 2000, seed: int = 0) -> float:
    """Power of the one-sided Jonckheere-Terpstra test (its normal approximation) at
    ``n_per_group`` tablets per group, if the groups were normal with their sample means and
    the pooled within-group standard deviation of ``groups`` (a planning figure for how many
    seeds a trend of this size needs; it takes the observed means as the truth)."""
    gs = [np.asarray(g, float)[np.isfinite(np.asarray(g, float))] for g in groups]
    if len(gs) < 2 or min(g.size for g in gs) < 2 or n_per_group < 1:
        return math.nan
    means = np.array([g.mean() for g in gs])
    sd = math.sqrt(sum(((g - g.mean()) ** 2).sum() for g in gs) / sum(g.size - 1 for g in gs))
    k, n = len(gs), int(n_per_group)
    x = np.random.default_rng(seed).normal(means[None, :, None], sd if sd > 0 else 1e-300, (n_sim, k, n))
    j = sum((x[:, a, :, None] > x[:, b, None, :]).sum((1, 2)) for a in range(k) for b in range(a + 1, k))
    big = n * k
    mean = (big * big - k * n * n) / 4.0
    var = (big * big * (2 * big + 3) - k * n * n * (2 * n + 3)) / 72.0
    z = (j - mean) / math.sqrt(var)
    return float(np.mean(stats.norm.sf(z) < alpha))


def seeds_for_power(groups, target: float = 0.8, alpha: float = 0.05, n_max: int = 60,
                    seed: int = 0) -> int | None:  # fmt: skip
    """The fewest tablets per group at which :func:`jt_power` reaches ``target`` (bisection:
    the power grows with n), or None when even ``n_max`` does not (the observed means barely
    follow the order, or oppose it)."""
    if not jt_power(groups, n_max, alpha, seed=seed) >= target:
        return None
    lo, hi = 1, n_max  # power(lo) < target <= power(hi)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if jt_power(groups, mid, alpha, seed=seed) >= target else (mid, hi)
    return hi


def _arrangements(sizes):
    """All distinct label sequences with ``sizes[g]`` copies of label g."""
    n = sum(sizes)

    def rec(pos_left, g):
        if g == len(sizes) - 1:
            yield {g: tuple(pos_left)}
            return
        for chosen in itertools.combinations(pos_left, sizes[g]):
            rest = [p for p in pos_left if p not in chosen]
            for tail in rec(rest, g + 1):
                yield {g: chosen, **tail}

    for assign in rec(list(range(n)), 0):
        lab = np.empty(n, np.int64)
        for g, pos in assign.items():
            lab[list(pos)] = g
        yield lab


def holm(p_values) -> np.ndarray:
    """Holm-Bonferroni adjusted p-values (same order)."""
    p = np.asarray(p_values, float)
    m = p.size
    order = np.argsort(p)
    adj = np.empty(m)
    running = 0.0
    for rank, k in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[k]))
        adj[k] = running
    return adj


def _welch(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1)) if se > 0 else math.inf
    return float(a.mean() - b.mean()), se, df


def pairwise_one_sided(groups, names) -> list[dict]:
    """One-sided Welch tests of ``groups[k] > groups[k+1]`` for each neighbouring pair, Holm
    adjusted; each row: ``pair``, ``difference``, ``p``, ``p_holm``."""
    rows = []
    for k in range(len(groups) - 1):
        a, b = np.asarray(groups[k], float), np.asarray(groups[k + 1], float)
        if a.size < 2 or b.size < 2:
            rows.append({"pair": f"{names[k]} > {names[k + 1]}", "difference": math.nan, "p": math.nan})
            continue
        d, se, df = _welch(a, b)
        p = (0.0 if d > 0 else 1.0) if se == 0 else float(stats.t.sf(d / se, df))
        rows.append({"pair": f"{names[k]} > {names[k + 1]}", "difference": d, "p": p})
    ps = np.array([r["p"] for r in rows])
    ok = np.isfinite(ps)
    adj = np.full(ps.size, math.nan)
    if ok.any():
        adj[ok] = holm(ps[ok])
    for r, q in zip(rows, adj, strict=True):
        r["p_holm"] = float(q)
    return rows


def tost_equivalence(groups, names, margin_fraction: float, alpha: float = 0.05) -> dict:
    """Two one-sided Welch tests (TOST) of equivalence for every pair of groups, the margin
    +-``margin_fraction`` x the pooled mean of all groups.  Equivalence of all groups
    (intersection-union: every pair must pass, no multiplicity correction) when the largest
    pair p-value is below ``alpha``.  Returns ``margin``, ``pooled_mean``, ``p`` (largest pair
    p), ``equivalent``, ``max_abs_difference``, ``too_few`` (the names of groups with fewer
    than two finite values: their pairs cannot be tested, so ``p`` is NaN and equivalence cannot
    be shown) and per-pair rows (difference, its (1 - 2 alpha) interval, p)."""
    gs = [np.asarray(g, float)[np.isfinite(np.asarray(g, float))] for g in groups]
    pooled = float(np.mean(np.concatenate(gs))) if any(g.size for g in gs) else math.nan
    margin = abs(margin_fraction * pooled)
    rows = []
    for a, b in itertools.combinations(range(len(gs)), 2):
        if gs[a].size < 2 or gs[b].size < 2:
            rows.append(
                {
                    "pair": f"{names[a]} - {names[b]}",
                    "difference": math.nan,
                    "low": math.nan,
                    "high": math.nan,
                    "p": math.nan,
                }
            )
            continue
        d, se, df = _welch(gs[a], gs[b])
        if se == 0:
            p = 0.0 if abs(d) < margin else 1.0
            lo = hi = d
        else:
            p = max(float(stats.t.sf((d + margin) / se, df)), float(stats.t.cdf((d - margin) / se, df)))
            h = float(stats.t.ppf(1 - alpha, df)) * se
            lo, hi = d - h, d + h
        rows.append({"pair": f"{names[a]} - {names[b]}", "difference": d, "low": lo, "high": hi, "p": p})
    ps = [r["p"] for r in rows]
    p = max(ps) if rows and all(np.isfinite(ps)) else math.nan
    return {
        "margin": margin,
        "pooled_mean": pooled,
        "p": p,
        "equivalent": bool(np.isfinite(p) and p < alpha),
        "max_abs_difference": max(
            (abs(r["difference"]) for r in rows if np.isfinite(r["difference"])), default=math.nan
        ),
        "too_few": [n for n, g in zip(names, gs, strict=True) if g.size < 2],
        "pairs": rows,
    }
