"""Coordination numbers (physics.md §8.1).

Pairs are given as index arrays ``i, j`` (contacts with overlap > 0 from
:class:`dem.contacts.ContactNetwork`, or bonds, or both merged by :func:`unique_pairs`; count
them separately or together as the study needs).  Wall contacts, when passed as
``wall_particle``, add one contact to their particle each.

* Z = 2 N_c / N_p (+ N_wall / N_p with walls).
* Mechanical Z_m = (2 N_c - N_1) / (N_p - N_0 - N_1) (Thornton 2000, Geotechnique 50:43-53),
  N_0, N_1 the particles with zero and one contact (rattlers left out in one pass).
* ``cluster_id`` (one id per primary sphere) drops the intra-cluster pairs; at cluster level Z
  counts the distinct clusters each cluster touches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _pairs(i, j, n_particles=None):
    i, j = np.asarray(i, dtype=np.int64).ravel(), np.asarray(j, dtype=np.int64).ravel()
    if i.shape != j.shape:
        raise ValueError(f"i and j must have the same length, got {i.size} and {j.size}")
    if n_particles is not None and i.size and (min(i.min(), j.min()) < 0
                                               or max(i.max(), j.max()) >= n_particles):
        raise ValueError(f"pair indices must lie in [0, n_particles={n_particles})")
    if np.any(i == j):
        raise ValueError("a pair must join two different particles (i != j)")
    return i, j


def unique_pairs(*pairs):
    """Union of pair lists given as ``(i, j)`` tuples, each pair once with i < j: ``(i, j)``."""
    ii = [np.minimum(*_pairs(a, b)) for a, b in pairs]
    jj = [np.maximum(*_pairs(a, b)) for a, b in pairs]
    if not ii:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    both = np.unique(np.stack([np.concatenate(ii), np.concatenate(jj)], axis=1), axis=0)
    return both[:, 0].copy(), both[:, 1].copy()


def contact_counts(n_particles, i, j, wall_particle=None, cluster_id=None) -> np.ndarray:
    """Contacts per particle ``(n_particles,)`` (pairs on both sides, plus wall contacts if given;
    pairs inside one cluster dropped if ``cluster_id`` is given)."""
    n = int(n_particles)
    if n < 1:
        raise ValueError(f"n_particles must be >= 1, got {n_particles!r}")
    i, j = _pairs(i, j, n)
    if cluster_id is not None:
        cid = np.asarray(cluster_id).ravel()
        if cid.size != n:
            raise ValueError(f"cluster_id must have n_particles={n} entries, got {cid.size}")
        keep = cid[i] != cid[j]
        i, j = i[keep], j[keep]
    c = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    if wall_particle is not None:
        w = np.asarray(wall_particle, dtype=np.int64).ravel()
        if w.size and (w.min() < 0 or w.max() >= n):
            raise ValueError(f"wall_particle must lie in [0, n_particles={n})")
        c = c + np.bincount(w, minlength=n)
    return c


def coordination_number(n_particles, i, j, wall_particle=None, cluster_id=None) -> float:
    """Z = (sum of contacts per particle) / N_p [1]; = 2 N_c / N_p without walls."""
    return float(contact_counts(n_particles, i, j, wall_particle, cluster_id).mean())


def mechanical_coordination_number(n_particles, i, j, wall_particle=None, cluster_id=None) -> float:
    """Thornton's Z_m = (sum c - N_1) / (N_p - N_0 - N_1) [1]; NaN if every particle is a rattler."""
    c = contact_counts(n_particles, i, j, wall_particle, cluster_id)
    n0, n1 = int(np.sum(c == 0)), int(np.sum(c == 1))
    den = c.size - n0 - n1
    return float((c.sum() - n1) / den) if den > 0 else float("nan")


@dataclass(frozen=True)
class ClusterCoordination:
    """``clusters`` the distinct cluster ids (sorted), ``neighbours`` the number of distinct other
    clusters each touches, ``mean`` their mean [1]."""

    clusters: np.ndarray
    neighbours: np.ndarray
    mean: float


def cluster_coordination(cluster_id, i, j) -> ClusterCoordination:
    """Cluster-level coordination: distinct neighbouring clusters per cluster, from primary pairs."""
    cid = np.asarray(cluster_id).ravel()
    i, j = _pairs(i, j, cid.size)
    clusters, inv = np.unique(cid, return_inverse=True)
    a, b = inv[i], inv[j]
    keep = a != b
    links = np.unique(np.stack([np.minimum(a, b)[keep], np.maximum(a, b)[keep]], axis=1), axis=0)
    m = clusters.size
    nbr = np.bincount(links[:, 0], minlength=m) + np.bincount(links[:, 1], minlength=m)
    return ClusterCoordination(clusters, nbr, float(nbr.mean()))
