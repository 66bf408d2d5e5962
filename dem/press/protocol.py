"""The full press protocol: fill -> compaction (with tabletability branches) -> unloading ->
ejection -> rest -> diametrical compression, any stage skippable, resumable after a crash.

Every finished stage leaves a checkpoint (``stage_<name>.nc``) and ``progress.json`` (results
and records so far) in the work folder, both written atomically; a rerun with the same folder
starts from the last finished stage.  Tabletability: during loading the state is saved at
each pressure of ``branch_pressures`` and each saved state goes through unloading, ejection,
rest and the hardness test on its own, so a pressure vs tensile-strength curve costs one
loading run plus short branches.
"""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .hardness import hardness_test
from .records import PressRecorder
from .snapshots import snapshot
from .stages import PressRun, ProtocolError, compact, eject, rest, settle, unload
from .tooling import Tooling

QUASI_STATIC_INERTIAL_NUMBER = 1e-3  # physics.md §6.2
SNAPSHOTS = ("filled", "peak", "ejected", "broken")  # the moments a snapshot can be taken
RATE_PARTICLE_STEPS = 2.0e6  # [particle-steps s-1 thread-1], benchmarks/bonded_compaction.py (EEPA + bonds)


@dataclass
class ProtocolSettings:
    """Stage settings (SI).  ``None`` for a stage's block skips it (``fill``, ``hardness``).

    fill: settle until KE < ``fill_energy_ratio`` x sum(m g d), at most ``fill_max_time`` [s].
    compaction: upper punch at ``compaction_speed`` [m s-1] to ``target_pressure`` [Pa] (upper
    punch force / face area) or ``target_thickness`` [m]; ``branch_pressures`` [Pa] below it.
    unloading at ``unloading_speed`` (default the compaction speed); ``dwell_time`` [s] at
    peak load before it; ejection at ``ejection_speed`` [m s-1] (``ejection_slide``: the bore
    slid along, in tablet thicknesses, None the whole die; :func:`~dem.press.stages.eject`);
    ``rest_time`` [s] after it;
    hardness: plate at ``plate_speed`` [m s-1] for at most ``max_plate_travel`` [m] (default
    D / 2), break at a ``break_drop`` fraction drop.  ``record_every``/``check_every`` [steps];
    ``chain_every`` [records]: force chains on every such record (0: never; records.py).
    ``snapshots``: which of the moments ``SNAPSHOTS`` (end of filling, peak load, after the rest,
    after the break) to keep.
    """

    fill: bool = True
    fill_energy_ratio: float = 1e-3
    fill_max_time: float = 0.1
    compaction_speed: float = 0.05
    target_pressure: float | None = None
    target_thickness: float | None = None
    branch_pressures: list = field(default_factory=list)
    unloading_speed: float | None = None
    dwell_time: float = 0.0
    ejection_speed: float = 0.1
    ejection_slide: float | None = None
    rest_time: float = 1e-3
    hardness: bool = True
    plate_speed: float = 0.0085
    max_plate_travel: float | None = None
    break_drop: float = 0.25
    record_every: int = 200
    chain_every: int = 1
    check_every: int = 20
    snapshots: tuple = SNAPSHOTS

    def validate(self, tool: Tooling) -> None:
        """ValueError naming the setting and its allowed range."""
        def need(ok, text):
            if not ok:
                raise ValueError(f"protocol.{text}")

        need((self.target_pressure is None) != (self.target_thickness is None),
             "compaction: give exactly one of target_pressure [Pa] and target_thickness [m]")
        need(self.target_pressure is None or self.target_pressure > 0, "target_pressure must be > 0 Pa")
        need(self.target_thickness is None or self.target_thickness > 0,
             "target_thickness must be > 0 m (the upper punch would go below the lower punch)")
        for p in self.branch_pressures:
            need(p > 0 and (self.target_pressure is None or p < self.target_pressure),
                 f"branch_pressures: {p!r} must be in (0, target_pressure) Pa")
        for name in ("compaction_speed", "ejection_speed", "plate_speed", "fill_max_time", "break_drop"):
            need(getattr(self, name) > 0, f"{name} must be > 0")
        need(self.break_drop < 1, "break_drop must be in (0, 1)")
        need(self.ejection_slide is None or self.ejection_slide > 0,
             "ejection_slide must be > 0 tablet thicknesses (or None: the whole die)")
        need(self.dwell_time >= 0 and self.rest_time >= 0, "dwell_time and rest_time must be >= 0 s")
        need(self.record_every >= 1 and self.check_every >= 1, "record_every and check_every must be >= 1")
        need(self.chain_every >= 0, "chain_every must be >= 0 (0: no force chains in the records)")
        bad = sorted(set(self.snapshots) - set(SNAPSHOTS))
        need(not bad, f"snapshots: {bad} not among {list(SNAPSHOTS)}")


def estimate_cost(sim, tool: Tooling, s: ProtocolSettings, rate: float = RATE_PARTICLE_STEPS) -> dict:
    """Upper-bound steps per stage and the expected wall time [s] at ``rate`` particle-steps
    per second per thread."""
    dt = sim.dt
    top = float((sim.positions[:, 2] + sim.radii).max())
    travel = top - (s.target_thickness or 0.4 * top)
    steps = {
        "fill": int(s.fill_max_time / dt) if s.fill else 0,
        "compaction": int(travel / (s.compaction_speed * dt)),
        "unloading": int(0.3 * travel / ((s.unloading_speed or s.compaction_speed) * dt)),
        "ejection": int(tool.die_height / (s.ejection_speed * dt)),
        "rest": int(s.rest_time / dt),
        "hardness": int((s.max_plate_travel or 0.25 * tool.diameter) / (s.plate_speed * dt)),
    }
    if not s.hardness:
        steps["hardness"] = 0
    branches = len(s.branch_pressures) + 1
    per_tablet = sum(steps[k] for k in ("unloading", "ejection", "rest", "hardness"))
    total = steps["fill"] + steps["compaction"] + branches * per_tablet
    return {"steps": steps, "branches": branches, "total_steps": total,
            "wall_time": total * sim.n / (rate * sim.threads)}  # fmt: skip


def _write_json(path: Path, data) -> None:
    tmp = path.with_suffix(path.suffix + f".tmp{os.getpid()}")
    # no indent: only then does json use its C encoder (the rows make this file megabytes)
    tmp.write_text(json.dumps(data, default=float))
    os.replace(tmp, path)


def _finish_tablet(run: PressRun, s: ProtocolSettings, h_min: float, label: str, snap=None) -> dict:
    """Unloading, ejection, rest and hardness of one tablet (a branch or the main run);
    ``snap(name, sim)`` takes snapshots (after rest: ``ejected``; after the break: ``broken``)."""
    out = {}
    if s.dwell_time > 0:
        run.advance(int(round(s.dwell_time / run.sim.dt)), "compaction")
    out.update(unload(run, s.unloading_speed or s.compaction_speed))
    out.update(eject(run, s.ejection_speed, slide=s.ejection_slide))
    out.update(rest(run, s.rest_time, h_min))
    if snap is not None:
        snap("ejected", run.sim)
    if s.hardness:
        try:
            h = hardness_test(run.sim, run.tooling, s.plate_speed, s.max_plate_travel, s.break_drop,
                              sample_every=run.check_every)  # fmt: skip
        except ProtocolError as err:
            out["hardness_error"] = f"{label}: {err}"
            curve = getattr(err, "curve", {})
            out["hardness_curve"] = {k: np.asarray(v).tolist() for k, v in curve.items()}
            return out
        out.update({k: h[k] for k in ("hardness", "tensile_strength", "peak_displacement", "crack_span")})
        if snap is not None:
            snap("broken", h["simulation"])
        out["hardness_curve"] = {k: h[k].tolist() for k in ("time", "displacement", "force", "intact_bonds")}
    return out


class Protocol:
    """Run :class:`ProtocolSettings` on a simulation in a tooling, in work folder ``work``."""

    def __init__(self, sim, tool: Tooling, settings: ProtocolSettings, species_names, work,
                 solid_volume=None, mean_diameter=None, cluster=None):  # fmt: skip
        settings.validate(tool)
        self.cluster = cluster
        self.settings, self.tool, self.work = settings, tool, Path(work)
        self.work.mkdir(parents=True, exist_ok=True)
        self.species_names = list(species_names)
        self.recorder_args = dict(solid_volume=solid_volume, mean_diameter=mean_diameter)
        self.progress = {"done": [], "results": {}, "branches": {}, "rows": [], "warnings": []}
        path = self.work / "progress.json"
        if path.exists():  # resume after the last finished stage
            self.progress = json.loads(path.read_text())
            # Rows past the last finished stage belong to a stage that was interrupted or
            # stopped (they were saved for the run file); that stage is redone from the start.
            kept = self.progress.get("rows_done", len(self.progress["rows"]) if self.progress["done"] else 0)
            self.progress["rows"] = self.progress["rows"][:kept]
            if self.progress["done"]:  # else nothing finished: start from the config's state
                sim = type(sim).load_checkpoint(self.work / f"stage_{self.progress['done'][-1]}.nc")
        self.run = self._press_run(sim)
        self.run.recorder.rows = list(self.progress["rows"])

    def snapshot(self, name: str, sim) -> None:
        """Write ``snapshot_<name>.nc`` (``dem.press.snapshots.snapshot``) atomically, if
        ``name`` is among the settings' snapshots."""
        if name not in self.settings.snapshots:
            return
        in_die = name != "broken"  # the hardness test turns the tablet
        ds = snapshot(sim, self.cluster, solid_volume=self.recorder_args["solid_volume"],
                      die_radius=self.tool.radius if in_die else None)  # fmt: skip
        path = self.work / f"snapshot_{name}.nc"
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        ds.to_netcdf(tmp)
        os.replace(tmp, path)

    def _press_run(self, sim) -> PressRun:
        rec = PressRecorder(sim, self.tool, self.species_names, chain_every=self.settings.chain_every,
                            **self.recorder_args)  # fmt: skip
        return PressRun(sim, self.tool, rec, self.settings.record_every, self.settings.check_every)

    def _done(self, stage: str, results: dict) -> None:
        now = time.perf_counter()
        self.progress.setdefault("wall_time", {})[stage] = now - self._clock
        self._clock = now
        # The checkpoint first: a stage counts as done (also for the progress file that
        # execute() writes when interrupted) only once its checkpoint exists.
        self.run.sim.save_checkpoint(self.work / f"stage_{stage}.nc")
        self.progress["results"].update(results)
        self.progress["done"].append(stage)
        self.progress["rows"] = self.run.recorder.rows
        self.progress["rows_done"] = len(self.run.recorder.rows)
        _write_json(self.work / "progress.json", self.progress)

    def execute(self) -> dict:
        """Run the remaining stages; returns the progress dict (results, branches, rows)."""
        s, run = self.settings, self.run
        done = self.progress["done"]
        self._clock = time.perf_counter()
        try:
            if "fill" not in done:
                res = settle(run, s.fill_energy_ratio, s.fill_max_time) if s.fill else {}
                self.snapshot("filled", run.sim)
                self._done("fill", res)
            if "compaction" not in done:
                res = self._compact()
                self.snapshot("peak", run.sim)
                self._done("compaction", res)
            if "tablet" not in done:
                res = _finish_tablet(run, s, self.progress["results"]["min_thickness"], "main",
                                     self.snapshot)  # fmt: skip
                self._done("tablet", res)
            for p in s.branch_pressures:
                key = f"{p:.6g}"
                if key not in self.progress["branches"]:
                    self.progress["branches"][key] = self._branch(p)
                    now = time.perf_counter()
                    self.progress.setdefault("wall_time", {})[f"branch {key}"] = now - self._clock
                    self._clock = now
                    _write_json(self.work / "progress.json", self.progress)
        finally:
            self.progress["rows"] = run.recorder.rows
            _write_json(self.work / "progress.json", self.progress)
        return self.progress

    def _compact(self) -> dict:
        s, run = self.settings, self.run
        area = self.tool.face_area

        def save(force):
            run.sim.save_checkpoint(self.work / f"branch_{force / area:.6g}.nc")

        res = compact(run, s.compaction_speed, target_thickness=s.target_thickness,
                      target_force=None if s.target_pressure is None else s.target_pressure * area,
                      save_forces=[p * area for p in s.branch_pressures], on_save=save)  # fmt: skip
        res["max_pressure"] = res["max_force"] / area
        rows = [r for r in run.recorder.rows if r["stage"] == 1 and np.isfinite(r["inertial_number"])
                and r["upper_punch_pressure"] > 0.01 * res["max_pressure"]]  # fmt: skip
        inertial = max((r["inertial_number"] for r in rows), default=math.nan)
        res["max_inertial_number"] = inertial
        if inertial > QUASI_STATIC_INERTIAL_NUMBER:
            msg = (f"compaction: inertial number up to {inertial:.2e} > {QUASI_STATIC_INERTIAL_NUMBER:g}: "
                   "not quasi-static; lower compaction_speed or the mass scaling")  # fmt: skip
            warnings.warn(msg, stacklevel=2)
            self.progress["warnings"].append(msg)
        return res

    def _branch(self, pressure: float) -> dict:
        """Unloading, ejection, rest and hardness from the state saved at ``pressure`` [Pa]."""
        sim = type(self.run.sim).load_checkpoint(self.work / f"branch_{pressure:.6g}.nc")
        branch = self._press_run(sim)
        h_min = branch.gap()
        res = {"max_pressure": branch.upper_force() / self.tool.face_area, "min_thickness": h_min,
               "branch_start_time": sim.time}  # fmt: skip
        res.update(_finish_tablet(branch, self.settings, h_min, f"branch {pressure:g} Pa"))
        res["rows"] = branch.recorder.rows
        return res


__all__ = ["Protocol", "ProtocolSettings", "estimate_cost", "asdict"]
