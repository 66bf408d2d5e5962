"""Latin hypercube designs in the unit cube and their space-filling criteria.

* :func:`latin_hypercube` - plain random LHS (McKay et al. 1979): each column is an independent
  random permutation of the ``n`` strata, each point uniform within its cell.
* :func:`maximin_distance` - the smallest pairwise Euclidean distance (larger is better).
* :func:`phi_p` - the Morris & Mitchell (1995) criterion, a smooth surrogate of maximin
  (smaller is better).
* :func:`centred_l2_discrepancy` - Hickernell's (1998) centred L2 discrepancy (smaller is better).
* :func:`optimal_latin_hypercube` - the enhanced stochastic evolutionary algorithm (ESE) of
  Jin, Chen & Sudjianto (2005), which only exchanges two entries of one column at a time and
  so keeps the LHS property exactly.
"""

from __future__ import annotations

from numbers import Integral

import numpy as np
from scipy.spatial.distance import pdist

CRITERIA = ("maximin", "cd2")
PHI_P_EXPONENT = 50  # p of phi_p used for "maximin" (Jin et al. 2005 use p = 50)


def _check_size(n, d, n_min: int = 1) -> tuple[int, int]:
    for name, value, minimum in (("n", n, n_min), ("d", d, 1)):
        if isinstance(value, bool) or not isinstance(value, Integral):
            raise TypeError(f"{name} must be an integer, got {value!r}")
        if value < minimum:
            raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(n), int(d)


def _check_design(u) -> np.ndarray:
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[0] < 2 or u.shape[1] < 1:
        raise ValueError(f"a design must have shape (n >= 2, d >= 1), got {u.shape}")
    if not np.all(np.isfinite(u)):
        raise ValueError("design contains non-finite values")
    return u


def latin_hypercube(n: int, d: int, rng=None) -> np.ndarray:
    """Plain random Latin hypercube of ``n`` points in ``[0, 1]^d``.

    Parameters
    ----------
    n, d : int
        Number of points (``>= 1``) and of dimensions (``>= 1``).
    rng : numpy.random.Generator or int or None
        Source of randomness (an int is a seed).

    Returns
    -------
    u : ndarray, shape (n, d)
        ``floor(n * u[:, k])`` is a permutation of ``0 .. n-1`` for every column ``k``.
    """
    n, d = _check_size(n, d)
    rng = np.random.default_rng(rng)
    strata = np.argsort(rng.random((n, d)), axis=0)  # independent permutation per column
    return (strata + rng.random((n, d))) / n


def maximin_distance(u) -> float:
    """Smallest pairwise Euclidean distance of the design ``u (n, d)``, ``n >= 2``."""
    return float(pdist(_check_design(u)).min())


def phi_p(u, p: float = PHI_P_EXPONENT) -> float:
    """Morris & Mitchell's ``phi_p = (sum_{i<j} d_ij^-p)^(1/p)``; tends to ``1 / maximin`` as
    ``p -> inf`` and also penalises how often the smallest distance occurs."""
    dist = pdist(_check_design(u))
    if np.any(dist == 0.0):
        return float("inf")
    dmin = dist.min()
    return float(np.sum((dmin / dist) ** p) ** (1.0 / p) / dmin)


def centred_l2_discrepancy(u) -> float:
    """Hickernell's centred L2 discrepancy ``CD2`` of ``u (n, d)`` in ``[0, 1]^d`` (eq. 5.1b of
    Hickernell 1998, Math. Comp. 67, 299-322)::

        CD2^2 = (13/12)^d - 2/n sum_i prod_k (1 + |z_ik|/2 - z_ik^2/2)
                + 1/n^2 sum_ij prod_k (1 + |z_ik|/2 + |z_jk|/2 - |u_ik - u_jk|/2),   z = u - 1/2

    Returns ``CD2`` (the square root); ``scipy.stats.qmc.discrepancy(u, method="CD")`` is ``CD2^2``.
    """
    u = _check_design(u)
    if np.any(u < 0.0) or np.any(u > 1.0):
        raise ValueError("CD2 is defined for points in the unit cube")
    n, d = u.shape
    z = np.abs(u - 0.5)
    term1 = (13.0 / 12.0) ** d
    term2 = 2.0 / n * np.sum(np.prod(1.0 + 0.5 * z - 0.5 * z**2, axis=1))
    pair = 1.0 + 0.5 * z[:, None, :] + 0.5 * z[None, :, :] - 0.5 * np.abs(u[:, None, :] - u[None, :, :])
    term3 = np.sum(np.prod(pair, axis=2)) / n**2
    return float(np.sqrt(max(term1 - term2 + term3, 0.0)))


# --- ESE internals -------------------------------------------------------------------------------
# Each criterion works on integer levels L (n, d) (column k a permutation of 0..n-1) and offers
# state(L) -> (value, cache) and exchange(L, cache, k, i, j) -> candidate values for swapping
# L[i, k] <-> L[j, k] for the arrays of rows i, j (O(n) per candidate, Jin et al. 2005, sec. 3).


class _PhiP:
    """``phi_p`` on integer levels (distances >= sqrt(d) >= 1, so d^-p never overflows)."""

    def __init__(self, p: float):
        self.p = p

    def state(self, L):
        d2 = np.sum((L[:, None, :] - L[None, :, :]) ** 2, axis=2)
        np.fill_diagonal(d2, 1.0)
        inv = d2 ** (-self.p / 2.0)
        np.fill_diagonal(inv, 0.0)
        total = 0.5 * inv.sum()  # phi_p ** p
        return total ** (1.0 / self.p), (d2, inv, total)

    def exchange(self, L, value, cache, k, i, j):
        d2, inv, total = cache
        col = L[:, k][None, :]
        xi, xj = L[i, k][:, None], L[j, k][:, None]
        delta = (xj - col) ** 2 - (xi - col) ** 2  # change of d2[i, l]; row j changes by -delta
        # Entries l = i, j are masked below; the clip keeps them finite meanwhile.
        new_i = np.maximum(d2[i] + delta, 1.0) ** (-self.p / 2.0)
        new_j = np.maximum(d2[j] - delta, 1.0) ** (-self.p / 2.0)
        change = new_i + new_j - inv[i] - inv[j]
        rows = np.arange(len(i))
        change[rows, i] = 0.0  # pair (i, j) keeps its distance
        change[rows, j] = 0.0
        return np.maximum(total + change.sum(axis=1), 0.0) ** (1.0 / self.p)


class _CD2:
    """``CD2^2`` on the centred points ``(L + 1/2) / n``."""

    def state(self, L):
        n = L.shape[0]
        u = (L + 0.5) / n
        z = np.abs(u - 0.5)
        g = 1.0 + 0.5 * z - 0.5 * z**2
        h = 1.0 + 0.5 * z[:, None, :] + 0.5 * z[None, :, :] - 0.5 * np.abs(u[:, None, :] - u[None, :, :])
        G = np.prod(g, axis=1)
        H = np.prod(h, axis=2)
        value = (13.0 / 12.0) ** L.shape[1] - 2.0 / n * G.sum() + H.sum() / n**2
        return value, (u, z, G, H)

    def exchange(self, L, value, cache, k, i, j):
        u, z, G, H = cache
        n = u.shape[0]
        ui, uj, zi, zj = u[i, k], u[j, k], z[i, k], z[j, k]
        gi, gj = 1.0 + 0.5 * zi - 0.5 * zi**2, 1.0 + 0.5 * zj - 0.5 * zj**2
        # sum_i G_i: rows i and j exchange their k-th factor (all factors >= 1, division is safe).
        dG = G[i] * (gj / gi - 1.0) + G[j] * (gi / gj - 1.0)
        col_u, col_z = u[:, k][None, :], z[:, k][None, :]

        def h(zr, ur):
            return 1.0 + 0.5 * zr[:, None] + 0.5 * col_z - 0.5 * np.abs(ur[:, None] - col_u)

        rows = np.arange(len(i))
        hi_old, hi_new = h(zi, ui), h(zj, uj)  # row i against every l, before and after
        hj_old, hj_new = h(zj, uj), h(zi, ui)
        row_i = H[i] * (hi_new / hi_old - 1.0)
        row_j = H[j] * (hj_new / hj_old - 1.0)
        for r in (row_i, row_j):  # off-diagonal l != i, j; pair (i, j) is unchanged
            r[rows, i] = 0.0
            r[rows, j] = 0.0
        # Off-diagonal terms appear twice (H symmetric); diagonal H_ii: factor 1 + |z_ik|.
        dH = 2.0 * (row_i.sum(1) + row_j.sum(1))
        dH += H[i, i] * ((1.0 + zj) / (1.0 + zi) - 1.0) + H[j, j] * ((1.0 + zi) / (1.0 + zj) - 1.0)
        return value - 2.0 / n * dG + dH / n**2


def optimal_latin_hypercube(
    n: int,
    d: int,
    seed: int = 0,
    criterion: str = "maximin",
    iterations: int = 100,
) -> np.ndarray:
    """Space-filling Latin hypercube by the ESE algorithm of Jin, Chen & Sudjianto (2005).

    Criterion: ``"maximin"`` minimises Morris & Mitchell's ``phi_p`` with ``p = 50`` (which
    maximises the smallest pairwise distance and, among designs with the same one, the number of
    pairs at it); ``"cd2"`` minimises Hickernell's centred L2 discrepancy.

    Algorithm (Jin et al. 2005, sec. 3): start from a random LHS; each inner step picks a column
    (cyclically), draws ``J`` random exchanges of two of its entries, and takes the best; it is
    accepted when ``crit_new - crit <= T * U(0, 1)``.  After ``M`` inner steps the threshold
    ``T`` adapts: in the improvement phase (the best design improved) ``T`` falls by 0.8 when
    few accepted moves improve and rises by 1/0.8 when almost none are accepted; in the
    exploration phase it rises by 1/0.7 until more than 80 % are accepted, then falls by 0.9
    until fewer than 10 % are.  ``J = min(C(n,2)/5, 50)``, ``M = min(2 C(n,2) d / J, 100)``,
    ``T0 = 0.005 crit(start)``.  Points are the cell centres ``(level + 1/2) / n``.

    Parameters
    ----------
    n, d : int
        Number of points (``>= 2``) and dimensions (``>= 1``).
    seed : int
        The result is a pure function of ``(n, d, seed, criterion, iterations)``.
    criterion : {"maximin", "cd2"}
    iterations : int
        Number of outer ESE cycles (each of ``M`` inner steps).

    Returns
    -------
    u : ndarray, shape (n, d)
        The best design met, in ``[0, 1]^d``.
    """
    n, d = _check_size(n, d, n_min=2)
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    if isinstance(iterations, bool) or not isinstance(iterations, Integral) or iterations < 1:
        raise ValueError(f"iterations must be a positive integer, got {iterations!r}")
    rng = np.random.default_rng(seed)
    crit = _PhiP(PHI_P_EXPONENT) if criterion == "maximin" else _CD2()
    L = np.argsort(rng.random((n, d)), axis=0).astype(float)
    if n == 2:
        return (L + 0.5) / n  # every 2-point LHS is the same up to a column flip
    value, cache = crit.state(L)
    best_L, best_value = L.copy(), value
    n_pairs = n * (n - 1) // 2
    J = int(max(1, min(n_pairs // 5, 50)))
    M = int(max(1, min(2 * n_pairs * d // J, 100)))
    T = 0.005 * value
    warming = True  # direction of the exploration hysteresis
    step = 0
    for _ in range(iterations):
        best_before = best_value
        n_accepted = n_improved = 0
        for _ in range(M):
            k = step % d
            step += 1
            i = rng.integers(0, n, size=J)
            j = (i + rng.integers(1, n, size=J)) % n  # j != i
            candidates = crit.exchange(L, value, cache, k, i, j)
            c = int(np.argmin(candidates))
            if candidates[c] - value <= T * rng.random():
                L[i[c], k], L[j[c], k] = L[j[c], k], L[i[c], k]
                value, cache = crit.state(L)  # exact refresh: no drift of the incremental updates
                n_accepted += 1
                if value < best_value:
                    best_L, best_value = L.copy(), value
                    n_improved += 1
        accept_ratio, improve_ratio = n_accepted / M, n_improved / M
        if best_value < best_before:  # improvement phase
            if accept_ratio > 0.1 and improve_ratio < accept_ratio:
                T *= 0.8
            elif accept_ratio <= 0.1:
                T /= 0.8
        else:  # exploration phase
            if warming and accept_ratio > 0.8:
                warming = False
            elif not warming and accept_ratio < 0.1:
                warming = True
            T = T / 0.7 if warming else T * 0.9
    return (best_L + 0.5) / n
