"""Force chains after Peters et al. (2005, Phys. Rev. E 72:041307) and the strong contact network
of Radjai et al. (1998, Phys. Rev. Lett. 80:61) (physics.md §8.3).

Peters' criterion on compression-positive particle stresses (:mod:`.particle_stress`):

* a particle is *highly stressed* when its most compressive principal stress sigma_1 is positive
  and at least the mean of sigma_1 over all particles (Peters: "exceeds"; >= so that a uniformly
  loaded column, whose particles all equal the mean, counts; a relative tolerance of 1e-9 absorbs
  round-off);
* a *link* joins two contacting highly stressed particles p, q whose unit branch vector b is
  aligned with both principal directions, |b . e_1^p| >= cos(alpha) and |b . e_1^q| >= cos(alpha);
* a *chain* is a set of >= 3 particles joined by links.  The traversal of §8.3 (from every
  unassigned particle, both directions, branching allowed, each particle in one chain) gives the
  connected components of the link graph, which is how they are found here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.distance import pdist, squareform

from ._checks import in_range
from .particle_stress import most_compressive


@dataclass(frozen=True)
class ForceChains:
    """Chains as index arrays ordered along their end-to-end direction; per chain ``lengths``
    (particles), ``geometric_lengths`` [m] (largest centre-to-centre distance of its members) and
    ``orientations`` [rad] (angle of that end-to-end vector to the compaction axis, in [0, pi/2]);
    the ``highly_stressed`` mask (n,) and the ``fraction_in_chains`` of all particles [1]."""

    chains: list
    lengths: np.ndarray
    geometric_lengths: np.ndarray
    orientations: np.ndarray
    highly_stressed: np.ndarray
    fraction_in_chains: float

    @property
    def count(self) -> int:
        return len(self.chains)

    @property
    def mean_length(self) -> float:
        """Mean number of particles per chain (NaN without chains)."""
        return float(self.lengths.mean()) if self.count else float("nan")

    @property
    def mean_geometric_length(self) -> float:
        """Mean end-to-end length [m] (NaN without chains)."""
        return float(self.geometric_lengths.mean()) if self.count else float("nan")


def highly_stressed(sigma_1, threshold=None) -> np.ndarray:
    """Mask of sigma_1 > 0 and sigma_1 >= threshold (default the mean of sigma_1) [Pa]."""
    s = np.asarray(sigma_1, dtype=float)
    t = float(s.mean()) if threshold is None else float(threshold)
    return (s > 0) & (s >= t - 1e-9 * abs(t))


def _extent(x):
    """Indices (a, b) of the two points of ``x (k, 3)`` farthest apart."""
    idx = np.arange(x.shape[0])
    if x.shape[0] > 40:
        try:
            idx = ConvexHull(x).vertices
        except (QhullError, ValueError):
            pass
    d = squareform(pdist(x[idx]))
    a, b = np.unravel_index(np.argmax(d), d.shape)
    return idx[a], idx[b]


def find_force_chains(positions, stress, i, j, alpha=np.pi / 4, threshold=None, min_particles=3,
                      axis=(0.0, 0.0, 1.0)) -> ForceChains:  # fmt: skip
    """Peters force chains (module docstring) of particles at ``positions (n, 3)`` [m] with
    compression-positive ``stress (n, 3, 3)`` [Pa], contacting pairs ``i, j`` (contacts and/or
    bonds), alignment angle ``alpha`` in (0, pi/2] [rad], ``threshold`` on sigma_1 [Pa] (default
    its mean), ``axis`` the compaction direction."""
    x = np.asarray(positions, dtype=float).reshape(-1, 3)
    n = x.shape[0]
    cos_a = np.cos(float(in_range("alpha", alpha, 0.0, np.pi / 2, low_open=True)))
    if int(min_particles) != min_particles or min_particles < 2:
        raise ValueError(f"min_particles must be an integer >= 2, got {min_particles!r}")
    i, j = np.asarray(i, dtype=np.int64).ravel(), np.asarray(j, dtype=np.int64).ravel()
    s1, e1 = most_compressive(np.asarray(stress, dtype=float).reshape(n, 3, 3))
    hot = highly_stressed(s1, threshold)
    keep = hot[i] & hot[j] & (i != j)
    i, j = i[keep], j[keep]
    b = x[j] - x[i]
    b /= np.linalg.norm(b, axis=1)[:, None]
    tol = 1e-12
    aligned = (np.abs(np.einsum("ka,ka->k", b, e1[i])) >= cos_a - tol) & (
        np.abs(np.einsum("ka,ka->k", b, e1[j])) >= cos_a - tol)  # fmt: skip
    i, j = i[aligned], j[aligned]
    graph = coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    label = np.where(hot, label, -1)
    ids, size = np.unique(label[label >= 0], return_counts=True)
    u = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    chains, lengths, geo, ang = [], [], [], []
    for lab in ids[size >= min_particles]:
        members = np.flatnonzero(label == lab)
        a, c = _extent(x[members])
        v = x[members[c]] - x[members[a]]
        chains.append(members[np.argsort((x[members] - x[members[a]]) @ v, kind="stable")])
        lengths.append(members.size)
        geo.append(float(np.linalg.norm(v)))
        ang.append(float(np.arccos(min(abs(v @ u) / max(np.linalg.norm(v), 1e-300), 1.0))))
    frac = float(sum(lengths)) / n if n else 0.0
    return ForceChains(chains, np.array(lengths, dtype=np.int64), np.array(geo), np.array(ang), hot, frac)


@dataclass(frozen=True)
class StrongNetwork:
    """Radjai strong network: ``strong`` mask of the contacts with |f_n| > mean |f_n|, their
    ``fraction`` of all contacts and the ``load_fraction`` sum |f_n| (strong) / sum |f_n| [1];
    ``normal_force (k,)`` [N] compression-positive."""

    strong: np.ndarray
    fraction: float
    load_fraction: float
    normal_force: np.ndarray


def strong_network(positions, i, j, force) -> StrongNetwork:
    """Strong contacts of pairs ``i, j`` with ``force (k, 3)`` on i [N]: f_n = f . (x_i - x_j)/|..|."""
    x = np.asarray(positions, dtype=float).reshape(-1, 3)
    i, j = np.asarray(i, dtype=np.int64).ravel(), np.asarray(j, dtype=np.int64).ravel()
    f = np.asarray(force, dtype=float).reshape(-1, 3)
    if not (i.size == j.size == f.shape[0]):
        raise ValueError("i, j and force must have the same length")
    if i.size == 0:
        return StrongNetwork(np.zeros(0, bool), float("nan"), float("nan"), np.zeros(0))
    d = x[i] - x[j]
    fn = np.einsum("ka,ka->k", f, d) / np.linalg.norm(d, axis=1)
    mag = np.abs(fn)
    strong = mag > mag.mean()
    total = mag.sum()
    return StrongNetwork(strong, float(strong.mean()), float(mag[strong].sum() / total) if total > 0
                         else float("nan"), fn)  # fmt: skip
