"""Clusters (granules) of bonded primary spheres packed inside an outer shape.

:func:`build_cluster` draws primaries until their volume is the target solid fraction of the
outer shape (sphere, cylinder, cube or rhombohedron), places them at random inside it and
removes the overlaps by a confined relaxation (FIRE), then bonds every pair whose surface gap is below
a tolerance (physics.md §2.3: intra-cluster pairs carry bonds, the engine's bond model acts on
them).  Each primary is tagged with a material.  Everything is reproducible from ``seed``.

The defaults follow the source study: primary diameter 50 um, cluster radius 0.4 mm (~2250
primaries at solid fraction 0.55).  For fast calibration runs build scaled-down clusters with
``outer_size = factor * DEFAULT_CLUSTER_RADIUS`` at the same primary size (primary count ~
factor^3), or scale a built cluster geometrically with :meth:`Cluster.scaled`.
Clusters of rigid multisphere primaries (dual, quad, spheroid, ...) are built by
:func:`dem.multisphere_clusters.build_multisphere_cluster`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from .outer_shapes import DEFAULT_CLUSTER_RADIUS, SHAPES, OuterShape

__all__ = [  # OuterShape, SHAPES and DEFAULT_CLUSTER_RADIUS re-exported from dem.outer_shapes
    "DEFAULT_CLUSTER_RADIUS",
    "DEFAULT_PRIMARY_RADIUS",
    "Cluster",
    "SHAPES",
    "OuterShape",
    "build_cluster",
    "find_bonds",
    "max_solid_fraction",
]

DEFAULT_PRIMARY_RADIUS = 25e-6  # [m], source study: primary diameter 50 um


def max_solid_fraction(outer: OuterShape, primary_radius: float) -> float:
    """Largest target solid fraction :func:`build_cluster` reaches for equal primaries [1].

    phi_max = 0.62 (1 - 0.33 r S / V) for a shape of surface S and volume V: the layer at the
    wall is looser than the bulk.  A conservative fit of the largest fractions that converged
    for every seed tried (sphere, cylinder, cube, rhombohedron 60 deg, r S / V = 0.19 to 0.75:
    0.59, 0.55, 0.48 observed where this gives 0.58, 0.54, 0.47).  A size distribution uses its
    mean radius (conservative: polydisperse packings are denser).
    """
    return 0.62 * (1.0 - 0.33 * primary_radius * outer.surface_area / outer.volume)


def find_bonds(positions, radii, gap_tolerance: float) -> np.ndarray:
    """(m, 2) int pairs i < j, sorted, whose surface gap |x_i - x_j| - r_i - r_j < gap_tolerance."""
    x, r = np.asarray(positions, float), np.asarray(radii, float)
    if len(r) < 2:
        return np.zeros((0, 2), int)
    pairs = cKDTree(x).query_pairs(2 * r.max() + max(gap_tolerance, 0.0), output_type="ndarray")
    pairs = np.sort(pairs.reshape(-1, 2), axis=1)
    gap = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) - r[pairs[:, 0]] - r[pairs[:, 1]]
    pairs = pairs[gap < gap_tolerance]
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))].astype(int)


def _overlap_forces(x, r, pairs, inflate):
    """Harmonic repulsion (unit stiffness) of the listed pairs at contact distance
    (r_i + r_j)(1 + inflate); returns (force (n, 3) [m], largest true overlap / smaller radius)."""
    i, j = pairs[:, 0], pairs[:, 1]
    d = x[j] - x[i]
    dist = np.maximum(np.linalg.norm(d, axis=1), 1e-12 * r.max())
    over = (r[i] + r[j]) * (1 + inflate) - dist
    hit = over > 0
    true_over = (r[i] + r[j] - dist)[hit] / np.minimum(r[i], r[j])[hit]
    push = (over[hit] / dist[hit])[:, None] * d[hit]
    f = np.zeros_like(x)
    for k in range(3):
        f[:, k] = np.bincount(j[hit], push[:, k], len(r)) - np.bincount(i[hit], push[:, k], len(r))
    return f, float(true_over.max(initial=0.0))


def _relax(outer, x, r, overlap_tolerance, max_iterations):
    """Remove overlaps by FIRE minimisation (Bitzek et al. 2006, PRL 97:170201) of harmonic
    pair and wall overlaps, radii inflated by overlap_tolerance / 2 so the minimum has a margin;
    returns (x inside the eroded shape, largest overlap / smaller radius, iterations)."""
    skin = 0.5 * r.min()
    inflate = 0.5 * overlap_tolerance
    v = np.zeros_like(x)
    dt, dt_max, alpha, n_pos = 0.1, 0.5, 0.1, 0
    ref = None
    worst = math.inf
    it = 0
    while it < max_iterations:
        it += 1
        if ref is None or np.max(np.sum((x - ref) ** 2, axis=1)) > (0.5 * skin) ** 2:
            pairs = cKDTree(x).query_pairs(2 * r.max() * (1 + inflate) + skin, output_type="ndarray")
            pairs = pairs.reshape(-1, 2)
            ref = x.copy()
        f, worst = _overlap_forces(x, r, pairs, inflate)
        f += outer.project(x, r * (1 + inflate), passes=1) - x  # harmonic walls
        wall = np.max(outer.excess(x, r))
        if worst <= 0.5 * overlap_tolerance and wall <= 0.25 * overlap_tolerance * r.min():
            break  # the final projection moves a centre by at most the wall excess
        power = np.sum(f * v)
        if power > 0:
            fn = np.linalg.norm(f)
            v = (1 - alpha) * v + alpha * np.linalg.norm(v) * f / max(fn, 1e-300)
            n_pos += 1
            if n_pos > 5:
                dt, alpha = min(1.1 * dt, dt_max), 0.99 * alpha
        else:
            v[:] = 0.0
            dt, alpha, n_pos = 0.5 * dt, 0.1, 0
        v += dt * f
        x = x + dt * v
    x = outer.project(x, r)
    pairs = cKDTree(x).query_pairs(2 * r.max(), output_type="ndarray").reshape(-1, 2)
    return x, _overlap_forces(x, r, pairs, 0.0)[1], it


@dataclass(frozen=True, eq=False)
class Cluster:
    """A built cluster (all lengths [m], centred on the outer shape's centre).

    Attributes
    ----------
    positions : (n, 3) primary centres [m].
    radii : (n,) [m].
    material : (n,) int material tag of each primary.
    bonds : (m, 2) int, i < j, the bonded pairs.
    outer : the outer shape.
    gap_tolerance : bond criterion [m].
    target_solid_fraction : requested [1].
    seed : the seed it was built from.
    """

    positions: np.ndarray
    radii: np.ndarray
    material: np.ndarray
    bonds: np.ndarray
    outer: OuterShape
    gap_tolerance: float
    target_solid_fraction: float
    seed: int | None = None
    info: dict = field(default_factory=dict)

    def report(self) -> dict:
        """Primary count, solid fraction, mean coordination 2 m / n, bond count and more."""
        x, r = self.positions, self.radii
        n = len(r)
        deg = np.bincount(self.bonds.ravel(), minlength=n)
        tags, counts = np.unique(self.material, return_counts=True)
        return {
            "shape": self.outer.kind,
            "outer_size_m": self.outer.size,
            "primary_count": n,
            "solid_fraction": float(np.sum(4.0 / 3.0 * np.pi * r**3) / self.outer.volume),
            "target_solid_fraction": self.target_solid_fraction,
            "mean_coordination": 2.0 * len(self.bonds) / n,
            "bond_count": len(self.bonds),
            "isolated_primaries": int(np.sum(deg == 0)),
            "extents_m": tuple(float(v) for v in (x + r[:, None]).max(0) - (x - r[:, None]).min(0)),
            "max_overlap_ratio": float(self.info.get("max_overlap_ratio", 0.0)),
            "material_counts": {int(t): int(c) for t, c in zip(tags, counts, strict=True)},
        }

    def scaled(self, factor: float) -> Cluster:
        """Geometrically similar copy with every length times ``factor`` (same count, fraction
        and bonds); for fewer primaries build with a smaller ``outer_size`` instead."""
        o = self.outer
        return Cluster(self.positions * factor, self.radii * factor, self.material.copy(),
                       self.bonds.copy(), OuterShape(o.kind, o.size * factor, o.aspect_ratio, o.angle),
                       self.gap_tolerance * factor, self.target_solid_fraction, self.seed,
                       dict(self.info))  # fmt: skip


def _draw_radii(rng, primary_radius, target_volume):
    """Radii [m] whose total volume is nearest to ``target_volume`` [m3]."""
    lo, hi = (float(primary_radius), float(primary_radius)) if np.isscalar(primary_radius) \
        else (float(primary_radius[0]), float(primary_radius[1]))  # fmt: skip
    if not 0 < lo <= hi:
        raise ValueError(f"primary_radius must be > 0 or (radius_min, radius_max) with 0 < min <= max, "
                         f"got {primary_radius!r}")  # fmt: skip
    mean_vol = 4.0 / 3.0 * math.pi * (lo**3 + lo * lo * hi + lo * hi * hi + hi**3) / 4.0
    guess = int(target_volume / mean_vol * 1.2) + 10
    r = rng.uniform(lo, hi, guess) if hi > lo else np.full(guess, lo)
    cum = np.cumsum(4.0 / 3.0 * math.pi * r**3)
    while cum[-1] < target_volume:
        more = rng.uniform(lo, hi, guess) if hi > lo else np.full(guess, lo)
        r = np.concatenate([r, more])
        cum = np.cumsum(4.0 / 3.0 * math.pi * r**3)
    k = int(np.searchsorted(cum, target_volume))
    n = k + 1 if k == 0 or abs(cum[k] - target_volume) < abs(cum[k - 1] - target_volume) else k
    return r[:n]


def _assign_materials(rng, n, materials, material_fractions):
    """(n,) int tags: counts by largest remainder of n * fraction, placed at random."""
    tags = np.atleast_1d(np.asarray(materials, int))
    frac = np.full(len(tags), 1.0 / len(tags)) if material_fractions is None \
        else np.asarray(material_fractions, float)  # fmt: skip
    if frac.shape != tags.shape or np.any(frac < 0) or not math.isclose(frac.sum(), 1.0, abs_tol=1e-9):
        raise ValueError(f"material_fractions must be one per material, >= 0, summing to 1; got "
                         f"{material_fractions!r} for materials {materials!r}")  # fmt: skip
    want = frac * n
    counts = np.floor(want).astype(int)
    counts[np.argsort(-(want - counts), kind="stable")[: n - counts.sum()]] += 1
    return rng.permutation(np.repeat(tags, counts))


def build_cluster(shape: str = "sphere", outer_size: float = DEFAULT_CLUSTER_RADIUS,
                  primary_radius=DEFAULT_PRIMARY_RADIUS, target_solid_fraction: float = 0.55,
                  gap_tolerance: float | None = None, materials=(0,), material_fractions=None,
                  seed: int | None = 0, aspect_ratio: float = 1.0, angle: float = math.pi / 3,
                  overlap_tolerance: float = 1e-4, max_iterations: int = 3000) -> Cluster:  # fmt: skip
    """Pack primaries into an outer shape at a target solid fraction and bond neighbours.

    Algorithm: draw radii until their total volume is nearest to ``target_solid_fraction``
    times the shape volume (so the fraction is met within one primary's volume), place the
    centres uniformly at random in the shape eroded by each radius, then relax: FIRE
    minimisation of harmonic pair overlaps and wall penetrations (a quench from a random start,
    like a jamming protocol), until no overlap exceeds ``overlap_tolerance`` times the smaller
    radius; the centres are finally projected into the eroded shape.  The result is a random
    (not crystalline) packing that fills the outer shape up to its boundary.

    Achievable range: 0 < target <= :func:`max_solid_fraction` = 0.62 (1 - 0.33 r S / V),
    e.g. 0.58 for the study's sphere (R / r = 16, 3 r / R = 0.19), 0.54 at R / r = 8, 0.52 at
    R / r = 6, 0.47 at R / r = 4 (a cube of edge L has S / V = 6 / L, like a sphere of radius
    L / 2).  Cost: ~0.4 s for the study's cluster (2250 primaries) at 0.55, 1-2 s at 0.58.
    Loose targets (below ~0.4) leave primaries without a bond (see ``isolated_primaries`` in
    :meth:`Cluster.report`).

    Parameters
    ----------
    shape : ``"sphere"``, ``"cylinder"``, ``"cube"`` or ``"rhombohedron"``.
    outer_size : radius (sphere, cylinder) or edge (cube, rhombohedron) [m].
    primary_radius : radius [m], or (radius_min, radius_max) [m] for radii uniform in between.
    target_solid_fraction : primary volume / shape volume [1].
    gap_tolerance : bond every pair with surface gap < this [m]; default 0.1 x mean radius.
    materials : int tag(s) of the primaries' materials.
    material_fractions : number fraction per tag (default equal); counts are rounded to sum n.
    seed : seed of ``numpy.random.default_rng``; the same seed gives the same cluster.
    aspect_ratio : cylinder height / diameter [1].
    angle : rhombohedron edge angle [rad].
    overlap_tolerance : largest overlap left, relative to the smaller radius of the pair.
    max_iterations : relaxation (FIRE) steps before giving up.

    Returns
    -------
    Cluster

    Raises
    ------
    ValueError naming the parameter, e.g. ``target_solid_fraction`` outside the achievable range
    (the range is in the message), or a primary that does not fit in the shape.
    """
    outer = OuterShape(shape, float(outer_size), float(aspect_ratio), float(angle))
    rng = np.random.default_rng(seed)
    r_hi = float(np.max(primary_radius))
    if r_hi >= outer.inradius:
        raise ValueError(f"primary_radius {r_hi:g} m does not fit in the {shape} (inradius "
                         f"{outer.inradius:g} m); reduce primary_radius or raise outer_size")  # fmt: skip
    r_mean = float(np.mean(primary_radius))
    phi_max = max_solid_fraction(outer, r_mean)
    label = f"{shape} of outer_size {outer_size:g} m with primary radius {r_mean:g} m"
    if not 0 < target_solid_fraction <= phi_max:
        raise ValueError(f"target_solid_fraction {target_solid_fraction!r} is outside the achievable range "
                         f"(0, {phi_max:.3f}] for a {label}")  # fmt: skip
    radii = _draw_radii(rng, primary_radius, target_solid_fraction * outer.volume)
    radii = radii[np.argsort(-radii, kind="stable")]  # largest first: easier to place
    x0 = outer.sample(rng, radii)
    x, worst, iters = _relax(outer, x0, radii, overlap_tolerance, int(max_iterations))
    if worst > overlap_tolerance:
        raise ValueError(f"target_solid_fraction {target_solid_fraction!r} could not be reached in "
                         f"{max_iterations} relaxation steps (overlap {worst:.2g} r left) for a {label}; "
                         f"the achievable range is about (0, {phi_max:.3f}]: lower target_solid_fraction "
                         "or raise max_iterations")  # fmt: skip
    gap = 0.1 * r_mean if gap_tolerance is None else float(gap_tolerance)
    material = _assign_materials(rng, len(radii), materials, material_fractions)
    return Cluster(x, radii, material, find_bonds(x, radii, gap), outer, gap, float(target_solid_fraction),
                   seed, {"max_overlap_ratio": worst, "iterations": iters})  # fmt: skip
