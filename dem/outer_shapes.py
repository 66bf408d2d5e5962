"""Convex outer shapes of clusters: sphere, cylinder, cube, rhombohedron.

:class:`OuterShape` gives the volume, surface area and inradius of the shape, how far spheres
stick out of it (:meth:`OuterShape.excess`), the projection of centres into the shape eroded by
their radii (:meth:`OuterShape.project`) and uniform random centres inside it
(:meth:`OuterShape.sample`).  The cluster builders (:mod:`dem.clusters`,
:mod:`dem.multisphere_clusters`) pack primaries into it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["DEFAULT_CLUSTER_RADIUS", "SHAPES", "OuterShape"]

DEFAULT_CLUSTER_RADIUS = 0.4e-3  # [m], source study: cluster radius 0.4 mm
SHAPES = ("sphere", "cylinder", "cube", "rhombohedron")


@dataclass(frozen=True)
class OuterShape:
    """A convex outer shape centred on the origin.

    Parameters
    ----------
    kind : ``"sphere"`` (radius ``size``), ``"cylinder"`` (radius ``size``, axis z, height
        ``2 size aspect_ratio``), ``"cube"`` (edge ``size``, faces normal to x, y, z) or
        ``"rhombohedron"`` (edge ``size``; edge vectors a1 = a (1, 0, 0), a2 = a (cos t, sin t,
        0), a3 in z > 0, every pair at angle t = ``angle``; the solid is {sum s_i a_i,
        |s_i| <= 1/2}).
    size : [m].
    aspect_ratio : cylinder height / diameter [1].
    angle : rhombohedron edge angle [rad], in (0, 2 pi / 3).
    """

    kind: str = "sphere"
    size: float = DEFAULT_CLUSTER_RADIUS
    aspect_ratio: float = 1.0
    angle: float = math.pi / 3

    def __post_init__(self):
        if self.kind not in SHAPES:
            raise ValueError(f"shape must be one of {SHAPES}, got {self.kind!r}")
        if not self.size > 0:
            raise ValueError(f"outer_size must be > 0 [m], got {self.size!r}")
        if self.kind == "cylinder" and not self.aspect_ratio > 0:
            raise ValueError(f"aspect_ratio must be > 0, got {self.aspect_ratio!r}")
        if self.kind == "rhombohedron" and not 0 < self.angle < 2 * math.pi / 3:
            raise ValueError(f"angle must be in (0, 2 pi / 3) rad, got {self.angle!r}")

    def edges(self) -> np.ndarray:
        """(3, 3) edge vectors as columns [m] (cube and rhombohedron)."""
        a, t = self.size, (math.pi / 2 if self.kind == "cube" else self.angle)
        c, s = math.cos(t), math.sin(t)
        c3y = (c - c * c) / s
        return a * np.array([[1.0, c, c], [0.0, s, c3y], [0.0, 0.0, math.sqrt(1 - c * c - c3y * c3y)]])

    def _faces(self):
        """Unit face normals (3, 3) as rows and half distances between opposite faces (3,) [m]
        (computed once per shape: the relaxations call this every step)."""
        return self._face_table

    @cached_property
    def _face_table(self):
        e = self.edges()
        n = np.array([np.cross(e[:, (i + 1) % 3], e[:, (i + 2) % 3]) for i in range(3)])
        n /= np.linalg.norm(n, axis=1)[:, None]
        n.flags.writeable = False
        half = 0.5 * np.abs(np.einsum("ij,ji->i", n, e))
        half.flags.writeable = False
        return n, half

    @property
    def volume(self) -> float:
        """[m3]."""
        if self.kind == "sphere":
            return 4.0 / 3.0 * math.pi * self.size**3
        if self.kind == "cylinder":
            return math.pi * self.size**2 * 2 * self.size * self.aspect_ratio
        return abs(float(np.linalg.det(self.edges())))

    @property
    def surface_area(self) -> float:
        """[m2]."""
        r = self.size
        if self.kind == "sphere":
            return 4 * math.pi * r * r
        if self.kind == "cylinder":
            return 2 * math.pi * r * r + 2 * math.pi * r * 2 * r * self.aspect_ratio
        e = self.edges()
        return 2 * sum(np.linalg.norm(np.cross(e[:, i], e[:, (i + 1) % 3])) for i in range(3))

    @property
    def inradius(self) -> float:
        """Radius of the largest ball inside [m]."""
        if self.kind == "sphere":
            return self.size
        if self.kind == "cylinder":
            return self.size * min(1.0, self.aspect_ratio)
        return float(self._faces()[1].min())

    def excess(self, x, r) -> np.ndarray:
        """(n,) how far [m] spheres of centres x (n, 3) and radii r stick out (<= 0 inside)."""
        x, r = np.asarray(x, float), np.asarray(r, float)
        if self.kind == "sphere":
            return np.linalg.norm(x, axis=1) + r - self.size
        if self.kind == "cylinder":
            rad = np.hypot(x[:, 0], x[:, 1]) + r - self.size
            return np.maximum(rad, np.abs(x[:, 2]) + r - self.size * self.aspect_ratio)
        n, half = self._faces()
        return (np.abs(x @ n.T) + r[:, None] - half).max(axis=1)

    def project(self, x, r, passes: int = 60) -> np.ndarray:
        """Centres moved into the shape eroded by their radii (a copy, (n, 3) [m])."""
        x = np.array(x, float)
        r = np.asarray(r, float)
        if self.kind == "sphere":
            d = np.linalg.norm(x, axis=1)
            lim = self.size - r
            out = d > lim
            x[out] *= (lim[out] / d[out])[:, None]
            return x
        if self.kind == "cylinder":
            d = np.hypot(x[:, 0], x[:, 1])
            lim = self.size - r
            out = d > lim
            x[out, :2] *= (lim[out] / d[out])[:, None]
            hz = self.size * self.aspect_ratio - r
            x[:, 2] = np.clip(x[:, 2], -hz, hz)
            return x
        n, half = self._faces()
        lim = half[None, :] - r[:, None]
        for _ in range(passes):  # alternating projections on the three slabs (exact for a cube)
            for i in range(3):
                s = x @ n[i]
                over = np.abs(s) - lim[:, i]
                move = over > 0
                x[move] -= (np.sign(s[move]) * over[move])[:, None] * n[i]
            if np.all(np.abs(x @ n.T) <= lim * (1 + 1e-12) + 1e-15):
                break
        return x

    def sample(self, rng: np.random.Generator, r) -> np.ndarray:
        """(n,) uniform random centres [m] inside the shape eroded by the radii r (n,)."""
        r = np.asarray(r, float)
        out = np.empty((len(r), 3))
        todo = np.arange(len(r))
        for _ in range(1000):
            if self.kind == "rhombohedron" or self.kind == "cube":
                p = rng.uniform(-0.5, 0.5, (len(todo), 3)) @ self.edges().T
            else:
                h = self.size * (self.aspect_ratio if self.kind == "cylinder" else 1.0)
                p = rng.uniform(-1, 1, (len(todo), 3)) * [self.size, self.size, h]
            ok = self.excess(p, r[todo]) <= 0
            out[todo[ok]] = p[ok]
            todo = todo[~ok]
            if len(todo) == 0:
                return out
        raise ValueError("could not sample centres inside the shape (primaries too large)")
