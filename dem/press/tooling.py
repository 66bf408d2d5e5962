"""Tablet tooling: a cylindrical die with a lower and an upper punch (flat or concave cup).

Geometry (SI): the die axis is z through (0, 0); the lower punch face (rim) sits at z = 0 and
faces up, the upper punch faces down.  A concave cup of radius of curvature ``cup_radius`` on
both punches gives a convex (biconvex) tablet with cup depth
``h = Rc - sqrt(Rc^2 - a^2)``, ``a = D / 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..materials import Interaction, Material
from ..walls import Cylinder, Prescribed, Punch

STEEL = Material("steel", 7800.0, 7.9e10, 0.3)

DIE, LOWER, UPPER = "die", "lower_punch", "upper_punch"


@dataclass(frozen=True)
class Tooling:
    """Die and punches.

    Parameters
    ----------
    diameter : die bore D [m].
    die_height : die length above the lower punch face [m] (its top is the ejection height).
    cup_radius : radius of curvature of both punch cups [m], None for flat faces; must be
        >= D / 2.
    material : tooling material; ``interactions`` per particle species name ("*": all).
    die_interactions : particle-die-wall overrides (die-wall friction etc.), default as
        ``interactions``.
    """

    diameter: float = 2e-3
    die_height: float = 6e-3
    cup_radius: float | None = None
    material: Material = STEEL
    interactions: dict | None = None
    die_interactions: dict | None = None

    def __post_init__(self):
        if not self.diameter > 0:
            raise ValueError(f"tooling diameter must be > 0 m, got {self.diameter!r}")
        if not self.die_height > 0:
            raise ValueError(f"tooling die_height must be > 0 m, got {self.die_height!r}")
        if self.cup_radius is not None and not self.cup_radius >= 0.5 * self.diameter:
            raise ValueError(f"tooling cup_radius must be >= diameter / 2 = {0.5 * self.diameter:g} m "
                             f"(a spherical cup over the face), got {self.cup_radius!r}")  # fmt: skip

    @property
    def radius(self) -> float:
        return 0.5 * self.diameter

    @property
    def cup_depth(self) -> float:
        """h [m] (0 for flat faces)."""
        if not self.cup_radius:
            return 0.0
        a = self.radius
        return self.cup_radius - math.sqrt(self.cup_radius**2 - a * a)

    @property
    def face_area(self) -> float:
        """Projected punch face area pi D^2 / 4 [m2] (pressure = force / this)."""
        return math.pi * self.radius**2

    def cavity_volume(self, rim_gap: float) -> float:
        """Volume between the punch faces [m3] when their rims are ``rim_gap`` apart:
        cylinder plus two spherical caps ``pi h (3 a^2 + h^2) / 6``."""
        h, a = self.cup_depth, self.radius
        return self.face_area * rim_gap + 2.0 * math.pi * h * (3 * a * a + h * h) / 6.0

    def walls(self, upper_face_z: float) -> list:
        """Die, lower punch (fixed at z = 0) and upper punch (rim at ``upper_face_z``, at rest)."""
        inter = dict(self.interactions or {})
        die_inter = dict(self.die_interactions if self.die_interactions is not None else inter)
        for v in (*inter.values(), *die_inter.values()):
            if not isinstance(v, Interaction):
                raise TypeError("tooling interactions must map species names to Interaction")
        die = Cylinder(DIE, self.material, die_inter, Prescribed.fixed(), radius=self.radius,
                       z_min=-self.cup_depth - self.radius, z_max=self.die_height)  # fmt: skip
        lower = Punch(LOWER, self.material, inter, Prescribed.fixed(), diameter=self.diameter,
                      face_z=0.0, facing="up", cup_radius=self.cup_radius)  # fmt: skip
        upper = Punch(UPPER, self.material, inter, Prescribed.fixed(), diameter=self.diameter,
                      face_z=float(upper_face_z), facing="down", cup_radius=self.cup_radius)  # fmt: skip
        return [die, lower, upper]
