"""Bonded-cluster generator blocks of a run config (see :mod:`dem.config`).

A ``{generator: clusters, ...}`` particle block builds clusters of primaries with
:func:`dem.clusters.build_cluster`, places copies of the block's cluster recipe at a list of
centres or on a regular lattice, and bonds the primaries *within* each cluster (pairs of
different clusters are never bonded; they meet through the contact law only).  The bonds'
parameters come from the block's ``bonds`` mapping; :class:`BondSpec` holds them per bond until
:func:`dem.config.build_simulation` makes the engine's :class:`~dem.bond_model.Bonds`.

Block keys (lengths need units)
-------------------------------
=======================  =================================================  ===============
key                      meaning, range                                     default
=======================  =================================================  ===============
species                  name, or ``{name: number fraction}`` (tags of      the only species
                         the primaries, placed at random)
shape                    sphere | cylinder | cube | rhombohedron            sphere
outer_size               length > 0: radius (sphere, cylinder) or edge      required
aspect_ratio             cylinder only: height / diameter, > 0              1
angle                    rhombohedron only: edge angle in (0, 120 deg)      60 deg
primary_radius           length > 0 (or primary_radius_min + _max,          required
                         radii uniform in between)
target_solid_fraction    in (0, phi_max], phi_max of                        required
                         :func:`dem.clusters.max_solid_fraction`
gap_tolerance            bond pairs with surface gap below it, length in    0.1 x mean
                         [0, mean primary radius]                           primary radius
seed                     int >= 0; cluster k is built with seed + k         drawn from the
                                                                            run's seed
centers                  list of [x, y, z] lengths, one cluster each        one of the three
lattice                  ``{count: [nx, ny, nz], spacing: length or 3,      one of the three
                         origin: [x, y, z] (default 0)}``: centres at
                         origin + (i sx, j sy, k sz)
random                   ``{count, cylinder_radius, z_min, z_max,          one of the three
                         center: [x, y], overlap_check}``: clusters at
                         random in random orientations (die filling),
                         reproducible from ``seed``; ``overlap_check``
                         ``bounding_sphere`` (default: bounding spheres
                         apart and inside) or ``primaries`` (no primary
                         overlaps another cluster's or leaves the
                         cylinder: elongated and flat clusters pack
                         closer)
bonds                    mapping (below)                                    required
=======================  =================================================  ===============

``bonds``: ``normal_stiffness``, ``shear_stiffness`` S_n, S_t (stiffness per unit area > 0,
e.g. ``2.42e9 N/m3``, required), ``critical_normal_stress``, ``critical_shear_stress``
sigma_c, tau_c (pressure > 0, required; the *mean* when scattered), ``radius_multiplier``
lambda in (0, 1] (R_B = lambda min(r_i, r_j), default 1), ``damping_ratio`` beta_b in [0, 1]
(default 0), ``weibull_modulus`` m >= 1 (optional: per-bond sigma_c and tau_c drawn
independently, as Potyondy & Cundall 2004 scatter them, from Weibull laws of that modulus and
those means, :func:`dem.bond_strength.weibull_strengths`; below m = 1 the law is wider than an
exponential and is refused).  Cluster k's strengths are drawn from ``default_rng([seed, k])``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bond_model import Bonds, make_bonds
from .bond_strength import weibull_strengths
from .clusters import SHAPES, OuterShape, build_cluster, max_solid_fraction
from .config_fields import INF, _Block
from .units import ConfigError, parse_quantity

CLUSTER_KEYS = (
    "species", "shape", "outer_size", "aspect_ratio", "angle", "primary_radius",
    "primary_radius_min", "primary_radius_max", "target_solid_fraction", "gap_tolerance", "seed",
    "centers", "lattice", "random", "bonds",
)  # fmt: skip
BOND_KEYS = (
    "normal_stiffness", "shear_stiffness", "critical_normal_stress", "critical_shear_stress",
    "radius_multiplier", "damping_ratio", "weibull_modulus",
)  # fmt: skip
LATTICE_KEYS = ("count", "spacing", "origin")
RANDOM_KEYS = ("count", "cylinder_radius", "z_min", "z_max", "center", "overlap_check")
_POS = (0.0, INF, False, False)


@dataclass
class BondSpec:
    """Per-bond parameters of a config's clusters, before the engine's :class:`Bonds` exist.

    ``i, j (m,) int64`` global particle indices (i < j); ``normal_stiffness, shear_stiffness
    (m,)`` [N m-3]; ``sigma_c, tau_c (m,)`` [Pa]; ``radius_multiplier, damping_ratio (m,)`` [1];
    ``cluster (n,) int64`` cluster index of every particle, -1 outside clusters.
    """

    i: np.ndarray
    j: np.ndarray
    normal_stiffness: np.ndarray
    shear_stiffness: np.ndarray
    sigma_c: np.ndarray
    tau_c: np.ndarray
    radius_multiplier: np.ndarray
    damping_ratio: np.ndarray
    cluster: np.ndarray

    @property
    def n_bonds(self) -> int:
        return int(len(self.i))

    @property
    def n_clusters(self) -> int:
        return int(self.cluster.max()) + 1 if len(self.cluster) else 0

    def make(self, radii) -> Bonds:
        """Fresh, stress-free engine bonds for particles of radii ``radii (n,)`` [m]."""
        return make_bonds(self.i, self.j, radii, self.normal_stiffness, self.shear_stiffness,
                          self.sigma_c, self.tau_c, self.radius_multiplier, self.damping_ratio)  # fmt: skip


def merge_bond_specs(parts, n: int) -> BondSpec | None:
    """One :class:`BondSpec` for ``n`` particles from ``(first particle index, spec of a block)``
    pairs (block-local indices and cluster numbers); ``None`` without clusters."""
    if not parts:
        return None
    cluster = np.full(n, -1, np.int64)
    cols = {k: [] for k in ("i", "j", "normal_stiffness", "shear_stiffness", "sigma_c", "tau_c",
                            "radius_multiplier", "damping_ratio")}  # fmt: skip
    n_clusters = 0
    for start, spec in parts:
        local = spec.cluster >= 0
        cluster[start: start + len(spec.cluster)][local] = spec.cluster[local] + n_clusters
        n_clusters += spec.n_clusters
        for k, v in cols.items():
            v.append(getattr(spec, k) + (start if k in ("i", "j") else 0))
    return BondSpec(**{k: np.concatenate(v) for k, v in cols.items()}, cluster=cluster)


def _bond_params(blk: _Block) -> dict:
    b = _Block(blk.raw("bonds", what=": a mapping of bond parameters"), blk.sub("bonds"), BOND_KEYS)
    return dict(
        normal_stiffness=b.quantity("normal_stiffness", "stiffness_per_area", rng=_POS, unit="N m-3"),
        shear_stiffness=b.quantity("shear_stiffness", "stiffness_per_area", rng=_POS, unit="N m-3"),
        sigma_c=b.quantity("critical_normal_stress", "pressure", rng=_POS, unit="Pa"),
        tau_c=b.quantity("critical_shear_stress", "pressure", rng=_POS, unit="Pa"),
        radius_multiplier=b.number("radius_multiplier", 1.0, rng=(0.0, 1.0, False, True)),
        damping_ratio=b.number("damping_ratio", 0.0, rng=(0.0, 1.0, True, True)),
        weibull_modulus=b.number("weibull_modulus", None, rng=(1.0, INF, True, False)),
    )


def _point(value, path):
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ConfigError(f"field '{path}' must be a list of 3 lengths such as [0 mm, 0 mm, "
                          f"0.2 mm], got {value!r}", path)  # fmt: skip
    return np.array([parse_quantity(v, "length", f"{path}[{k}]") for k, v in enumerate(value)])


def _random_placement(blk: _Block):
    """``random: {count, cylinder_radius, z_min, z_max, center}``: (count, cylinder radius [m],
    z range [m], axis (x, y) [m])."""
    rb = _Block(blk.raw("random"), blk.sub("random"), RANDOM_KEYS)
    count = rb.integer("count", lo=1)
    radius = rb.quantity("cylinder_radius", "length", rng=_POS, unit="m")
    z_min = rb.quantity("z_min", "length", unit="m")
    z_max = rb.quantity("z_max", "length", rng=(z_min, INF, False, False), unit="m")
    center = rb.vector("center", "length", n=2, default=(0.0, 0.0))
    check = rb.choice("overlap_check", ("bounding_sphere", "primaries"), default="bounding_sphere")
    return count, radius, (z_min, z_max), np.array([center[0], center[1], 0.0]), rb, check


def _place_random(clusters, placement, seed, blk):
    """Random non-overlapping centres (bounding spheres) and random orientations (uniform on
    SO(3)) of built clusters in the placement cylinder; returns the turned primary offsets and
    centres."""
    from scipy.spatial.transform import Rotation

    from .press.filling import place_spheres

    count, radius, (z_min, z_max), axis, rb, check = placement
    turned = [c.positions @ Rotation.random(random_state=np.random.default_rng([seed, k, 1])).as_matrix().T
              for k, c in enumerate(clusters)]  # fmt: skip
    try:
        if check == "primaries":
            centres = place_clusters(np.random.default_rng([seed, count, 2]), turned,
                                     [c.radii for c in clusters], radius, z_min, z_max) + axis  # fmt: skip
        else:
            bound = np.array([float(np.max(np.linalg.norm(c.positions, axis=1) + c.radii)) for c in clusters])
            centres = place_spheres(np.random.default_rng([seed, count]), bound, radius, z_min, z_max) + axis
    except ValueError as err:
        raise ConfigError(f"'{rb.path}': {err}", rb.path) from None
    return turned, centres


def place_clusters(rng, offsets, radii, cylinder_radius: float, z_min: float, z_max: float,
                   max_attempts: int = 400) -> np.ndarray:  # fmt: skip
    """Random sequential placement of rigid clusters (primary ``offsets`` (n_k, 3) [m] from each
    centre, ``radii`` (n_k,) [m]), largest bounding radius first, inside a cylinder about the z
    axis between ``z_min`` and ``z_max`` [m]: a centre is accepted when every primary lies inside
    the cylinder and overlaps no primary of a cluster already placed.  Returns the centres
    (k, 3) [m] in the order given; raises ValueError naming the count placed."""
    from scipy.spatial import cKDTree

    pairs = list(zip(offsets, radii, strict=True))
    bound = np.array([float(np.max(np.linalg.norm(x, axis=1) + r)) for x, r in pairs])
    order = np.argsort(-bound, kind="stable")
    centres = np.zeros((len(offsets), 3))
    px, pr, tree = np.zeros((0, 3)), np.zeros(0), None  # primaries placed so far, their tree
    for n, k in enumerate(order):
        x, r = np.asarray(offsets[k], float), np.asarray(radii[k], float)
        lo, hi = z_min + float(np.max(r - x[:, 2])), z_max - float(np.max(x[:, 2] + r))
        if hi < lo:
            tall = float(np.ptp(x[:, 2])) + 2 * float(r.max())
            raise ValueError(f"a cluster {tall:g} m tall does not fit in the fill height {z_max - z_min:g} m")
        for _ in range(max_attempts):
            rho, phi = cylinder_radius * np.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * np.pi)
            c = np.array([rho * np.cos(phi), rho * np.sin(phi), rng.uniform(lo, hi)])
            p = x + c
            if np.any(np.hypot(p[:, 0], p[:, 1]) + r > cylinder_radius):
                continue
            if tree is not None:
                near = tree.query_ball_point(p, r + float(pr.max()))
                if any(j and np.any(np.linalg.norm(px[j] - p[i], axis=1) < pr[j] + r[i])
                       for i, j in enumerate(near)):  # fmt: skip
                    continue
            centres[k] = c
            px, pr = np.concatenate([px, p]), np.concatenate([pr, r])
            tree = cKDTree(px)
            break
        else:
            raise ValueError(f"placed only {n} of {len(offsets)} clusters without primary overlap after "
                             f"{max_attempts} attempts for the next; raise z_max (fill height now "
                             f"{z_max - z_min:g} m) or place fewer")  # fmt: skip
    return centres


def _centres(blk: _Block):
    """(k, 3) cluster centres [m] and the field path of each (for messages)."""
    if blk.has("centers") == blk.has("lattice"):
        raise ConfigError(f"'{blk.path}' needs exactly one of 'centers' (a list of [x, y, z]), "
                          "'lattice' ({count: [nx, ny, nz], spacing, origin}) or 'random' "
                          "({count, cylinder_radius, z_min, z_max})", blk.sub("centers"))  # fmt: skip
    if blk.has("centers"):
        items = blk.items("centers")
        if not items:
            raise ConfigError(f"field '{blk.sub('centers')}' must list at least one centre",
                              blk.sub("centers"))  # fmt: skip
        return np.array([_point(v, p) for p, v in items]), [p for p, _ in items]
    lb = _Block(blk.raw("lattice"), blk.sub("lattice"), LATTICE_KEYS)
    count = lb.raw("count")
    ok = isinstance(count, list) and len(count) == 3
    if not ok or any(isinstance(c, bool) or not isinstance(c, int) or c < 1 for c in count):
        raise ConfigError(f"field '{lb.sub('count')}' must be a list of 3 integers >= 1 (clusters "
                          f"along x, y, z), got {count!r}", lb.sub("count"))  # fmt: skip
    counts = [int(c) for c in count]
    sp = lb.raw("spacing")
    spacing = (np.array([lb.quantity("spacing", "length", rng=_POS, unit="m")] * 3)
               if not isinstance(sp, list) else np.array(lb.vector("spacing", "length")))  # fmt: skip
    if np.any(spacing <= 0):
        raise ConfigError(f"field '{lb.sub('spacing')}' must be > 0 m", lb.sub("spacing"))
    origin = np.array(lb.vector("origin", "length", default=(0.0, 0.0, 0.0)))
    idx = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), -1).reshape(-1, 3)
    return origin + idx * spacing, [f"{lb.path} site {tuple(int(v) for v in k)}" for k in idx]


def _outer(blk: _Block) -> OuterShape:
    shape = blk.choice("shape", SHAPES, "sphere")
    for key, needs in (("aspect_ratio", "cylinder"), ("angle", "rhombohedron")):
        if blk.has(key) and shape != needs:
            raise ConfigError(f"field '{blk.sub(key)}' applies to shape '{needs}' only (got "
                              f"shape '{shape}')", blk.sub(key))  # fmt: skip
    return OuterShape(shape, blk.quantity("outer_size", "length", rng=_POS, unit="m"),
                      blk.number("aspect_ratio", 1.0, rng=_POS),
                      blk.quantity("angle", "angle", math.pi / 3,
                                   rng=(0.0, 2 * math.pi / 3, False, False), unit="rad"))  # fmt: skip


def _clusters(blk: _Block, fractions: dict, rng: np.random.Generator):
    """Primaries of a clusters block: positions (n, 3) [m], radii (n,) [m], species (n,) and
    the block's :class:`BondSpec` (block-local indices)."""
    outer = _outer(blk)
    if blk.has("primary_radius"):
        if blk.has("primary_radius_min") or blk.has("primary_radius_max"):
            raise ConfigError(f"'{blk.path}': give 'primary_radius' or 'primary_radius_min' + "
                              "'primary_radius_max', not both", blk.sub("primary_radius"))  # fmt: skip
        r_key = "primary_radius"
        radius = r_hi = blk.quantity(r_key, "length", rng=_POS, unit="m")
    else:
        r_key = "primary_radius_max"
        lo = blk.quantity("primary_radius_min", "length", rng=_POS, unit="m")
        r_hi = blk.quantity(r_key, "length", rng=(lo, INF, True, False), unit="m")
        radius = (lo, r_hi)
    if r_hi >= outer.inradius:
        raise ConfigError(f"field '{blk.sub(r_key)}' = {r_hi:g} m must be < the inradius "
                          f"{outer.inradius:g} m of the {outer.kind} (outer_size {outer.size:g} m)",
                          blk.sub(r_key))  # fmt: skip
    r_mean = float(np.mean(radius))
    phi_max = max_solid_fraction(outer, r_mean)
    phi = blk.number("target_solid_fraction", rng=(0.0, phi_max, False, True))
    gap = blk.quantity("gap_tolerance", "length", 0.1 * r_mean, rng=(0.0, r_mean, True, True), unit="m")
    seed = blk.integer("seed", None, lo=0)
    seed = int(rng.integers(2**31)) if seed is None else seed
    params = _bond_params(blk)
    placement = None
    if blk.has("random"):
        if blk.has("centers") or blk.has("lattice"):
            raise ConfigError(f"'{blk.path}': give one of 'centers', 'lattice' and 'random'",
                              blk.sub("random"))  # fmt: skip
        placement = _random_placement(blk)
        where = [f"{blk.sub('random')} cluster {k}" for k in range(placement[0])]
    else:
        centres, where = _centres(blk)
    tags = list(fractions)
    share = np.array([fractions[t] for t in tags], float)
    built = []
    for k in range(len(where)):
        try:
            built.append(build_cluster(outer.kind, outer.size, radius, phi, gap, tags, share / share.sum(),
                                       seed + k, outer.aspect_ratio, outer.angle))  # fmt: skip
        except ValueError as err:
            raise ConfigError(f"'{blk.path}' ({where[k]}): {err}", blk.path) from None
    if placement is not None:
        offsets, centres = _place_random(built, placement, seed, blk)
    else:
        offsets = [c.positions for c in built]
    pos, rad, spc, cid, bi, bj = [], [], [], [], [], []
    cols = {k: [] for k in ("normal_stiffness", "shear_stiffness", "sigma_c", "tau_c",
                            "radius_multiplier", "damping_ratio")}  # fmt: skip
    start = 0
    for k, (c, centre) in enumerate(zip(built, centres, strict=True)):
        m = len(c.bonds)
        pos.append(offsets[k] + centre)
        rad.append(c.radii)
        spc.append(c.material)
        cid.append(np.full(len(c.radii), k, np.int64))
        bi.append(c.bonds[:, 0] + start)
        bj.append(c.bonds[:, 1] + start)
        strength_rng = np.random.default_rng([seed, k])
        m_w = params["weibull_modulus"]
        cols["sigma_c"].append(weibull_strengths(m, params["sigma_c"], m_w, strength_rng))
        cols["tau_c"].append(weibull_strengths(m, params["tau_c"], m_w, strength_rng))
        for key in ("normal_stiffness", "shear_stiffness", "radius_multiplier", "damping_ratio"):
            cols[key].append(np.full(m, params[key]))
        start += len(c.radii)
    x, r = np.vstack(pos), np.concatenate(rad)
    cluster = np.concatenate(cid)
    _check_apart(x, r, cluster, centres, where, blk)
    spec = BondSpec(np.concatenate(bi).astype(np.int64), np.concatenate(bj).astype(np.int64),
                    **{k: np.concatenate(v) for k, v in cols.items()}, cluster=cluster)  # fmt: skip
    return x, r, np.concatenate(spc).astype(np.int64), spec


def _check_apart(x, r, cluster, centres, where, blk):
    """Primaries of different clusters must not overlap (they would start pre-stressed)."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(x).query_pairs(2.0 * r.max(), output_type="ndarray").reshape(-1, 2)
    a, b = pairs[:, 0], pairs[:, 1]
    hit = (cluster[a] != cluster[b]) & (np.linalg.norm(x[a] - x[b], axis=1) < r[a] + r[b])
    if np.any(hit):
        ka, kb = sorted((int(cluster[a[hit][0]]), int(cluster[b[hit][0]])))
        ext = max(float(np.max(np.linalg.norm(x[cluster == k] - centres[k], axis=1) + r[cluster == k]))
                  for k in (ka, kb))  # fmt: skip
        raise ConfigError(f"'{blk.path}': clusters at {where[ka]} and {where[kb]} overlap (centres "
                          f"{np.linalg.norm(centres[ka] - centres[kb]):.4g} m apart); place centres "
                          f"at least {2 * ext:.4g} m apart (twice the cluster's bounding radius)",
                          blk.sub("centers" if blk.has("centers") else "lattice"))  # fmt: skip
