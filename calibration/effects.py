"""The candidate physical effects of the discrepancy workflow, as switches of a press run config.

Each effect is off in the base model (strength 0) and switched on by setting fields of a run
config (:func:`calibration.dem_config.point_config` target paths) from one strength value:

=========================  ========  =====================================================
effect                     units     what the strength sets
=========================  ========  =====================================================
``wall_friction``          1         sliding friction of every species on the die wall
                                     (``press.tooling.die_interactions.*.static_friction``);
                                     the punches keep theirs
``rolling_resistance``     1         rolling friction between particles
                                     (``species.*.interaction.rolling_friction``)
``adhesion``               J/m2      EEPA surface energy between particles (``species.*
                                     .interaction.surface_energy``): the part of the adhesion
                                     that grows with the plastic contact area (f_min = f0 -
                                     1.5 pi dgamma a_p); it acts only where ``plasticity`` is
                                     on; the tooling keeps zero (``pinned``)
``plasticity``             1         EEPA plasticity ratio lambda_p (off: elastic unloading
                                     along the loading curve)
``bond_strength_scatter``  1         coefficient of variation of the critical bond
                                     stresses (Weibull, mean kept; sets
                                     ``particles.bonds.weibull_modulus``)
=========================  ========  =====================================================

The base model's constant EEPA pull-off force f0 is a calibrated parameter, not an effect: a
bonded-granule tablet without any adhesion between granules has no strength at all.  ``rate``
(strain-rate dependence) is in the library as untestable: the engine has no rate-dependent
contact law, and telling it apart needs data at two punch speeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from scipy.optimize import brentq
from scipy.special import gamma

__all__ = ["EFFECTS", "Effect", "effect_values", "off_values", "parse_effects", "weibull_modulus_for_cv"]


@dataclass(frozen=True)
class Effect:
    """One switchable effect: its config targets, the allowed strength range ``[0, upper]``
    (units ``units``), the finite probe step of the fingerprint runs, and the observables
    (discrepancy layout names) that separate it from the base parameters."""

    name: str
    units: str
    upper: float
    probe: float
    targets: tuple[str, ...]
    description: str
    separating: tuple[str, ...] = ()
    kind: str = "mean"  # "variance": acts on the replicate scatter (bond_strength_scatter)
    testable: bool = True
    extra: dict = field(default_factory=dict)
    # {target path: SI value} set with the switch at any strength (0 included): the tooling's
    # own value of a field the effect sets on the particles
    pinned: dict = field(default_factory=dict)


# Probe steps.  Rolling resistance and bond-strength scatter respond non-linearly (tiny scale,
# 2026-12-20: the model's response at 0.5 was 0.20 times its response at 0.2, at 0.8 0.77 times
# that at 0.4), so their one-step MDEs are too optimistic at larger strengths.  Probing them at
# the tops of their ranges made the tiny Tier-B MDEs honest with 6 probe seeds, but at the micro
# scale with 3 seeds it named rolling resistance on 2 of 4 no-effect data sets (0 of 4 with
# 0.2), so the defaults stay; a setup's ``probe:`` can set them (README.md, Tier-B).
# Adhesion is probed with plasticity on at plasticity's step (calibration.discrepancy_runs.NEEDS)
# and at 0.4 J/m2.  Until the tooling pin below (2026-12-25, session 15) the punches took the
# particles' surface energy, and in the base model's frictionless die a cohesive tablet could
# stay on the rising upper punch, which stopped the run (tiny scale: with plasticity 0.5, 2 of
# 4 probe runs at 0.8 J/m2, 1 of 4 at 0.4; data runs at 1.0 J/m2).  With the pin, 8 of 8 probe
# runs at 0.4 (plasticity 0.5 and 0.85) and 6 of 6 data runs at 0.6 and 1.2 finished.
# The tooling (punches, die wall, tester plates) keeps zero surface energy: the powder's
# cohesion is the effect, not the punch face's (a coating property).  Tools list only some
# fields and take the species' own for the rest, so without the pin every punch contact got
# the particles' surface energy and a cohesive tablet rode the rising upper punch.
TOOLING_SURFACE_ENERGY = {"press.tooling.interactions.*.surface_energy": 0.0,
                          "press.tooling.die_interactions.*.surface_energy": 0.0}  # fmt: skip

EFFECTS: dict[str, Effect] = {
    e.name: e
    for e in (
        Effect("wall_friction", "1", 0.8, 0.3, ("press.tooling.die_interactions.*.static_friction",),
               "particle-die wall sliding friction", separating=("transmission",)),
        Effect("rolling_resistance", "1", 0.5, 0.2, ("species.*.interaction.rolling_friction",),
               "particle-particle rolling friction (constant torque)", separating=("loading_S1",)),
        Effect("adhesion", "J/m2", 2.0, 0.4, ("species.*.interaction.surface_energy",),
               "EEPA surface energy (adhesion growing with the plastic contact area)",
               separating=("unloading", "strength"), pinned=TOOLING_SURFACE_ENERGY),
        Effect("plasticity", "1", 0.9, 0.5, ("species.*.interaction.plasticity_ratio",),
               "EEPA plasticity ratio (off: elastic unloading)", separating=("unloading",)),
        Effect("bond_strength_scatter", "1", 0.8, 0.4, ("particles.bonds.weibull_modulus",),
               "coefficient of variation of the critical bond stresses (Weibull)",
               separating=("strength_scatter",), kind="variance"),
        Effect("rate", "s", 0.0, 0.0, (), "strain-rate dependence of the contact forces",
               separating=("second_speed",), testable=False),
    )
}  # fmt: skip


def weibull_modulus_for_cv(cv: float) -> float:
    """The Weibull modulus m whose coefficient of variation sqrt(G(1+2/m)/G(1+1/m)^2 - 1) is
    ``cv`` (0.01 <= cv <= 2)."""
    if not 0.01 <= cv <= 2.0:
        raise ValueError(f"bond_strength_scatter: coefficient of variation {cv} outside [0.01, 2]")

    def f(m):
        return math.sqrt(gamma(1 + 2 / m) / gamma(1 + 1 / m) ** 2 - 1) - cv

    return float(brentq(f, 0.3, 500.0, xtol=1e-10))


def effect_values(strengths: dict[str, float]) -> dict[str, float]:
    """``{target path: SI value}`` that switch on ``{effect: strength}`` (strength 0 = off:
    the field is set to its off value, so a template's own value never leaks in)."""
    out: dict[str, float] = {}
    for name, s in strengths.items():
        e = _effect(name)
        if not e.testable:
            raise ValueError(f"effect '{name}' has no switch in the engine ({e.description}); "
                             f"it is listed as untestable")  # fmt: skip
        if not (0.0 <= float(s) <= e.upper):
            raise ValueError(f"effect '{name}': strength {s} outside the allowed range "
                             f"[0, {e.upper}] {e.units}")  # fmt: skip
        out.update(e.pinned)
        for t in e.targets:
            if name == "bond_strength_scatter":
                if s > 0:
                    out[t] = weibull_modulus_for_cv(float(s))
            else:
                out[t] = float(s)
    return out


def off_values() -> dict[str, float]:
    """The base model: every effect with a switch at strength 0 (a template must not set a
    ``weibull_modulus`` of its own: that switch is off by its absence)."""
    return effect_values({n: 0.0 for n, e in EFFECTS.items() if e.testable})


def parse_effects(items) -> dict[str, float]:
    """``["wall_friction=0.3", ...]`` (CLI ``--effect``) -> ``{name: strength}``; errors name
    the item and the known effects with their ranges."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, value = str(item).partition("=")
        name = name.strip()
        if not sep:
            raise ValueError(f"--effect {item!r}: expected NAME=VALUE")
        _effect(name)
        try:
            out[name] = float(value)
        except ValueError:
            raise ValueError(f"--effect {item!r}: '{value}' is not a number") from None
    effect_values(out)  # range checks
    return out


def _effect(name: str) -> Effect:
    if name not in EFFECTS:
        known = ", ".join(f"{e.name} [0, {e.upper}] {e.units}" for e in EFFECTS.values() if e.testable)
        raise ValueError(f"unknown effect '{name}' (known: {known})")
    return EFFECTS[name]
