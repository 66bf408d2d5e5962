"""The ``press`` block of a run config: tooling, scaling and the protocol stages (see
:mod:`dem.press.protocol`).  With a ``press`` block the run is a press run (``tabletdem press``):
``geometry``, ``duration`` and ``steps`` are not used (the tooling is the geometry, the stages
set the length).

Keys (every dimensional value with its unit)
--------------------------------------------
=========================  ===================================================  ===========
key                        meaning, range                                       default
=========================  ===================================================  ===========
mass_scaling               s >= 1: every species density times s (quasi-static  1
                           mass scaling, physics §6.2: dt grows as sqrt(s), the
                           inertial number is reported and warned about)
tooling.diameter           die bore, length > 0                                 required
tooling.die_height         die length above the lower punch face, length > 0    required
tooling.cup_radius         concave punch cups (convex tablets), >= diameter/2   flat faces
tooling.material           material block or species name                       steel
tooling.interactions       ``{species | '*': {fields}}`` on the punches         species' own
tooling.die_interactions   the same on the die wall (die-wall friction)         interactions
fill                       false (skip) or ``{energy_ratio: (0, 1), max_time}``  1e-3, 0.1 s
compaction.speed           upper punch speed, velocity > 0                      required
compaction.target_pressure pressure > 0 (upper punch force / face area), or     one of the
compaction.target_thickness  rim gap, length > 0                                two
compaction.branch_pressures  list of pressures below the target: tabletability  []
unloading.speed            velocity > 0                                         compaction
unloading.dwell_time       time >= 0 at peak load before unloading              0 s
ejection.speed             velocity > 0                                         0.1 m/s
ejection.slide             bore the tablet slides along before it leaves the    whole die
                           die, in tablet thicknesses, > 0 (the die is moved
                           down first: dem.press.stages.eject)
rest.time                  time >= 0 after ejection                             1 ms
hardness                   false (skip) or ``{plate_speed, max_travel,          0.0085 m/s,
                           break_drop: (0, 1)}``                                D/2, 0.25
record_interval            time between records, >= time_step                   200 steps
force_chain_interval       time between the records that carry the force chains every record
                           (the costliest record field; NaN on the others),
                           >= 0 (0: none), rounded to whole records
check_every                steps between checks of a stage's goal, int >= 1     20
snapshots                  list of filled | peak | ejected | broken             all four
=========================  ===================================================  ===========
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .config_fields import INF, _Block
from .config_geometry import wall_interactions
from .config_species import _material, _species_ref
from .press.protocol import SNAPSHOTS, ProtocolSettings
from .press.tooling import STEEL, Tooling
from .units import ConfigError

PRESS_KEYS = ("mass_scaling", "tooling", "fill", "compaction", "unloading", "ejection", "rest", "hardness",
              "record_interval", "force_chain_interval", "check_every", "snapshots")  # fmt: skip
TOOLING_KEYS = ("diameter", "die_height", "cup_radius", "material", "interactions", "die_interactions")
_POS = (0.0, INF, False, False)


@dataclass
class PressSpec:
    """A press block: ``tooling``, ``settings`` (record and force-chain intervals still as times
    [s] until the time step is known), ``mass_scaling`` [1]."""

    tooling: Tooling
    settings: ProtocolSettings
    mass_scaling: float
    record_interval: float | None
    chain_interval: float | None = None

    def settings_for(self, dt: float) -> ProtocolSettings:
        """The settings with ``record_every`` [steps] and ``chain_every`` [records] for time step
        ``dt`` [s]."""
        every = self.settings.record_every
        if self.record_interval is not None:
            every = max(1, round(self.record_interval / dt))
        chains = self.settings.chain_every
        if self.chain_interval is not None:
            chains = 0 if self.chain_interval == 0 else max(1, round(self.chain_interval / (every * dt)))
        return replace(self.settings, record_every=every, chain_every=chains)


def scale_masses(mats, s: float):
    """Species with densities times ``s``."""
    return [replace(m, density=m.density * s) for m in mats]


def _tooling(pb: _Block, mats, models) -> Tooling:
    tb = _Block(pb.raw("tooling"), pb.sub("tooling"), TOOLING_KEYS)
    d = tb.quantity("diameter", "length", rng=_POS, unit="m")
    mat = tb.raw("material", None)
    if mat is None:
        material = STEEL
    elif isinstance(mat, str):
        material = mats[_species_ref(mat, tb.sub("material"), [m.name for m in mats])]
    else:
        material = _material(mat, tb.sub("material"), "tooling", models, with_interaction=False)
    inter = wall_interactions(tb, "interactions", mats, models)
    die = wall_interactions(tb, "die_interactions", mats, models) if tb.has("die_interactions") else None
    return Tooling(diameter=d, die_height=tb.quantity("die_height", "length", rng=_POS, unit="m"),
                   cup_radius=tb.quantity("cup_radius", "length", None, rng=(0.5 * d, INF, True, False),
                                          unit="m"),
                   material=material, interactions=inter, die_interactions=die)  # fmt: skip


def _optional_block(pb: _Block, key: str, keys):
    """``None`` for ``false``, else the sub-block (``{}`` when absent)."""
    raw = pb.raw(key, {})
    if raw is False:
        return None
    if raw is True:
        raw = {}
    return _Block(raw, pb.sub(key), keys)


def press_block(raw, mats, models) -> PressSpec:
    """Parse and validate ``press`` (the module docstring); ConfigError names the field."""
    pb = _Block(raw, "press", PRESS_KEYS)
    tool = _tooling(pb, mats, models)
    s = ProtocolSettings()
    fb = _optional_block(pb, "fill", ("energy_ratio", "max_time"))
    if fb is None:
        s.fill = False
    else:
        s.fill_energy_ratio = fb.number("energy_ratio", s.fill_energy_ratio, rng=(0.0, 1.0, False, False))
        s.fill_max_time = fb.quantity("max_time", "time", s.fill_max_time, rng=_POS, unit="s")
    cb = _Block(pb.raw("compaction"), pb.sub("compaction"),
                ("speed", "target_pressure", "target_thickness", "branch_pressures"))  # fmt: skip
    s.compaction_speed = cb.quantity("speed", "velocity", rng=_POS, unit="m/s")
    if cb.has("target_pressure") == cb.has("target_thickness"):
        raise ConfigError(f"'{cb.path}': give exactly one of 'target_pressure' (pressure > 0) and "
                          "'target_thickness' (length > 0, the final rim gap)",
                          cb.sub("target_pressure"))  # fmt: skip
    s.target_pressure = cb.quantity("target_pressure", "pressure", None, rng=_POS, unit="Pa")
    s.target_thickness = cb.quantity("target_thickness", "length", None, rng=_POS, unit="m")
    top = s.target_pressure if s.target_pressure is not None else INF
    branches = []
    for path, item in cb.items("branch_pressures", []):
        bb = _Block({"p": item}, path, ("p",))
        branches.append(bb.quantity("p", "pressure", rng=(0.0, top, False, False), unit="Pa"))
    if branches and s.target_pressure is None:
        raise ConfigError(f"field '{cb.sub('branch_pressures')}' needs a target_pressure",
                          cb.sub("branch_pressures"))  # fmt: skip
    s.branch_pressures = sorted(branches)
    ub = _Block(pb.raw("unloading", {}), pb.sub("unloading"), ("speed", "dwell_time"))
    s.unloading_speed = ub.quantity("speed", "velocity", None, rng=_POS, unit="m/s")
    s.dwell_time = ub.quantity("dwell_time", "time", 0.0, rng=(0.0, INF, True, False), unit="s")
    eb = _Block(pb.raw("ejection", {}), pb.sub("ejection"), ("speed", "slide"))
    s.ejection_speed = eb.quantity("speed", "velocity", s.ejection_speed, rng=_POS, unit="m/s")
    s.ejection_slide = eb.number("slide", None, rng=_POS)
    rb = _Block(pb.raw("rest", {}), pb.sub("rest"), ("time",))
    s.rest_time = rb.quantity("time", "time", s.rest_time, rng=(0.0, INF, True, False), unit="s")
    hb = _optional_block(pb, "hardness", ("plate_speed", "max_travel", "break_drop"))
    if hb is None:
        s.hardness = False
    else:
        s.plate_speed = hb.quantity("plate_speed", "velocity", s.plate_speed, rng=_POS, unit="m/s")
        s.max_plate_travel = hb.quantity("max_travel", "length", None, rng=_POS, unit="m")
        s.break_drop = hb.number("break_drop", s.break_drop, rng=(0.0, 1.0, False, False))
    s.check_every = pb.integer("check_every", s.check_every, lo=1)
    names = []
    for path, item in pb.items("snapshots", list(SNAPSHOTS)):
        if item not in SNAPSHOTS:
            raise ConfigError(f"field '{path}' = {item!r} must be one of: {', '.join(SNAPSHOTS)}", path)
        names.append(item)
    s.snapshots = tuple(names)
    interval = pb.quantity("record_interval", "time", None, rng=_POS, unit="s")
    chains = pb.quantity("force_chain_interval", "time", None, rng=(0.0, INF, True, False), unit="s")
    scaling = pb.number("mass_scaling", 1.0, rng=(1.0, INF, True, False))
    return PressSpec(tool, s, scaling, interval, chains)


def check_fill(x, r, tool: Tooling, where: str = "particles") -> float:
    """Particles must start inside the die bore above the lower punch; returns the height of the
    upper punch rim [m] for the start (just above the highest particle)."""
    rr = np.hypot(x[:, 0], x[:, 1]) + r
    if np.any(rr > tool.radius * (1 + 1e-9)):
        k = int(np.argmax(rr))
        raise ConfigError(f"particle {k} reaches {rr[k]:.4g} m from the die axis, outside the die "
                          f"bore (radius {tool.radius:.4g} m): place the particles inside "
                          "press.tooling.diameter / 2", where)  # fmt: skip
    low = x[:, 2] - r
    if np.any(low < -1e-12 * tool.diameter):
        k = int(np.argmin(low))
        raise ConfigError(f"particle {k} reaches z = {low[k]:.4g} m, below the lower punch rim (z = 0)",
                          where)  # fmt: skip
    top = float((x[:, 2] + r).max())
    if top >= tool.die_height:
        raise ConfigError(f"the fill reaches z = {top:.4g} m, above the die top (press.tooling."
                          f"die_height = {tool.die_height:.4g} m)", "press.tooling.die_height")  # fmt: skip
    return top + 0.5 * float(r.min())
