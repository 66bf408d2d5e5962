"""Analytic machine parts (walls) and their motion: planes, the die, flat and concave punches.

Each wall is a Python dataclass with its own :class:`~dem.materials.Material`, optional
per-species :class:`~dem.materials.Interaction` overrides and a motion law.  :func:`pack_walls`
turns a list of walls into the structure-of-arrays the kernels read:

- ``kind (nw,) int64``: ``PLANE``, ``CYLINDER`` or ``PUNCH``;
- ``origin (nw, 3) [m]``: plane point, cylinder axis point at ``z = 0``, punch face centre
  (the rim of a concave cup); moves with the wall;
- ``geom (nw, 8)``: plane unit normal (into the particle side); cylinder radius [m], ``z_min``,
  ``z_max`` relative to the origin [m]; punch facing (+1 face looks up: lower punch,
  -1 face looks down: upper punch), face radius a [m], cup radius of curvature Rc [m] (0: flat),
  cup depth h [m];
- ``motion_kind (nw,) int64``: ``PRESCRIBED`` (piecewise-constant velocity in time) or ``SERVO``;
- ``motion_table (nw, n_seg, 4)``: rows ``(t_start [s], vx, vy, vz [m s-1])``, ``t_start = inf``
  pads unused rows;
- ``servo (nw, 6)``: ``target force [N], max speed [m s-1], gain [1], axis x, y, z``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .materials import Interaction, Material

PLANE, CYLINDER, PUNCH = 0, 1, 2
PRESCRIBED, SERVO = 0, 1


@dataclass
class Prescribed:
    """Piecewise-constant velocity: ``segments = [(t_start [s], (vx, vy, vz) [m s-1]), ...]``.

    Before the first ``t_start`` the wall is at rest.
    """

    segments: list = field(default_factory=list)

    @classmethod
    def constant(cls, velocity, start: float = 0.0) -> Prescribed:
        return cls([(start, tuple(velocity))])

    @classmethod
    def fixed(cls) -> Prescribed:
        return cls([])

    def velocity_at(self, t: float) -> np.ndarray:
        v = np.zeros(3)
        for t0, vel in sorted(self.segments, key=lambda s: s[0]):
            if t >= t0:
                v = np.asarray(vel, float)
        return v


@dataclass
class Servo:
    """Force control along ``axis`` (unit vector of travel, e.g. (0, 0, -1) for an upper punch).

    The wall moves along ``axis`` at ``max_speed * clip(gain * (F_target - F) / F_target, -1, 1)``
    where F = -(force of the particles on the wall) . axis is the compressive load [N].
    """

    target_force: float
    max_speed: float
    axis: tuple = (0.0, 0.0, -1.0)
    gain: float = 2.0

    def __post_init__(self):
        if not self.target_force > 0:
            raise ValueError(f"servo target_force must be > 0 N, got {self.target_force}")
        if not self.max_speed > 0:
            raise ValueError(f"servo max_speed must be > 0 m s-1, got {self.max_speed}")
        if not self.gain > 0:
            raise ValueError(f"servo gain must be > 0, got {self.gain}")


@dataclass
class Wall:
    """Common fields of every wall."""

    name: str
    material: Material
    interactions: dict[str, Interaction] = field(default_factory=dict)
    motion: Prescribed | Servo = field(default_factory=Prescribed.fixed)


@dataclass
class Plane(Wall):
    """Infinite plane through ``point`` with unit ``normal`` pointing into the particle side."""

    point: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 0.0, 1.0)
    kind = PLANE

    def packed(self):
        nrm = np.asarray(self.normal, float)
        nrm = nrm / np.linalg.norm(nrm)
        return np.asarray(self.point, float), np.r_[nrm, np.zeros(5)]


@dataclass
class Cylinder(Wall):
    """Inner wall of a vertical cylinder (the die): particles inside ``radius`` [m] about the
    axis through ``center`` (x, y) [m], between ``z_min`` and ``z_max`` [m]."""

    radius: float = 1e-3
    center: tuple = (0.0, 0.0)
    z_min: float = -math.inf
    z_max: float = math.inf
    kind = CYLINDER

    def packed(self):
        if not self.radius > 0:
            raise ValueError(f"wall '{self.name}': radius must be > 0 m")
        g = np.zeros(8)
        g[0], g[1], g[2] = self.radius, self.z_min, self.z_max
        return np.array([self.center[0], self.center[1], 0.0]), g


@dataclass
class Punch(Wall):
    """Punch face of diameter ``diameter`` [m] at height ``face_z`` [m] (the rim).

    ``facing = "down"`` for an upper punch, ``"up"`` for a lower punch.  With ``cup_radius``
    [m] the face is a concave spherical cup (convex tablets) of that radius of curvature, depth
    ``h = Rc - sqrt(Rc^2 - a^2)``; otherwise it is flat.  Particles beyond the face radius do
    not touch it.
    """

    diameter: float = 2e-3
    face_z: float = 0.0
    facing: str = "down"
    cup_radius: float | None = None
    center: tuple = (0.0, 0.0)
    kind = PUNCH

    @property
    def cup_depth(self) -> float:
        if not self.cup_radius:
            return 0.0
        a = 0.5 * self.diameter
        return self.cup_radius - math.sqrt(self.cup_radius**2 - a * a)

    def packed(self):
        if self.facing not in ("down", "up"):
            raise ValueError(f"wall '{self.name}': facing must be 'down' or 'up', got {self.facing!r}")
        a = 0.5 * self.diameter
        if not a > 0:
            raise ValueError(f"wall '{self.name}': diameter must be > 0 m")
        if self.cup_radius is not None and not self.cup_radius >= a:
            raise ValueError(
                f"wall '{self.name}': cup_radius {self.cup_radius} m must be >= the face radius {a} m"
            )
        g = np.zeros(8)
        g[0] = -1.0 if self.facing == "down" else 1.0
        g[1], g[2], g[3] = a, self.cup_radius or 0.0, self.cup_depth
        return np.array([self.center[0], self.center[1], self.face_z]), g


@dataclass
class PackedWalls:
    """Structure-of-arrays form of the walls (see module docstring)."""

    kind: np.ndarray
    origin: np.ndarray
    geom: np.ndarray
    velocity: np.ndarray
    motion_kind: np.ndarray
    motion_table: np.ndarray
    servo: np.ndarray
    names: list


def pack_walls(walls: list[Wall]) -> PackedWalls:
    """Pack walls for the kernels; an empty list gives arrays with zero rows."""
    nw = len(walls)
    names = [w.name for w in walls]
    if len(set(names)) != nw:
        raise ValueError(f"wall names must be unique, got {names}")
    nseg = max([1] + [len(w.motion.segments) for w in walls if isinstance(w.motion, Prescribed)])
    kind = np.zeros(nw, np.int64)
    origin = np.zeros((nw, 3))
    geom = np.zeros((nw, 8))
    motion_kind = np.zeros(nw, np.int64)
    table = np.full((nw, nseg, 4), np.inf)
    table[:, :, 1:] = 0.0
    servo = np.zeros((nw, 6))
    for w, wall in enumerate(walls):
        kind[w] = wall.kind
        origin[w], geom[w] = wall.packed()
        if isinstance(wall.motion, Servo):
            motion_kind[w] = SERVO
            ax = np.asarray(wall.motion.axis, float)
            ax = ax / np.linalg.norm(ax)
            servo[w] = [wall.motion.target_force, wall.motion.max_speed, wall.motion.gain, *ax]
        else:
            motion_kind[w] = PRESCRIBED
            for s, (t0, vel) in enumerate(sorted(wall.motion.segments, key=lambda s: s[0])):
                table[w, s, 0] = t0
                table[w, s, 1:] = vel
    return PackedWalls(kind, origin, geom, np.zeros((nw, 3)), motion_kind, table, servo, names)
