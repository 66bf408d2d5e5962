"""Die filling: particles or bonded clusters placed at random, without overlap, above the
lower punch, ready to settle under gravity (``dem.press.stages.settle``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..generators import random_in_cylinder
from .tooling import Tooling


@dataclass
class Fill:
    """Primaries in the die (SI): ``positions (n, 3)`` [m], ``radii (n,)`` [m], ``species (n,)``,
    ``cluster (n,)`` (cluster index; each plain particle is its own cluster), ``bonds (m, 2)``
    intra-cluster bonded pairs (i < j)."""

    positions: np.ndarray
    radii: np.ndarray
    species: np.ndarray
    cluster: np.ndarray
    bonds: np.ndarray

    @property
    def n(self) -> int:
        return int(self.radii.shape[0])


def fill_with_spheres(rng, tooling: Tooling, count: int, radius_min: float, radius_max: float,
                      fill_height: float, species=0, max_attempts: int = 400) -> Fill:  # fmt: skip
    """``count`` spheres with radii uniform in [radius_min, radius_max] [m] at random in the die
    between the lower punch rim (z = 0) and ``fill_height`` [m]; ``species`` an int or (count,)."""
    pos, rad = random_in_cylinder(rng, count, radius_min, radius_max, tooling.radius, 0.0,
                                  float(fill_height), max_attempts=max_attempts)  # fmt: skip
    sp = np.broadcast_to(np.asarray(species, np.int64), (count,)).copy()
    return Fill(pos, rad, sp, np.arange(count, dtype=np.int64), np.zeros((0, 2), np.int64))


def fill_with_clusters(rng, tooling: Tooling, clusters, fill_height: float, species_of_tag=None,
                       max_attempts: int = 400) -> Fill:  # fmt: skip
    """Bonded clusters (``dem.clusters.Cluster``, any mix) at random positions and random
    orientations (uniform on SO(3)) inside the die between z = 0 and ``fill_height`` [m],
    their bounding spheres not overlapping.  ``species_of_tag`` maps each cluster's material
    tags to species indices (default: the tag itself)."""
    clusters = list(clusters)
    if not clusters:
        raise ValueError("fill_with_clusters needs at least one cluster")
    bound = np.array([float(np.max(np.linalg.norm(c.positions, axis=1) + c.radii)) for c in clusters])
    centres = place_spheres(rng, bound, tooling.radius, 0.0, float(fill_height), max_attempts)
    pos, radii, species, cluster, bonds = [], [], [], [], []
    offset = 0
    for c_idx, c in enumerate(clusters):
        rot = Rotation.random(random_state=rng).as_matrix()
        pos.append(c.positions @ rot.T + centres[c_idx])
        radii.append(c.radii)
        tags = c.material if species_of_tag is None else [species_of_tag[int(t)] for t in c.material]
        species.append(np.asarray(tags, np.int64))
        cluster.append(np.full(len(c.radii), c_idx, np.int64))
        bonds.append(np.asarray(c.bonds, np.int64).reshape(-1, 2) + offset)
        offset += len(c.radii)
    return Fill(np.concatenate(pos), np.concatenate(radii), np.concatenate(species),
                np.concatenate(cluster), np.concatenate(bonds))  # fmt: skip


def place_spheres(rng, radii, cylinder_radius: float, z_min: float, z_max: float,
                  max_attempts: int = 400) -> np.ndarray:  # fmt: skip
    """Random sequential placement of spheres of the given ``radii`` [m] (largest first) inside
    a cylinder about the z axis between ``z_min`` and ``z_max`` [m]; returns the centres
    (n, 3) [m] in the order of ``radii``.  Raises ValueError naming the count placed."""
    radii = np.asarray(radii, float)
    order = np.argsort(-radii, kind="stable")
    centres = np.zeros((len(radii), 3))
    done: list[int] = []
    for n, i in enumerate(order):
        r = radii[i]
        rr, lo, hi = cylinder_radius - r, z_min + r, z_max - r
        if rr < 0 or hi < lo:
            raise ValueError(f"an object of bounding radius {r:g} m does not fit in the die (radius "
                             f"{cylinder_radius:g} m, fill height {z_max - z_min:g} m)")  # fmt: skip
        for _ in range(max_attempts):
            rho, phi = rr * np.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * np.pi)
            p = np.array([rho * np.cos(phi), rho * np.sin(phi), rng.uniform(lo, hi)])
            if not done or np.all(np.linalg.norm(centres[done] - p, axis=1) >= radii[done] + r):
                centres[i] = p
                done.append(i)
                break
        else:
            raise ValueError(f"placed only {n} of {len(radii)} objects without overlap after "
                             f"{max_attempts} attempts for the next; raise fill_height (now "
                             f"{z_max - z_min:g} m) or place fewer")  # fmt: skip
    return centres
