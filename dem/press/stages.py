"""Press stages on a running :class:`~dem.simulation.Simulation` in a :class:`Tooling`:
settling after die filling, compaction (to a thickness, a force or a pressure), unloading,
ejection and rest.  Each stage records micromechanics every ``record_every`` steps through a
:class:`~dem.press.records.PressRecorder` and returns a small dict of its results (SI units).

A stage that cannot reach its goal raises :class:`ProtocolError` with what was reached; the
records made so far stay in the recorder (the protocol writes them before re-raising).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..walls import Prescribed
from .records import PressRecorder
from .tooling import DIE, LOWER, UPPER, Tooling


class ProtocolError(RuntimeError):
    """A protocol stage cannot do what its settings ask (the message says what was reached)."""


@dataclass
class PressRun:
    """A simulation in its tooling with its recorder.  ``record_every``: steps between records;
    ``check_every``: steps between checks of a stage's goal (force targets, contact loss)."""

    sim: object
    tooling: Tooling
    recorder: PressRecorder
    record_every: int = 200
    check_every: int = 20
    events: dict = field(default_factory=dict)

    def advance(self, n_steps: int, stage: str) -> None:
        """Run ``n_steps`` steps, recording on the global record grid (every ``record_every``
        steps of the run's step count)."""
        sim = self.sim
        target = sim.step + int(n_steps)
        while sim.step < target:
            nxt = min(target, (sim.step // self.record_every + 1) * self.record_every)
            sim.run(nxt - sim.step)
            if sim.step % self.record_every == 0:
                self.recorder.record(sim, stage)

    def upper_force(self) -> float:
        """Compressive force on the upper punch now [N]."""
        return float(self.sim.wall_force(UPPER)[2])

    def lower_force(self) -> float:
        return float(-self.sim.wall_force(LOWER)[2])

    def gap(self) -> float:
        """Rim gap between the punches [m]."""
        return float(self.sim.wall_position(UPPER)[2] - self.sim.wall_position(LOWER)[2])

    def move(self, name: str, vz: float) -> None:
        """Wall ``name`` moves along z at ``vz`` [m s-1] from now on."""
        self.sim.set_wall_motion(name, Prescribed.constant((0.0, 0.0, float(vz)), start=self.sim.time))


def bed_top(sim) -> float:
    """Highest particle surface [m]."""
    return float((sim.positions[:, 2] + sim.radii).max())


def settle(run: PressRun, energy_ratio: float = 1e-3, max_time: float = 0.05,
           chunk: int | None = None) -> dict:  # fmt: skip
    """Let the filled die settle under gravity until the kinetic energy is below
    ``energy_ratio`` x :func:`lift_energy` (the work of lifting every particle, or every rigid
    body, by its own diameter), and not before the highest particle could have fallen onto the
    lower punch (:func:`free_fall_time`): particles released at rest have little kinetic energy
    at first, and a bed that has not yet moved is not a settled one.

    Raises ProtocolError after ``max_time`` [s] of settling.
    """
    sim = run.sim
    g = float(np.linalg.norm(sim.gravity))
    if not g > 0:
        raise ProtocolError("settling needs gravity; set gravity > 0 m s-2 or skip the fill stage")
    scale = lift_energy(sim, g)
    t0 = sim.time
    t_fall = free_fall_time(sim, run.tooling, g)
    chunk = int(chunk or run.record_every)
    while True:
        run.advance(chunk, "fill")
        ke = sim.kinetic_energy()
        waited = sim.time - t0
        if ke < energy_ratio * scale and waited > 10 * chunk * sim.dt and waited >= t_fall:
            break
        if waited > max_time:
            raise ProtocolError(f"fill: kinetic energy {ke:.3e} J still above {energy_ratio:g} x "
                                f"{scale:.3e} J after {max_time:g} s of settling; raise "
                                "fill.max_time or lower the fill height")  # fmt: skip
    return {"settle_time": sim.time - t0, "bed_top": bed_top(sim)}


def lift_energy(sim, g: float) -> float:
    """Work [J] of lifting every particle by its own diameter against gravity ``g`` [m s-2]:
    sum m g d.  In a run of rigid bodies each body counts once, with its mass and the diameter
    of its bounding sphere about the centre of mass (the members carry the body's mass, so a sum
    over members would count a body once per member)."""
    bodies = getattr(sim, "bodies", None)
    if bodies is None or not bodies.n_bodies:
        return float((sim.masses * g * 2.0 * sim.radii).sum())
    reach = np.linalg.norm(bodies.member_offset, axis=1) + bodies.member_radius
    extent = np.zeros(bodies.n_bodies)
    np.maximum.at(extent, bodies.member_body, reach)
    return float((bodies.mass * g * 2.0 * extent).sum())


def free_fall_time(sim, tooling: Tooling, g: float) -> float:
    """Time [s] the highest particle needs to fall from rest onto the lower punch's deepest
    point under gravity ``g`` [m s-2] (0 when nothing is above it)."""
    floor = float(sim.wall_position(LOWER)[2]) - float(tooling.cup_depth)
    height = float((sim.positions[:, 2] - sim.radii).max()) - floor
    return math.sqrt(2.0 * height / g) if height > 0 else 0.0


def compact(run: PressRun, speed: float, target_thickness: float | None = None,
            target_force: float | None = None, save_forces=(), on_save=None,
            max_solid_fraction: float = 0.97) -> dict:  # fmt: skip
    """Move the upper punch down at ``speed`` [m s-1] (it first jumps to just above the bed) until
    the rim gap is ``target_thickness`` [m] or the upper punch force reaches ``target_force``
    [N].  On the way, ``on_save(force)`` is called once the force first reaches each value of
    ``save_forces`` [N] (tabletability branches; checked every ``check_every`` steps).

    Raises ProtocolError when the target thickness is at or below the lower punch, or the force
    target is unreachable (solid fraction above ``max_solid_fraction`` first).
    """
    sim, tool = run.sim, run.tooling
    if (target_thickness is None) == (target_force is None):
        raise ProtocolError("compaction needs exactly one of target_thickness and target_force")
    if not speed > 0:
        raise ProtocolError(f"compaction speed must be > 0 m/s, got {speed!r}")
    if target_thickness is not None and not target_thickness > 0:
        raise ProtocolError(f"compaction target_thickness {target_thickness!r} m puts the upper punch at "
                            "or below the lower punch (must be > 0 m)")  # fmt: skip
    zl = float(sim.wall_position(LOWER)[2])
    top = bed_top(sim)
    start = top + 0.5 * float(sim.radii.min())
    if target_thickness is not None and zl + target_thickness >= start:
        raise ProtocolError(f"compaction target_thickness {target_thickness:g} m is above the bed "
                            f"({start - zl:g} m high): nothing to compact")  # fmt: skip
    if run.upper_force() == 0.0 and run.gap() > start - zl:
        sim.set_wall_position(UPPER, (0.0, 0.0, start))
    run.move(UPPER, -speed)
    pending = sorted(float(f) for f in save_forces)
    peak = 0.0
    while True:
        if target_thickness is not None:
            left = int(round((run.gap() - target_thickness) / (speed * sim.dt)))
            if left <= 0:
                break
            n = min(left, run.check_every)
        else:
            n = run.check_every
        run.advance(n, "compaction")
        f = run.upper_force()
        peak = max(peak, f)
        while pending and f >= pending[0]:
            if on_save is not None:
                on_save(pending[0])
            pending.pop(0)
        if target_force is not None and f >= target_force:
            break
        phi = float(run.recorder.solid_volume.sum()) / tool.cavity_volume(run.gap())
        if phi > max_solid_fraction:
            raise ProtocolError(f"compaction: solid fraction {phi:.3f} reached at {f:.4g} N, below the "
                                f"target force {target_force or peak:.4g} N (unreachable: lower the "
                                "target pressure or use stiffer/softer particles)")  # fmt: skip
    run.move(UPPER, 0.0)
    res = {"max_force": run.upper_force(), "min_thickness": run.gap(), "end_time": sim.time,
           "unsaved_forces": pending}  # fmt: skip
    run.events["compaction_end"] = sim.time
    return res


def unload(run: PressRun, speed: float, max_travel: float | None = None) -> dict:
    """Lift the upper punch at ``speed`` [m s-1] until it has no contact left; the rim gap then
    gives the in-die elastic recovery ``(H_release - H_min) / H_min``.  ``max_travel`` [m]
    (default half the overall tablet thickness plus two particle radii) before giving up."""
    sim = run.sim
    h_min = run.gap()
    default = 0.5 * (h_min + 2.0 * run.tooling.cup_depth) + 2.0 * float(sim.radii.max())
    max_travel = float(max_travel or default)
    run.move(UPPER, speed)
    up = run.sim.wall_names.index(UPPER)
    nw = len(sim.walls)
    while True:
        run.advance(run.check_every, "unloading")
        if not sim.wall_flag[up::nw][: sim.n].any():
            break
        if run.gap() - h_min > max_travel:
            raise ProtocolError(f"unloading: the upper punch still touches the tablet after "
                                f"{max_travel:g} m of travel (adhesion to the punch?)")  # fmt: skip
    h_rel = run.gap()
    run.move(UPPER, 0.0)
    run.events["unloading_end"] = sim.time
    return {"release_thickness": h_rel, "in_die_elastic_recovery": (h_rel - h_min) / h_min}


def tablet_extent(sim, tool: Tooling) -> dict:
    """Overall thickness, band (rim) thickness and diameter of the particles' envelope [m]."""
    z = sim.positions[:, 2]
    t = float((z + sim.radii).max() - (z - sim.radii).min())
    d = 2.0 * float((np.hypot(sim.positions[:, 0], sim.positions[:, 1]) + sim.radii).max())
    return {"thickness": t, "band_thickness": max(t - 2.0 * tool.cup_depth, 0.0), "diameter": d}


def eject(run: PressRun, speed: float, clearance: float | None = None, slide: float | None = None) -> dict:
    """Move the upper punch clear, then push the tablet out with the lower punch at ``speed``
    [m s-1] until its rim is ``clearance`` [m] above the die top; records the ejection force
    (largest lower punch force) [N].

    ``slide`` [1]: the length of bore the tablet slides along before its top leaves the die, in
    tablet thicknesses; None: all of it (from where compaction left the tablet to the die top).
    With a value the die is first moved down (its top to ``slide`` thicknesses above the
    tablet's top), which cuts out the rest of the slide: the bore is the same all along its
    length, so the tablet keeps its state, its wall contacts and their history, and the
    breakaway and the exit are simulated as before; it saves the steps of that slide
    (calibration-scale dies are several tablets tall to hold the loose fill).  What the slide
    itself does to the tablet is left out: a weak calibration tablet (0.025 MPa) that the full
    slide damaged came out nearly twice as strong (README.md, "Press runs"), so it is off by
    default.
    """
    sim, tool = run.sim, run.tooling
    clearance = float(clearance if clearance is not None else 2.0 * sim.radii.max())
    top = bed_top(sim)
    die_top = tool.die_height + float(sim.wall_position(DIE)[2])
    if slide is not None:
        ext = tablet_extent(sim, tool)
        shift = die_top - (top + float(slide) * ext["thickness"])
        if shift > 0.0:
            sim.set_wall_position(DIE, sim.wall_position(DIE) - (0.0, 0.0, shift))
            die_top -= shift
    sim.set_wall_position(UPPER, (0.0, 0.0, max(float(sim.wall_position(UPPER)[2]), top)
                                  + tool.die_height + 10 * clearance))  # fmt: skip
    run.move(LOWER, speed)
    goal = die_top + clearance
    peak = 0.0
    while float(sim.wall_position(LOWER)[2]) < goal:
        left = int(math.ceil((goal - float(sim.wall_position(LOWER)[2])) / (speed * sim.dt)))
        run.advance(max(min(run.check_every, left), 1), "ejection")
        peak = max(peak, run.lower_force())
    run.move(LOWER, 0.0)
    run.events["ejection_end"] = sim.time
    return {"ejection_force": peak}


def rest(run: PressRun, duration: float, h_min: float) -> dict:
    """Let the ejected tablet rest for ``duration`` [s]; out-of-die elastic recovery of the
    overall thickness relative to the thickness at peak load ``h_min`` + 2 cup depths, and the
    radial recovery against the die bore."""
    sim, tool = run.sim, run.tooling
    run.advance(max(int(round(duration / sim.dt)), 1), "rest")
    ext = tablet_extent(sim, tool)
    t_min = h_min + 2.0 * tool.cup_depth
    run.events["rest_end"] = sim.time
    return {**{f"tablet_{k}": v for k, v in ext.items()},
            "out_of_die_elastic_recovery": (ext["thickness"] - t_min) / t_min,
            "radial_elastic_recovery": (ext["diameter"] - tool.diameter) / tool.diameter}  # fmt: skip
