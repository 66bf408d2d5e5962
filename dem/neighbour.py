"""Neighbour search: linked cells, a half Verlet list in CSR form, and history carry-over.

A pair (i, j), i < j, is listed when its surface gap is below the skin:
``|x_i - x_j| < r_i + r_j + skin``.  The list is rebuilt when any particle has moved more
than ``skin / 2`` since the last build, so no contact can be missed.

Layout (all int64): ``row_start (n + 1,)`` and ``pair_j (capacity,)`` hold, for each i, its
partners j > i in ascending order.  ``jt_start (n + 1,)`` and ``jt_pair (capacity,)`` list for
each particle the pair indices in which it is the j member (ascending), so forces can be gathered
without atomics and in a fixed order.  Buffers have a capacity; a build that needs more returns
the required size instead of truncating (:class:`NeighbourList` grows and rebuilds).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from .contact_laws import H_ACTIVE, N_HIST
from .jit import kernel, parallel_kernel


@kernel
def bin_particles(pos, cell_size, max_cells):
    """Counting sort of particles into cubic cells.

    Returns (lo (3,), cell edge, dims (3,), cell_start (ncell + 1,), cell_list (n,), cell_of (n,)).
    The edge is enlarged when the box would need more than ``max_cells`` cells.
    """
    n = pos.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for d in range(3):
        lo[d] = pos[0, d]
        hi[d] = pos[0, d]
    for i in range(n):
        for d in range(3):
            v = pos[i, d]
            if v < lo[d]:
                lo[d] = v
            if v > hi[d]:
                hi[d] = v
    edge = cell_size
    while True:
        total = 1
        for d in range(3):
            total *= int((hi[d] - lo[d]) / edge) + 1
        if total <= max_cells:
            break
        edge *= 1.26
    dims = np.empty(3, np.int64)
    for d in range(3):
        dims[d] = int((hi[d] - lo[d]) / edge) + 1
    ncell = dims[0] * dims[1] * dims[2]
    cell_of = np.empty(n, np.int64)
    counts = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        cx = min(int((pos[i, 0] - lo[0]) / edge), dims[0] - 1)
        cy = min(int((pos[i, 1] - lo[1]) / edge), dims[1] - 1)
        cz = min(int((pos[i, 2] - lo[2]) / edge), dims[2] - 1)
        c = (cz * dims[1] + cy) * dims[0] + cx
        cell_of[i] = c
        counts[c + 1] += 1
    for c in range(ncell):
        counts[c + 1] += counts[c]
    cell_start = counts.copy()
    fill = counts[:ncell].copy()
    cell_list = np.empty(n, np.int64)
    for i in range(n):
        c = cell_of[i]
        cell_list[fill[c]] = i
        fill[c] += 1
    return lo, edge, dims, cell_start, cell_list, cell_of


@parallel_kernel
def scan_pairs(pos, radius, skin, dims, cell_start, cell_list, cell_of, group, row_start, pair_j,
               write):  # fmt: skip
    """Count (``write=False``, into ``row_start[i + 1]``) or write (``write=True``) partners.

    Pairs with ``group[i] == group[j] >= 0`` (members of one rigid body) are never listed.
    Rows are sorted ascending in write mode.
    """
    n = pos.shape[0]
    for i in prange(n):
        c = cell_of[i]
        cx = c % dims[0]
        cy = (c // dims[0]) % dims[1]
        cz = c // (dims[0] * dims[1])
        cnt = 0
        base = row_start[i] if write else 0
        for dz in range(-1, 2):
            z = cz + dz
            if z < 0 or z >= dims[2]:
                continue
            for dy in range(-1, 2):
                y = cy + dy
                if y < 0 or y >= dims[1]:
                    continue
                for dx in range(-1, 2):
                    x = cx + dx
                    if x < 0 or x >= dims[0]:
                        continue
                    cc = (z * dims[1] + y) * dims[0] + x
                    for m in range(cell_start[cc], cell_start[cc + 1]):
                        j = cell_list[m]
                        if j <= i or (group[i] >= 0 and group[i] == group[j]):
                            continue
                        ddx = pos[i, 0] - pos[j, 0]
                        ddy = pos[i, 1] - pos[j, 1]
                        ddz = pos[i, 2] - pos[j, 2]
                        cut = radius[i] + radius[j] + skin
                        if ddx * ddx + ddy * ddy + ddz * ddz < cut * cut:
                            if write:
                                pair_j[base + cnt] = j
                            cnt += 1
        if write:
            for a in range(base + 1, base + cnt):  # insertion sort of the row
                v = pair_j[a]
                b = a - 1
                while b >= base and pair_j[b] > v:
                    pair_j[b + 1] = pair_j[b]
                    b -= 1
                pair_j[b + 1] = v
        else:
            row_start[i + 1] = cnt


@kernel
def prefix_sum(row_start):
    """In-place inclusive scan of ``row_start[1:]``; returns the total."""
    row_start[0] = 0
    for i in range(1, row_start.shape[0]):
        row_start[i] += row_start[i - 1]
    return row_start[-1]


@kernel
def transpose_pairs(row_start, pair_j, jt_start, jt_pair):
    """Fill the j-side index: pairs in which each particle is j, ascending pair index."""
    n = row_start.shape[0] - 1
    for p in range(n + 1):
        jt_start[p] = 0
    for k in range(row_start[n]):
        jt_start[pair_j[k] + 1] += 1
    for p in range(n):
        jt_start[p + 1] += jt_start[p]
    fill = jt_start[:n].copy()
    for i in range(n):
        for k in range(row_start[i], row_start[i + 1]):
            j = pair_j[k]
            jt_pair[fill[j]] = k
            fill[j] += 1


@parallel_kernel
def carry_history(old_start, old_j, old_hist, new_start, new_j, new_hist):
    """Copy the history of active contacts from the old list to the new one (merge by key)."""
    n = new_start.shape[0] - 1
    for i in prange(n):
        a = old_start[i]
        a_end = old_start[i + 1]
        for k in range(new_start[i], new_start[i + 1]):
            j = new_j[k]
            while a < a_end and old_j[a] < j:
                a += 1
            if a < a_end and old_j[a] == j and old_hist[a, H_ACTIVE] != 0.0:
                for c in range(old_hist.shape[1]):
                    new_hist[k, c] = old_hist[a, c]
            else:
                for c in range(new_hist.shape[1]):
                    new_hist[k, c] = 0.0


class NeighbourList:
    """Half Verlet list with contact history, rebuilt on demand (see module docstring)."""

    def __init__(self, n: int, skin: float, max_radius: float, capacity: int | None = None,
                 group=None):  # fmt: skip
        """``group (n,)``: rigid-body index of each particle, pairs within one group >= 0 are
        excluded (default: none excluded)."""
        if not skin > 0:
            raise ValueError(f"neighbour skin must be > 0 m, got {skin}")
        self.n = n
        self.group = np.full(n, -1, np.int64) if group is None else np.asarray(group, np.int64).copy()
        self.skin = float(skin)
        self.cell_size = 2.0 * max_radius + self.skin
        self.capacity = int(capacity or max(64, 8 * n))
        self.row_start = np.zeros(n + 1, np.int64)
        self.pair_j = np.zeros(self.capacity, np.int64)
        self.jt_start = np.zeros(n + 1, np.int64)
        self.jt_pair = np.zeros(self.capacity, np.int64)
        self.hist = np.zeros((self.capacity, N_HIST))
        self.reference = np.zeros((n, 3))
        self.builds = 0
        self.grows = 0

    @property
    def n_pairs(self) -> int:
        return int(self.row_start[-1])

    def build(self, pos: np.ndarray, radius: np.ndarray) -> None:
        """Rebuild from positions ``pos (n, 3) [m]`` keeping the history of active contacts."""
        if not np.all(np.isfinite(pos)):
            bad = int(np.flatnonzero(~np.isfinite(pos).all(axis=1))[0])
            raise FloatingPointError(f"particle {bad} has a non-finite position {pos[bad]}")
        old_start, old_j, old_hist = self.row_start.copy(), self.pair_j, self.hist
        _, _, dims, cell_start, cell_list, cell_of = bin_particles(
            pos, self.cell_size, max(1000, 4 * self.n)
        )
        row_start = np.zeros(self.n + 1, np.int64)
        scan_pairs(pos, radius, self.skin, dims, cell_start, cell_list, cell_of, self.group,
                   row_start, self.pair_j, False)  # fmt: skip
        total = prefix_sum(row_start)
        if total > self.capacity:  # overflow: grow, never truncate
            self.capacity = int(math.ceil(1.5 * total))
            self.grows += 1
        pair_j = np.zeros(self.capacity, np.int64)
        scan_pairs(pos, radius, self.skin, dims, cell_start, cell_list, cell_of, self.group,
                   row_start, pair_j, True)  # fmt: skip
        hist = np.zeros((self.capacity, N_HIST))
        carry_history(old_start, old_j, old_hist, row_start, pair_j, hist)
        if self.jt_pair.shape[0] != self.capacity:
            self.jt_pair = np.zeros(self.capacity, np.int64)
        transpose_pairs(row_start, pair_j, self.jt_start, self.jt_pair)
        self.row_start, self.pair_j, self.hist = row_start, pair_j, hist
        self.reference[:] = pos
        self.builds += 1

    def active_contacts(self):
        """(i, j, hist) of contacts with history, for checkpoints."""
        k = np.flatnonzero(self.hist[: self.n_pairs, H_ACTIVE] != 0.0)
        i = np.repeat(np.arange(self.n), np.diff(self.row_start))[k]
        return i, self.pair_j[k], self.hist[k].copy()

    def load_contacts(self, i, j, hist, pos, radius) -> None:
        """Rebuild the list and restore the history of contacts ``(i, j)`` (from a checkpoint)."""
        order = np.lexsort((j, i))
        i, j, hist = np.asarray(i)[order], np.asarray(j)[order], np.asarray(hist)[order]
        start = np.zeros(self.n + 1, np.int64)
        np.add.at(start, np.asarray(i, np.int64) + 1, 1)
        self.row_start = np.cumsum(start)
        self.pair_j = np.asarray(j, np.int64).copy()
        self.hist = np.zeros((len(i), N_HIST))
        self.hist[:, : np.shape(hist)[1]] = hist
        if self.hist.shape[0] == 0:
            self.pair_j = np.zeros(1, np.int64)
            self.hist = np.zeros((1, N_HIST))
        self.build(pos, radius)
