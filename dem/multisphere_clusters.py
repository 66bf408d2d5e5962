"""Clusters of bonded rigid multisphere primaries packed inside an outer shape.

:func:`build_multisphere_cluster` is :func:`dem.clusters.build_cluster` with a rigid
:class:`~dem.multisphere.MultisphereShape` (dual, triple, quad, spheroid or any union of spheres)
as the primary: bodies are placed at random centres and orientations inside the outer shape,
their number set by the target solid fraction of the *union* volume (physics.md §5.1), and the
overlaps between member spheres of different bodies are removed by a rigid-body FIRE
relaxation.  Every pair of member spheres of different bodies whose surface gap is below a
tolerance is then bonded (physics.md §2.3; the bonds join bodies through their members), and
each body is tagged with a material.  Everything is reproducible from ``seed``.

Frame convention (the interface the engine consumes): a body's centre is its centre of mass, its
quaternion rotates the principal body frame of its shape to world, and the principal frame is
the one in ``MultisphereCluster.shape_properties[s]`` (one :func:`~dem.mass_properties.mass_properties`
call per shape, at unit density): member k of body b sits at
``body_centres[b] + R(body_quaternions[b]) @ shape_properties[s].body_offsets[k]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from .clusters import _assign_materials, _overlap_forces, find_bonds
from .mass_properties import MassProperties, mass_properties
from .multisphere import MultisphereShape
from .outer_shapes import DEFAULT_CLUSTER_RADIUS, OuterShape
from .quaternions import (
    normalise_quaternion,
    quaternion_product,
    quaternion_to_matrix,
    random_quaternions,
    rotation_vector_to_quaternion,
)

__all__ = ["RANDOM_PACKING_LIMIT", "MultisphereCluster", "build_multisphere_cluster", "member_positions"]

RANDOM_PACKING_LIMIT = 0.74  # [1] above the densest random jammed packings (ellipsoids ~0.735)
_PLACEMENT_ROUNDS = 2000  # rejection-sampling rounds for the initial placement
_START_SCALE = 0.5  # bodies start at this fraction of their size (no overlaps), then grow
_GROWTH = 1.03  # size factor per growth step
_STAGE_OVERLAP = 0.05  # overlap / smaller radius each growth step is relaxed to
_STAGE_ITERATIONS = 300  # FIRE steps at most per growth step


def member_positions(centres, quaternions, offsets, body) -> np.ndarray:
    """World member centres (n, 3) [m]: ``centres[body] + R(quaternions[body]) @ offsets``.

    Parameters
    ----------
    centres : (nb, 3) body centres of mass [m].
    quaternions : (nb, 4) unit (w, x, y, z), principal body frame -> world.
    offsets : (n, 3) member offsets in the principal body frame [m].
    body : (n,) int, member -> body.
    """
    rot = quaternion_to_matrix(quaternions)
    return centres[body] + np.einsum("nij,nj->ni", rot[body], offsets)


@dataclass(frozen=True, eq=False)
class MultisphereCluster:
    """A built cluster of rigid multisphere bodies (all lengths [m], centred on the outer shape).

    Attributes
    ----------
    shapes : the distinct primary shapes, as given.
    shape_properties : ``mass_properties(shapes[s], 1.0, resolution)`` for each shape, computed
        once: the principal frame (``body_offsets`` (k, 3) [m] about the centre of mass, and
        ``principal_axes``) the quaternions refer to; ``volume`` [m3] is the union volume;
        ``mass`` [kg] and the moments [kg m2] are for unit density, scale them by the density.
        Take the offsets from here: recomputing can pick another principal basis where moments
        are (nearly) equal, e.g. a quad.
    body_shape : (nb,) int index into ``shapes``.
    body_centres : (nb, 3) [m], centre of mass of each body, world frame.
    body_quaternions : (nb, 4) unit (w, x, y, z), w >= 0, rotating the shape's principal body
        frame to world: ``x_member = body_centres[b] + R(q_b) @ body_offsets[k]``.
    body_material : (nb,) int material tag per body.
    positions : (n, 3) [m], member centres in world, body order (members of b contiguous, in
        the order of ``shapes[body_shape[b]]``).
    radii : (n,) [m] member radii.
    material : (n,) int, the member's body's material.
    body : (n,) int, member -> body index.
    bonds : (m, 2) int member indices i < j (sorted), always of different bodies.
    outer : the outer shape.
    gap_tolerance : bond criterion on the member surface gap [m].
    target_solid_fraction : requested [1].
    seed : the seed it was built from.
    info : ``max_overlap_ratio`` (<= overlap_tolerance), ``max_wall_excess_m`` (how far a member
        sticks out of the outer shape, <= overlap_tolerance x smallest radius; rigid bodies are
        not projected inside afterwards), ``iterations``, ``resolution``.
    """

    shapes: list[MultisphereShape]
    shape_properties: list[MassProperties]
    body_shape: np.ndarray
    body_centres: np.ndarray
    body_quaternions: np.ndarray
    body_material: np.ndarray
    positions: np.ndarray
    radii: np.ndarray
    material: np.ndarray
    body: np.ndarray
    bonds: np.ndarray
    outer: OuterShape
    gap_tolerance: float
    target_solid_fraction: float
    seed: int | None = None
    info: dict = field(default_factory=dict)

    @property
    def body_count(self) -> int:
        """Number of bodies nb."""
        return len(self.body_shape)

    @property
    def solid_volume(self) -> float:
        """Sum of the bodies' union volumes [m3]."""
        vol = np.array([p.volume for p in self.shape_properties])
        return float(vol[self.body_shape].sum())

    def report(self) -> dict:
        """Body and member counts, solid fraction (union volume), bonds per body and more."""
        nb, x, r = self.body_count, self.positions, self.radii
        ends = self.body[self.bonds]  # (m, 2) bodies joined by each bond
        deg = np.bincount(ends.ravel(), minlength=nb)
        tags, counts = np.unique(self.body_material, return_counts=True)
        neighbours = np.unique(np.sort(ends, axis=1), axis=0) if len(ends) else np.zeros((0, 2), int)
        return {
            "shape": self.outer.kind,
            "outer_size_m": self.outer.size,
            "body_count": nb,
            "member_count": len(r),
            "solid_fraction": self.solid_volume / self.outer.volume,
            "target_solid_fraction": self.target_solid_fraction,
            "mean_bonds_per_body": 2.0 * len(self.bonds) / nb,
            "mean_bonded_neighbours": 2.0 * len(neighbours) / nb,
            "bond_count": len(self.bonds),
            "isolated_bodies": int(np.sum(deg == 0)),
            "extents_m": tuple(float(v) for v in (x + r[:, None]).max(0) - (x - r[:, None]).min(0)),
            "max_overlap_ratio": float(self.info.get("max_overlap_ratio", 0.0)),
            "material_counts": {int(t): int(c) for t, c in zip(tags, counts, strict=True)},
        }


def _body_counts(volumes, fractions, target_volume):
    """Bodies per shape (S,) int, number fractions by largest remainder, whose total union
    volume is nearest to ``target_volume`` [m3]."""
    mean = float(volumes @ fractions)
    best, best_err = None, math.inf
    for n in range(max(1, int(target_volume / mean) - 2 * len(volumes) - 2),
                   int(target_volume / mean) + 2 * len(volumes) + 3):  # fmt: skip
        want = fractions * n
        counts = np.floor(want).astype(int)
        counts[np.argsort(-(want - counts), kind="stable")[: n - counts.sum()]] += 1
        err = abs(float(counts @ volumes) - target_volume)
        if err < best_err:
            best, best_err = counts, err
    return best


def _place(rng, outer, offsets, radii, body, nb, scale):
    """Random centres (nb, 3) [m] uniform in the shape and random orientations (nb, 4), by
    rejection until every full-size member is inside the shape and no two bodies shrunk by
    ``scale`` about their centres overlap; raises ValueError if a body does not fit."""
    centres = np.empty((nb, 3))
    quats = np.empty((nb, 4))
    todo = np.arange(nb)
    for _ in range(_PLACEMENT_ROUNDS):
        centres[todo] = outer.sample(rng, np.zeros(len(todo)))
        quats[todo] = random_quaternions(rng, len(todo))
        sel = np.isin(body, todo)
        x = member_positions(centres, quats, offsets[sel], body[sel])
        bad = np.zeros(nb, bool)
        bad[body[sel][outer.excess(x, radii[sel]) > 0]] = True
        if not bad.any():  # all inside: redraw the later body of each overlapping shrunk pair
            x = member_positions(centres, quats, scale * offsets, body)
            pairs = cKDTree(x).query_pairs(2 * scale * radii.max(), output_type="ndarray").reshape(-1, 2)
            i, j = pairs[:, 0], pairs[:, 1]
            hit = (body[i] != body[j]) & (np.linalg.norm(x[i] - x[j], axis=1) < scale * (radii[i] + radii[j]))
            bad[np.maximum(body[i[hit]], body[j[hit]])] = True
        todo = np.flatnonzero(bad)
        if len(todo) == 0:
            return centres, quats
    raise ValueError(f"could not place {len(todo)} primary bodies inside the {outer.kind} of outer_size "
                     f"{outer.size:g} m in {_PLACEMENT_ROUNDS} rounds of random positions and "
                     "orientations: the primary does not fit (or barely); raise outer_size or use a "
                     "smaller primary")  # fmt: skip


def _worst_overlap(x, r, body):
    """Largest overlap / smaller radius between members of different bodies [1]."""
    pairs = cKDTree(x).query_pairs(2 * r.max(), output_type="ndarray").reshape(-1, 2)
    pairs = pairs[body[pairs[:, 0]] != body[pairs[:, 1]]]
    return _overlap_forces(x, r, pairs, 0.0)[1]


def _cross(a, b):
    """Row-wise a x b of (n, 3) arrays (np.cross is slow on small arrays)."""
    return np.column_stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]])  # fmt: skip


def _body_loads(outer, x, arm, r, body, nb, pairs, inflate):
    """Body forces F (nb, 3) [m] and torques T = sum (x_k - X_b) x f_k (nb, 3) [m2] of harmonic
    (unit stiffness) member overlaps of the listed pairs at contact distance (r_i + r_j)(1 + inflate)
    and wall penetrations of radii r (1 + inflate); also the largest true overlap / smaller radius.

    x : (n, 3) member centres [m]; arm : (n, 3) x - X_body [m]; body : (n,) member -> body.
    """
    f, worst = _overlap_forces(x, r, pairs, inflate)
    f += outer.project(x, r * (1 + inflate), passes=1) - x  # harmonic walls
    torque = _cross(arm, f)
    force = np.column_stack([np.bincount(body, f[:, d], nb) for d in range(3)])
    return force, np.column_stack([np.bincount(body, torque[:, d], nb) for d in range(3)]), worst


def _fire(outer, centres, quats, offsets, r, body, inflate, overlap_goal, wall_goal, max_iterations,
          dt=0.1):
    """Rigid-body FIRE (Bitzek et al. 2006, PRL 97:170201) on the body centres and orientations.

    Energy and loads: :func:`_body_loads` (pairs of members of different bodies only).  FIRE runs in
    mass-weighted coordinates (sqrt(m) X, sqrt(J) theta) with m = member count and an isotropic
    J = sum (|p_k|^2 + 0.4 r_k^2) [m2] per body (a preconditioner, not the true inertia);
    orientations turn by the world rotation vector dt omega: q <- normalise(q(dt omega) q).
    Stops when the largest true overlap / smaller radius <= ``overlap_goal`` and the largest
    wall excess <= ``wall_goal`` [m].  Starts from rest with time step ``dt`` (max 0.5).

    Returns (centres, quaternions, largest overlap ratio, largest wall excess [m], iterations,
    final time step).
    """
    nb = len(centres)
    k = np.bincount(body, minlength=nb).astype(float)
    inertia = np.bincount(body, np.sum(offsets**2, axis=1) + 0.4 * r * r, minlength=nb)
    sm = np.sqrt(k)[:, None]
    sj = np.sqrt(inertia)[:, None]
    skin = 0.5 * r.min()
    ut, ur = np.zeros((nb, 3)), np.zeros((nb, 3))
    dt_max, alpha, n_pos = 0.5, 0.1, 0
    ref, pairs = None, None
    worst = wall = math.inf
    it = 0
    while it < max_iterations:
        it += 1
        arm = np.einsum("nij,nj->ni", quaternion_to_matrix(quats)[body], offsets)
        x = centres[body] + arm
        if ref is None or np.max(np.sum((x - ref) ** 2, axis=1)) > (0.5 * skin) ** 2:
            pairs = cKDTree(x).query_pairs(2 * r.max() * (1 + inflate) + skin, output_type="ndarray")
            pairs = pairs.reshape(-1, 2)
            pairs = pairs[body[pairs[:, 0]] != body[pairs[:, 1]]]
            ref = x
        force, torque, worst = _body_loads(outer, x, arm, r, body, nb, pairs, inflate)
        wall = float(np.max(outer.excess(x, r)))
        if worst <= overlap_goal and wall <= wall_goal:
            break
        gt, gr = force / sm, torque / sj
        power = np.sum(gt * ut) + np.sum(gr * ur)
        speed = math.sqrt(np.sum(ut**2) + np.sum(ur**2))
        if power > 0:  # steer the velocity towards the force
            scale = speed / max(math.sqrt(np.sum(gt**2) + np.sum(gr**2)), 1e-300)
            ut = (1 - alpha) * ut + alpha * scale * gt
            ur = (1 - alpha) * ur + alpha * scale * gr
            n_pos += 1
            if n_pos > 5:
                dt, alpha = min(1.1 * dt, dt_max), 0.99 * alpha
        elif speed > 0:  # uphill: stop, halve the step (not at rest, where the power is 0)
            ut[:], ur[:] = 0.0, 0.0
            dt, alpha, n_pos = 0.5 * dt, 0.1, 0
        ut += dt * gt
        ur += dt * gr
        centres = centres + dt * ut / sm
        quats = normalise_quaternion(quaternion_product(rotation_vector_to_quaternion(dt * ur / sj), quats))
    return centres, quats, worst, wall, it, dt


def _grow_and_relax(outer, centres, quats, offsets, r, body, overlap_tolerance, max_iterations):
    """Grow the bodies about their centres from ``_START_SCALE`` to full size by a factor
    ``_GROWTH`` a step (every length of a body times the scale), relaxing each step by
    :func:`_fire` to overlaps <= ``_STAGE_OVERLAP``, then relax at full size to overlaps <=
    overlap_tolerance / 2 (radii inflated by overlap_tolerance / 2 for a margin) and wall excess
    <= overlap_tolerance / 4 r_min.  Growing keeps the overlaps shallow, so concave bodies (quad,
    triple) do not lock into each other as they do from a random full-size start.

    Returns (centres, quaternions, largest overlap ratio, largest wall excess [m], iterations).
    """
    inflate, used, scale, dt = 0.5 * overlap_tolerance, 0, _START_SCALE, 0.1
    while scale < 1.0 and used < max_iterations:
        scale = min(1.0, scale * _GROWTH)
        centres, quats, _, _, it, dt = _fire(outer, centres, quats, scale * offsets, scale * r, body, inflate,
                                             _STAGE_OVERLAP, _STAGE_OVERLAP * scale * r.min(),
                                             min(_STAGE_ITERATIONS, max_iterations - used), dt)  # fmt: skip
        used += it
    centres, quats, worst, wall, it, _ = _fire(outer, centres, quats, offsets, r, body, inflate,
                                               0.5 * overlap_tolerance, 0.25 * overlap_tolerance * r.min(),
                                               max(max_iterations - used, 1), dt)  # fmt: skip
    return centres, quats, worst, wall, used + it


def build_multisphere_cluster(primary, shape: str = "sphere", outer_size: float = DEFAULT_CLUSTER_RADIUS,
                              target_solid_fraction: float = 0.5, shape_fractions=None,
                              gap_tolerance: float | None = None, materials=(0,), material_fractions=None,
                              seed: int | None = 0, aspect_ratio: float = 1.0, angle: float = math.pi / 3,
                              overlap_tolerance: float = 1e-4, max_iterations: int = 5000,
                              resolution: int = 40) -> MultisphereCluster:  # fmt: skip
    """Pack rigid multisphere bodies into an outer shape at a target solid fraction and bond them.

    Algorithm: the union volume v_s of each shape comes from one
    :func:`~dem.mass_properties.mass_properties` call (unit density, ``resolution``); the body
    count is the one whose total union volume is nearest to ``target_solid_fraction`` times the
    shape volume (within half a body's volume for one shape).  Bodies get uniform random centres
    and orientations with every member inside the outer shape and no overlap between bodies shrunk
    to half size (rejection); they then grow about their centres to full size, 3 % a step, each
    step relaxed by rigid-body FIRE on centres and orientations (:func:`_grow_and_relax`,
    :func:`_fire`), until no overlap between members of different bodies exceeds
    ``overlap_tolerance`` times the smaller radius and no member sticks out of the outer shape by
    more than ``overlap_tolerance`` times the smallest radius.  (Growing keeps overlaps shallow:
    from a full-size random start concave bodies such as quads lock into each other.)  Members of
    one body keep their overlaps (one rigid body).  Finally every pair of members of different
    bodies with surface gap below ``gap_tolerance`` is bonded.

    Reachable fractions (largest target met for 4 of 4 seeds, 25 um members, a sphere of radius
    7 r / a cube of edge 12 r, 40-120 bodies): touching dual 0.54 / 0.52, dual of overlap 0.3
    0.58 / 0.58, touching quad 0.48 / 0.46, 5-sphere spheroid of aspect 2 0.58 / 0.56; the layer
    at the wall is loose over a body length, so small shapes reach less than the bulk.  A target
    the relaxation cannot reach raises ValueError (after ``max_iterations``, ~0.5 ms each for
    ~100 bodies).  Cost: ~0.3-0.8 s for the cases above at 0.45.

    Parameters
    ----------
    primary : a :class:`~dem.multisphere.MultisphereShape`, or a sequence of them.
    shape : ``"sphere"``, ``"cylinder"``, ``"cube"`` or ``"rhombohedron"``.
    outer_size : radius (sphere, cylinder) or edge (cube, rhombohedron) [m].
    target_solid_fraction : body union volume / shape volume [1], in (0, ``RANDOM_PACKING_LIMIT``
        = 0.74]; small outer shapes reach much less (see above).
    shape_fractions : number fraction of each primary shape (default equal).
    gap_tolerance : bond member pairs with surface gap < this [m]; default 0.1 x mean member radius.
    materials : int tag(s) of the bodies' materials.
    material_fractions : number fraction of bodies per tag (default equal).
    seed : seed of ``numpy.random.default_rng``; the same seed gives the same cluster.
    aspect_ratio : cylinder height / diameter [1].
    angle : rhombohedron edge angle [rad].
    overlap_tolerance : largest overlap left between members of different bodies, relative to the
        smaller radius; also the largest wall penetration relative to the smallest radius.
    max_iterations : relaxation (FIRE) steps before giving up.
    resolution : grid cells per smallest member radius for :func:`mass_properties`.

    Returns
    -------
    MultisphereCluster

    Raises
    ------
    ValueError naming the parameter: ``target_solid_fraction`` outside (0, 0.74] or not reached,
    a primary that does not fit, bad ``shape_fractions`` or ``material_fractions``.
    """
    outer = OuterShape(shape, float(outer_size), float(aspect_ratio), float(angle))
    shapes = [primary] if isinstance(primary, MultisphereShape) else list(primary)
    if not shapes or not all(isinstance(s, MultisphereShape) for s in shapes):
        raise ValueError(f"primary must be a MultisphereShape or a non-empty sequence of them, got "
                         f"{primary!r}")  # fmt: skip
    frac = np.full(len(shapes), 1.0 / len(shapes)) if shape_fractions is None \
        else np.asarray(shape_fractions, float)  # fmt: skip
    if frac.shape != (len(shapes),) or np.any(frac < 0) or not math.isclose(frac.sum(), 1.0, abs_tol=1e-9):
        raise ValueError(f"shape_fractions must be one per primary shape, >= 0, summing to 1; got "
                         f"{shape_fractions!r} for {len(shapes)} shapes")  # fmt: skip
    label = f"{shape} of outer_size {outer_size:g} m"
    if not 0 < target_solid_fraction <= RANDOM_PACKING_LIMIT:
        raise ValueError(f"target_solid_fraction {target_solid_fraction!r} is outside (0, "
                         f"{RANDOM_PACKING_LIMIT}] for a {label}: no random packing of rigid bodies is "
                         "denser (jammed ellipsoids reach ~0.735, Donev et al. 2004, Science 303:990)")
    props = [mass_properties(s, 1.0, resolution) for s in shapes]
    volumes = np.array([p.volume for p in props])
    counts = _body_counts(volumes, frac, target_solid_fraction * outer.volume)
    rng = np.random.default_rng(seed)
    body_shape = rng.permutation(np.repeat(np.arange(len(shapes)), counts))
    nb = len(body_shape)
    sizes = np.array([s.count for s in shapes])[body_shape]
    body = np.repeat(np.arange(nb), sizes)
    offsets = np.concatenate([props[s].body_offsets for s in body_shape])
    radii = np.concatenate([props[s].radii for s in body_shape])
    centres, quats = _place(rng, outer, offsets, radii, body, nb, _START_SCALE)
    centres, quats, worst, wall, iters = _grow_and_relax(outer, centres, quats, offsets, radii, body,
                                                         float(overlap_tolerance), int(max_iterations))
    quats = normalise_quaternion(quats)
    quats[quats[:, 0] < 0] *= -1.0  # q and -q are one rotation; keep w >= 0
    x = member_positions(centres, quats, offsets, body)
    worst = _worst_overlap(x, radii, body)
    wall = float(np.max(outer.excess(x, radii)))
    if worst > overlap_tolerance or wall > overlap_tolerance * radii.min():
        raise ValueError(f"target_solid_fraction {target_solid_fraction!r} could not be reached in "
                         f"{max_iterations} relaxation steps for {nb} bodies in a {label} (overlap "
                         f"{worst:.2g} r, wall excess {wall / radii.min():.2g} r left): lower "
                         "target_solid_fraction, enlarge outer_size or raise max_iterations")  # fmt: skip
    gap = 0.1 * float(radii.mean()) if gap_tolerance is None else float(gap_tolerance)
    bonds = find_bonds(x, radii, gap)
    bonds = bonds[body[bonds[:, 0]] != body[bonds[:, 1]]]
    body_material = _assign_materials(rng, nb, materials, material_fractions)
    info = {"max_overlap_ratio": worst, "max_wall_excess_m": wall, "iterations": iters,
            "resolution": int(resolution)}
    return MultisphereCluster(shapes, props, body_shape, centres, quats, body_material, x, radii,
                              body_material[body], body, bonds, outer, gap, float(target_solid_fraction),
                              seed, info)  # fmt: skip
