"""Walls, wall motions and the geometric sanity checks of a run config (see :mod:`dem.config`).

Parses ``geometry`` blocks into :class:`~dem.walls.Plane`, :class:`~dem.walls.Cylinder` and
:class:`~dem.walls.Punch` walls with their ``motion`` (fixed, piecewise-constant velocity or
servo), then checks the set-up before any computation: punch faces stay on the particle side of
floors and of the opposite punch over the whole run, a punch closes its die, and the initial
spheres overlap neither the walls nor each other by more than ``max_overlap_fraction``.
"""

from __future__ import annotations

import math

import numpy as np

from .config_fields import _REQ, INF, _Block
from .config_species import _interaction, _material, _species_ref
from .units import ConfigError
from .walls import Cylinder, Plane, Prescribed, Punch, Servo

WALL_KEYS = {
    "plane": ("point", "normal"),
    "cylinder": ("radius", "center", "z_min", "z_max"),
    "punch": ("diameter", "face_z", "facing", "cup_radius", "center"),
}
MOTION_KEYS = {
    "fixed": (),
    "velocity": ("segments",),
    "servo": ("target_force", "max_speed", "axis", "gain"),
}


def _motion(data, path, wall_type, facing):
    if data is None:
        return Prescribed.fixed()
    if not isinstance(data, dict):
        raise ConfigError(f"field '{path}' must be a mapping with 'type'", path)
    kind = _Block({"type": data.get("type")}, path, ("type",)).choice("type", tuple(MOTION_KEYS))
    blk = _Block(data, path, ("type",) + MOTION_KEYS[kind])
    if kind == "fixed":
        return Prescribed.fixed()
    if kind == "servo":
        default_axis = {"down": (0.0, 0.0, -1.0), "up": (0.0, 0.0, 1.0)}.get(facing, _REQ)
        axis = blk.vector("axis", "dimensionless", default=default_axis)
        if np.linalg.norm(axis) == 0:
            raise ConfigError(f"field '{blk.sub('axis')}' must be a non-zero vector", blk.sub("axis"))
        pos = (0.0, INF, False, False)
        return Servo(
            target_force=blk.quantity("target_force", "force", rng=pos, unit="N"),
            max_speed=blk.quantity("max_speed", "velocity", rng=pos, unit="m s-1"),
            axis=axis,
            gain=blk.number("gain", 2.0, rng=pos),
        )
    segs = []
    for spath, s in blk.items("segments"):
        sb = _Block(s, spath, ("start", "velocity"))
        t0 = sb.quantity("start", "time", rng=(0.0, INF, True, False), unit="s")
        v = sb.raw("velocity")
        vel = sb.vector("velocity", "velocity") if isinstance(v, list) else (
            0.0, 0.0, sb.quantity("velocity", "velocity"))
        if segs and t0 <= segs[-1][0]:
            raise ConfigError(f"field '{sb.sub('start')}' must be later than the previous segment's "
                              f"start ({segs[-1][0]:g} s)", sb.sub("start"))
        segs.append((t0, vel))
    if not segs:
        raise ConfigError(f"field '{blk.sub('segments')}' needs at least one segment",
                          blk.sub("segments"))
    return Prescribed(segs)


def wall_interactions(blk: _Block, key: str, mats, models) -> dict:
    """``{species | '*': {fields}}`` of a wall block: species name -> Interaction (unlisted
    fields: the species' own values)."""
    names = [m.name for m in mats]
    inter = {}
    raw_int = blk.raw(key, {})
    ib = _Block(raw_int, blk.sub(key), names + ["*"])
    star = raw_int.get("*", {})
    for s, m in enumerate(mats):
        it, _ = _interaction(star, ib.sub("*"), m.interaction, models)
        if m.name in raw_int:
            it, _ = _interaction(raw_int[m.name], ib.sub(m.name), it, models)
        if "*" in raw_int or m.name in raw_int:
            inter[names[s]] = it
    return inter


def _walls(top: _Block, mats, models):
    names = [m.name for m in mats]
    walls, paths = [], {}
    for path, item in top.items("geometry", []):
        if not isinstance(item, dict):
            raise ConfigError(f"field '{path}' must be a mapping", path)
        head = _Block({k: item.get(k) for k in ("type",)}, path, ("type",))
        wtype = head.choice("type", tuple(WALL_KEYS))
        blk = _Block(item, path, ("name", "type", "material", "interactions", "motion")
                     + WALL_KEYS[wtype])
        name = blk.string("name")
        if name in paths:
            raise ConfigError(f"field '{blk.sub('name')}' = {name!r} is used by {paths[name]}",
                              blk.sub("name"))
        mat = blk.raw("material")
        if isinstance(mat, str):
            material = mats[_species_ref(mat, blk.sub("material"), names)]
        else:
            material = _material(mat, blk.sub("material"), name, models, with_interaction=False)
        inter = wall_interactions(blk, "interactions", mats, models)
        length = "length"
        common = dict(name=name, material=material, interactions=inter)
        if wtype == "plane":
            normal = blk.vector("normal", "dimensionless", default=(0.0, 0.0, 1.0))
            if np.linalg.norm(normal) == 0:
                raise ConfigError(f"field '{blk.sub('normal')}' must be a non-zero vector",
                                  blk.sub("normal"))
            w = Plane(**common, point=blk.vector("point", length), normal=normal)
        elif wtype == "cylinder":
            w = Cylinder(**common, radius=blk.quantity("radius", length, rng=(0, INF, False, False),
                                                       unit="m"),
                         center=blk.vector("center", length, 2, (0.0, 0.0)),
                         z_min=blk.quantity("z_min", length, -INF),
                         z_max=blk.quantity("z_max", length, INF))
            if not w.z_min < w.z_max:
                raise ConfigError(f"field '{blk.sub('z_max')}' must be > z_min ({w.z_min:g} m)",
                                  blk.sub("z_max"))
        else:
            d = blk.quantity("diameter", length, rng=(0.0, INF, False, False), unit="m")
            cup = blk.quantity("cup_radius", length, None, rng=(0.5 * d, INF, True, False), unit="m")
            w = Punch(**common, diameter=d, face_z=blk.quantity("face_z", length),
                      facing=blk.choice("facing", ("down", "up")), cup_radius=cup,
                      center=blk.vector("center", length, 2, (0.0, 0.0)))
        w.motion = _motion(blk.raw("motion", None), blk.sub("motion"), wtype,
                           getattr(w, "facing", None))
        walls.append(w)
        paths[name] = path
    return walls, paths


# --------------------------------------------------------------------------- sanity checks
def _z_of(wall, t: float) -> np.ndarray:
    """Origin shift [m] of a prescribed-motion wall at time t (piecewise-constant velocity)."""
    shift = np.zeros(3)
    if not isinstance(wall.motion, Prescribed):
        return shift
    segs = sorted(wall.motion.segments, key=lambda s: s[0])
    for k, (t0, vel) in enumerate(segs):
        t1 = segs[k + 1][0] if k + 1 < len(segs) else INF
        if t > t0:
            shift += np.asarray(vel, float) * (min(t, t1) - t0)
    return shift


def _face_gap(p, o, t: float):
    """Gap [m] between punch ``p``'s face and wall ``o`` it faces at time t; None if unrelated."""
    face = np.array([p.center[0], p.center[1], p.face_z]) + _z_of(p, t)
    looks = -1.0 if p.facing == "down" else 1.0  # direction the face looks
    if isinstance(o, Plane):
        n = np.asarray(o.normal, float) / np.linalg.norm(o.normal)
        if n[2] * looks >= 0:  # the plane does not face the punch
            return None
        return float((face - np.asarray(o.point, float) - _z_of(o, t)) @ n)
    if isinstance(o, Punch) and o is not p and p.facing == "down" and o.facing == "up":
        return float(face[2] - (o.face_z + _z_of(o, t)[2]))
    return None


def _check_walls(walls, paths, duration, r_min):
    """Punch faces must stay on the particle side of floors and of the opposite punch, and a
    punch in a die must close it to less than one particle diameter."""
    times = {0.0, duration}
    for w in walls:
        if isinstance(w.motion, Prescribed):
            times |= {t for t, _ in w.motion.segments if 0.0 <= t <= duration}
    times = sorted(times)  # gaps are piecewise linear in t: checking the breakpoints suffices
    for p in (w for w in walls if isinstance(w, Punch)):
        for o in walls:
            prev = None
            for t in times:
                gap = _face_gap(p, o, t)
                if gap is None:
                    break
                if gap <= 0.0:
                    kind = "plane" if isinstance(o, Plane) else "punch"
                    side = "below" if p.facing == "down" else "above"
                    if prev is None:
                        where = f"starts {side}"
                    else:  # linear in between: the time it reaches the other wall
                        t0, g0 = prev
                        where = f"reaches at t = {t0 + g0 / (g0 - gap) * (t - t0):.6g} s and passes"
                    raise ConfigError(
                        f"punch '{p.name}' ({paths[p.name]}, face_z {p.face_z:g} m) {where} "
                        f"{kind} '{o.name}' ({paths[o.name]}); the face must stay on the particle "
                        f"side (gap > 0 m; the gap at t = {t:.6g} s is {gap:.3g} m)",
                        f"{paths[p.name]}.face_z",
                    )
                prev = (t, gap)
        for c in walls:
            if isinstance(c, Cylinder):
                gap = c.radius - 0.5 * p.diameter + math.dist(p.center, c.center)
                if gap >= 2.0 * r_min:
                    raise ConfigError(
                        f"punch '{p.name}' ({paths[p.name]}) diameter {p.diameter:g} m leaves a gap "
                        f"of {gap:.3g} m to cylinder '{c.name}' ({paths[c.name]}, radius "
                        f"{c.radius:g} m): must be < the smallest particle diameter "
                        f"{2 * r_min:.3g} m or particles escape",
                        f"{paths[p.name]}.diameter",
                    )


def _wall_overlap(w, x, r) -> np.ndarray:
    """Overlap [m] of each sphere with wall ``w`` at t = 0 (<= 0: no contact)."""
    if isinstance(w, Plane):
        n = np.asarray(w.normal, float) / np.linalg.norm(w.normal)
        return r - (x - np.asarray(w.point, float)) @ n
    rho = np.hypot(x[:, 0] - w.center[0], x[:, 1] - w.center[1])
    if isinstance(w, Cylinder):
        inside = (x[:, 2] >= w.z_min) & (x[:, 2] <= w.z_max)
        return np.where(inside, r - (w.radius - rho), -INF)
    a = 0.5 * w.diameter
    rc = w.cup_radius or 0.0
    depth = w.cup_depth - (rc - np.sqrt(np.maximum(rc * rc - np.minimum(rho, a) ** 2, 0.0))) if rc \
        else 0.0
    if w.facing == "down":
        ov = x[:, 2] + r - (w.face_z + depth)
    else:
        ov = (w.face_z - depth) - (x[:, 2] - r)
    return np.where(rho < a, ov, -INF)


def _check_particles(x, r, owner, walls, paths, frac):
    for w in walls:
        bad = np.flatnonzero(_wall_overlap(w, x, r) > frac * r)
        if len(bad):
            i = bad[0]
            raise ConfigError(
                f"particles[{owner[i]}]: {len(bad)} particle(s) overlap {type(w).__name__.lower()} "
                f"'{w.name}' ({paths[w.name]}) by more than max_overlap_fraction = {frac:g} of "
                f"their radius (first at ({x[i, 0]:.4g}, {x[i, 1]:.4g}, {x[i, 2]:.4g}) m)",
                f"particles[{owner[i]}]",
            )
    if len(r) > 1:
        from scipy.spatial import cKDTree

        pairs = cKDTree(x).query_pairs(2.0 * r.max(), output_type="ndarray")
        if len(pairs):
            i, j = pairs[:, 0], pairs[:, 1]
            ov = r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)
            bad = np.flatnonzero(ov > frac * np.minimum(r[i], r[j]))
            if len(bad):
                a, b = i[bad[0]], j[bad[0]]
                raise ConfigError(
                    f"particles[{owner[a]}] and particles[{owner[b]}]: {len(bad)} pair(s) overlap "
                    f"by more than max_overlap_fraction = {frac:g} of the smaller radius (first: "
                    f"spheres {a} and {b})",
                    f"particles[{owner[a]}]",
                )
