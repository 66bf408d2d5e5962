"""A small settled bed in a die, shared by the press tests (built once per session)."""

from __future__ import annotations

import numpy as np
import pytest

from dem.materials import Interaction, Material
from dem.press.filling import fill_with_spheres
from dem.press.records import PressRecorder
from dem.press.stages import PressRun, settle
from dem.press.tooling import Tooling
from dem.simulation import Simulation

RADIUS = 0.1e-3  # [m]
DT = 5e-7  # [s], ~0.12 of the Rayleigh time (stiff contacts at peak load)


def particle_material(eepa: bool):
    if eepa:
        it = Interaction(restitution=0.2, static_friction=0.3, pull_off_force=-2e-5, plasticity_ratio=0.6)
    else:
        it = Interaction(restitution=0.2, static_friction=0.3)
    return Material("p", 1500.0, 1e7, 0.3, it)


def tooling(die_friction: float, cup_radius=None) -> Tooling:
    wall = Interaction(restitution=0.2, static_friction=0.0)
    die = Interaction(restitution=0.2, static_friction=die_friction)
    return Tooling(diameter=1.6e-3, die_height=3.5e-3, cup_radius=cup_radius, interactions={"*": wall},
                   die_interactions={"*": die})  # fmt: skip


def settled_bed(die_friction=0.0, eepa=False, count=300, seed=5, cup_radius=None):
    """A PressRun with ``count`` spheres settled in the die."""
    tool = tooling(die_friction, cup_radius)
    fill = fill_with_spheres(np.random.default_rng(seed), tool, count, 0.9 * RADIUS, 1.1 * RADIUS, 3.2e-3)
    sim = Simulation(fill.positions, fill.radii, fill.species, [particle_material(eepa)],
                     walls=tool.walls(3.4e-3), time_step=DT, normal_model="eepa" if eepa else "hertz",
                     max_overlap_fraction=0.5)  # fmt: skip
    run = PressRun(sim, tool, PressRecorder(sim, tool, ["p"]), record_every=100, check_every=20)
    settle(run, energy_ratio=1e-3, max_time=0.08)
    return run


@pytest.fixture(scope="session")
def hertz_bed_state(tmp_path_factory):
    """Checkpoint of a settled Hertz bed (frictionless die), for tests that need a fresh copy."""
    run = settled_bed()
    path = tmp_path_factory.mktemp("bed") / "bed.nc"
    run.sim.save_checkpoint(path)
    return path, run.tooling
