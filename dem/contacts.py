"""The contact network of a run at its current step, for analyses (plain numpy, no kernels).

:func:`contact_network` reads the forces the last force evaluation left in the contact history
(pair rows: force on j; wall rows: force on the particle) and in the bonds' output rows, so it
costs nothing in the force loop.  Conventions (physics.md §0): ``force`` is the force **on
particle i** [N] (compression pushes i away from j, so ``force . (x_i - x_j) > 0`` for a
repulsive contact); ``point`` is the contact point [m] on the line of centres, at distance
``r_i - delta / 2`` from i (bonds: the bond centre, dividing the centre distance in the ratio
r_i : r_j).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bonds import O_FORCE_I
from .contact_laws import H_OUT
from .wall_contact import wall_gap


@dataclass
class ContactNetwork:
    """Pair contacts, bonds and wall contacts (SI units).

    Pairs ``(k,)``: ``i, j`` (i < j), ``force (k, 3)`` on i [N], ``point (k, 3)`` [m],
    ``overlap (k,)`` [m] (>= 0).  Bonds ``(b,)``: ``bond_i, bond_j``, ``bond_force (b, 3)`` on i
    [N], ``bond_point (b, 3)`` [m] (intact bonds only).  Wall contacts ``(w,)``:
    ``wall_particle``, ``wall_index``, ``wall_force (w, 3)`` on the particle [N],
    ``wall_point (w, 3)`` [m].
    """

    i: np.ndarray
    j: np.ndarray
    force: np.ndarray
    point: np.ndarray
    overlap: np.ndarray
    bond_i: np.ndarray
    bond_j: np.ndarray
    bond_force: np.ndarray
    bond_point: np.ndarray
    wall_particle: np.ndarray
    wall_index: np.ndarray
    wall_force: np.ndarray
    wall_point: np.ndarray

    @property
    def n_contacts(self) -> int:
        return int(self.i.shape[0])


def contact_network(sim) -> ContactNetwork:
    """Contacts with positive overlap, intact bonds and wall contacts of ``sim`` now."""
    pos, rad, nl = sim.positions, sim.radii, sim.nl
    npair = nl.n_pairs
    i_all = np.repeat(np.arange(sim.n), np.diff(nl.row_start))
    j_all = nl.pair_j[:npair]
    d = pos[i_all] - pos[j_all]
    dist = np.sqrt((d * d).sum(1))
    overlap = rad[i_all] + rad[j_all] - dist
    k = np.flatnonzero(overlap > 0)
    i, j = i_all[k], j_all[k]
    n_hat = d[k] / dist[k, None]
    point = pos[i] - (rad[i] - 0.5 * overlap[k])[:, None] * n_hat
    force = -nl.hist[k, H_OUT:H_OUT + 3]

    b = sim.bonds
    live = np.flatnonzero(b.intact != 0)
    bi, bj = b.i[live].astype(np.int64), b.j[live].astype(np.int64)  # (stored as int32)
    bpoint = (pos[bi] * rad[bj, None] + pos[bj] * rad[bi, None]) / (rad[bi] + rad[bj])[:, None]
    bforce = b.out[live, O_FORCE_I:O_FORCE_I + 3].copy()

    nw = len(sim.walls)
    rows = np.flatnonzero(sim.wall_flag[: sim.n * nw] != 0) if nw else np.zeros(0, np.int64)
    wp, wi = rows // max(nw, 1), rows % max(nw, 1)
    wforce = sim.wall_hist[rows, H_OUT:H_OUT + 3].copy()
    wpoint = np.zeros((rows.shape[0], 3))
    pk = sim._packed
    for m, (p, w) in enumerate(zip(wp.tolist(), wi.tolist(), strict=True)):
        x, y, z = pos[p]
        dist, nx, ny, nz, _ = wall_gap(pk.kind, pk.origin, pk.geom, w, x, y, z, rad[p])
        wpoint[m] = pos[p] - 0.5 * (rad[p] + dist) * np.array([nx, ny, nz])  # l = r - delta / 2
    return ContactNetwork(i, j, force, point, overlap[k], bi, bj, bforce, bpoint, wp, wi, wforce,
                          wpoint)  # fmt: skip


__all__ = ["ContactNetwork", "contact_network"]
