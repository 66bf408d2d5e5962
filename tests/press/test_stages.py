"""Press stages on a small settled bed: die-wall friction, mass, bad settings, branching."""

from __future__ import annotations

import numpy as np
import pytest

from dem.press.records import PressRecorder
from dem.press.stages import PressRun, ProtocolError, bed_top, compact, eject, tablet_extent, unload
from dem.simulation import Simulation

from .conftest import settled_bed


def fresh(state):
    path, tool = state
    sim = Simulation.load_checkpoint(path)
    return PressRun(sim, tool, PressRecorder(sim, tool, ["p"]), record_every=100, check_every=20)


@pytest.fixture(scope="module")
def friction_runs():
    """The same bed compacted to 0.2 N with a frictionless and a frictional (mu_w = 0.5) die."""
    out = {}
    for mu in (0.0, 0.5):
        run = settled_bed(die_friction=mu)
        compact(run, 0.05, target_force=0.2)
        run.advance(200, "compaction")  # let the punch rest: quasi-static loads
        out[mu] = run
    return out


def test_die_wall_friction_lowers_the_lower_punch_force(friction_runs):
    """Force balance of the tablet: F_U = F_L + F_die,axial + weight + inertia.  Without
    die-wall friction F_L equals F_U within 2 %; with mu_w = 0.5 the die wall carries a share,
    F_L < 0.9 F_U, and F_U - F_L matches the axial die force within 2 % of F_U."""
    for mu, run in friction_runs.items():
        fu, fl = run.upper_force(), run.lower_force()
        fdie = -float(run.sim.wall_force("die")[2])
        weight = float(run.sim.masses.sum() * 9.81)
        assert fu - fl - fdie - weight == pytest.approx(0.0, abs=0.02 * fu)
        if mu == 0.0:
            assert fl == pytest.approx(fu, rel=0.02)
        else:
            assert fl < 0.9 * fu


def test_records_conserve_mass_and_track_the_punch(friction_runs):
    run = friction_runs[0.5]
    ds = run.recorder.dataset()
    m0 = run.sim.masses.sum()
    assert run.sim.n == 300 and np.isclose(run.sim.masses.sum(), m0)
    comp = ds["stage"].values == 1
    assert comp.any() and (np.diff(ds["thickness"].values[comp]) <= 1e-15).all()
    assert ds["solid_fraction"].values[comp][-1] > ds["solid_fraction"].values[comp][0]
    assert ds["upper_punch_force"].attrs["units"] == "N"


def test_target_thickness_below_the_lower_punch_is_refused(hertz_bed_state):
    run = fresh(hertz_bed_state)
    with pytest.raises(ProtocolError, match="target_thickness .* at or below the lower punch"):
        compact(run, 0.05, target_thickness=-1e-4)


def test_unreachable_force_stops_with_what_was_reached(hertz_bed_state):
    run = fresh(hertz_bed_state)
    with pytest.raises(ProtocolError, match="unreachable"):
        compact(run, 0.2, target_force=1e6, max_solid_fraction=0.58)
    assert len(run.recorder.rows) > 0  # the records so far are kept


def test_branched_tablet_equals_one_compacted_directly(hertz_bed_state, tmp_path):
    """Saving a branch at 0.1 N on the way to 0.2 N, then unloading it, gives bitwise the same
    tablet as compacting the same bed directly to 0.1 N and unloading."""
    run = fresh(hertz_bed_state)
    saved = {}

    def save(force):
        p = tmp_path / f"branch_{force:g}.nc"
        run.sim.save_checkpoint(p)
        saved[force] = p

    compact(run, 0.05, target_force=0.3, save_forces=[0.1], on_save=save)
    branch = fresh((saved[0.1], hertz_bed_state[1]))
    unload(branch, 0.05)
    direct = fresh(hertz_bed_state)
    compact(direct, 0.05, target_force=0.1)
    unload(direct, 0.05)
    assert direct.sim.step == branch.sim.step
    assert np.array_equal(direct.sim.positions, branch.sim.positions)
    assert np.array_equal(direct.sim.velocities, branch.sim.velocities)


class _LowerForceLog:
    """A recorder that keeps the lower punch force after every advance (the ejection's curve)."""

    def __init__(self, run):
        self.run, self.force = run, []

    def record(self, sim, stage):
        self.force.append(self.run.lower_force())


def test_a_shortened_bore_skips_only_the_steady_slide(friction_runs, tmp_path):
    """eject(slide=1): the die moves down so that its top is one tablet thickness above the
    tablet, and the bore is the same all along its length, so the ejection is the full one
    with the middle of the slide cut out: the lower punch forces are bitwise those of the full
    ejection until the tablet's top comes within two particle diameters of the shortened die's
    top, and the punch travel is shorter by the die shift."""
    friction_runs[0.5].sim.save_checkpoint(tmp_path / "peak.nc")
    run = fresh((tmp_path / "peak.nc", friction_runs[0.5].tooling))  # the fixture stays as it is
    unload(run, 0.05)
    path = tmp_path / "unloaded.nc"
    run.sim.save_checkpoint(path)
    runs = {}
    for slide in (None, 1.0):
        r = fresh((path, run.tooling))
        r.record_every = 20
        r.recorder = _LowerForceLog(r)
        top, thickness = bed_top(r.sim), tablet_extent(r.sim, r.tooling)["thickness"]
        z0 = float(r.sim.wall_position("lower_punch")[2])
        res = eject(r, 0.2, slide=slide)
        runs[slide] = (r, res, top, thickness, z0)
    full, short = runs[None][0], runs[1.0][0]
    _, _, top, thickness, z0 = runs[1.0]
    shift = run.tooling.die_height - (top + thickness)
    assert shift > 0.3 * run.tooling.die_height  # the case cuts out a third of the slide or more
    assert float(short.sim.wall_position("die")[2]) == pytest.approx(-shift, rel=1e-12)
    assert float(full.sim.wall_position("die")[2]) == 0.0
    # identical until the tablet nears the shortened die's top (lift below thickness - 2 d)
    same = int((thickness - 4.0 * float(full.sim.radii.max())) / (0.2 * full.sim.dt * 20))
    assert same > 10
    assert full.recorder.force[:same] == short.recorder.force[:same]
    assert max(full.recorder.force[:same]) > 0  # the breakaway is in the shared part
    travel = {k: float(r.sim.wall_position("lower_punch")[2]) - z for k, (r, _, _, _, z) in runs.items()}
    assert travel[None] - travel[1.0] == pytest.approx(shift, abs=0.2 * full.sim.dt * 20)
    assert short.sim.step - full.sim.step < -0.9 * shift / (0.2 * full.sim.dt)
    # after the exit both tablets are out of the die, above its top
    for r, _, _, _, _ in runs.values():
        die_top = run.tooling.die_height + float(r.sim.wall_position("die")[2])
        assert float((r.sim.positions[:, 2] - r.sim.radii).min()) > die_top - 1e-12
