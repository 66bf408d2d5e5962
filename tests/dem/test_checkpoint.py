"""Checkpoints (``Simulation.save_checkpoint`` / ``Simulation.load_checkpoint``).

A run interrupted by a checkpoint and resumed from the file must continue exactly as if it had
never stopped: positions, velocities, angular velocities, wall loads and positions and the
records bitwise equal to the uninterrupted run.  The checkpoint is taken mid-compression with
every kind of contact state alive: tangential springs, EEPA plastic overlaps, type-C rolling
springs, particle-wall histories, a servo punch (its law reads the previous step's load) and a
prescribed wall between two segments.  The resumed run starts from a freshly built neighbour
list, so it also checks that forces do not depend on when the list was rebuilt.

The file is written atomically: under a temporary name, then renamed; a failure while writing
leaves the previous checkpoint untouched and no temporary file behind.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from dem.contact_laws import H_ACTIVE, H_DPN, H_MR, H_XI
from dem.materials import Interaction, Material
from dem.simulation import Simulation
from dem.walls import Cylinder, Plane, Prescribed, Punch, Servo

R = 1e-3  # [m]
DT = 4e-6  # [s], ~7 % of the Rayleigh time, omega dt <= 0.3 with EEPA k2 = 2 k1
N_BEFORE, N_AFTER, EVERY = 1500, 1500, 100


def _packing():
    """Three square layers of four spheres (radius ~R) in a die of radius 2.40 R, each layer
    turned 45 deg so that a sphere rests in the groove of two below and on the die wall; every
    neighbour pair overlaps by ~1 % of R, so all contacts exist from the first step."""
    rho = (DIE_RATIO - 1.0) * R  # centre distance from the axis: touching the die
    dz = 1.67 * R  # touching spacing between turned layers: 1.682 R
    pos = []
    for layer in range(3):
        for k in range(4):
            a = np.pi / 4 * (2 * k + layer % 2)
            pos.append([rho * np.cos(a), rho * np.sin(a), 0.99 * R + layer * dz])
    return np.array(pos)


DIE_RATIO = 2.40  # die radius / R; four touching spheres fit exactly at 1 + sqrt(2) = 2.414


def _build(normal_model, rolling_model):
    """The packing between a lower punch (rising at 10 mm/s from 1 ms to 8 ms) and a servo upper
    punch (target 0.05 N), random velocities and spins; friction, rolling friction and (EEPA)
    plasticity everywhere, so every history column is in use."""
    it = Interaction(restitution=0.4, static_friction=0.4, rolling_friction=0.2, rolling_damping=0.3,
                     plasticity_ratio=0.5, pull_off_force=-1e-4)  # fmt: skip
    mat = Material.from_youngs("p", 1500.0, 1e7, 0.3, interaction=it)
    steel = Material.from_youngs("steel", 7800.0, 2e8, 0.29, interaction=it)
    rng = np.random.default_rng(7)
    pos = _packing()
    radii = R * rng.uniform(0.998, 1.0, len(pos))
    die = DIE_RATIO * R
    top = float((pos[:, 2] + radii).max())
    walls = [
        Punch("lower", steel, diameter=2 * die, face_z=0.0, facing="up",
              motion=Prescribed([(0.0, (0.0, 0.0, 0.0)), (1e-3, (0.0, 0.0, 0.01)), (8e-3, (0.0, 0.0, 0.0))])),
        Cylinder("die", steel, radius=die, z_min=-1e-3, z_max=0.02),
        Punch("upper", steel, diameter=2 * die, face_z=top - 0.01 * R, facing="down",
              motion=Servo(target_force=0.05, max_speed=0.05, gain=2.0)),
        Plane("guard", steel, point=(0.0, 0.0, -2e-3)),  # never touched
    ]  # fmt: skip
    vel = rng.normal(0.0, 0.005, pos.shape)  # [m s-1]
    omega = rng.normal(0.0, 20.0, pos.shape)  # [rad s-1]
    # a free sphere flying sideways above the die, beside the punches, so that the neighbour
    # list is rebuilt (moves > skin / 2) at different steps in the two runs
    pos = np.vstack([pos, [5e-3, 0.0, 25e-3]])
    radii = np.r_[radii, R]
    vel = np.vstack([vel, [0.1, 0.0, 0.0]])
    omega = np.vstack([omega, [0.0, 0.0, 0.0]])
    return Simulation(pos, radii, np.zeros(len(pos), int), [mat], walls=walls, time_step=DT,
                      normal_model=normal_model, rolling_model=rolling_model, velocities=vel,
                      angular_velocities=omega)  # fmt: skip


def _state(sim):
    return {
        "position": sim.positions.copy(),
        "velocity": sim.velocities.copy(),
        "angular_velocity": sim.angular_velocities.copy(),
        "force": sim.force.copy(),
        "torque": sim.torque.copy(),
        "wall_force": np.array([sim.wall_force(n) for n in sim.wall_names]),
        "wall_torque": np.array([sim.wall_torque(n) for n in sim.wall_names]),
        "wall_position": np.array([sim.wall_position(n) for n in sim.wall_names]),
        "wall_velocity": np.array([sim.wall_velocity(n) for n in sim.wall_names]),
        "time": np.array(sim.time),
        "step": np.array(sim.step),
    }


def _assert_bitwise(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        assert np.asarray(a[k]).shape == np.asarray(b[k]).shape, k
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), f"{k} differs after resuming"


MODELS = [
    ("hertz", "none"),
    ("hertz", "constant_torque"),
    ("hertz", "elastic_plastic"),
    ("eepa", "none"),
    ("eepa", "constant_torque"),
    ("eepa", "elastic_plastic"),
]


@pytest.mark.parametrize("normal_model,rolling_model", MODELS)
def test_resume_is_bitwise_identical(tmp_path, normal_model, rolling_model):
    sim = _build(normal_model, rolling_model)
    sim.run(N_BEFORE, record_every=EVERY)

    # the checkpoint is taken with live contact state of every kind the models keep
    ci, cj, ch = sim.nl.active_contacts()
    assert len(ci) >= 10
    assert np.abs(ch[:, H_XI : H_XI + 3]).max() > 0.0, "no tangential spring is loaded"
    if normal_model == "eepa":
        assert ch[:, H_DPN].max() > 0.0, "no EEPA plastic overlap"
    if rolling_model == "elastic_plastic":
        assert np.abs(ch[:, H_MR : H_MR + 3]).max() > 0.0, "no type-C rolling spring is loaded"
    walls_on = sim.wall_hist[:, H_ACTIVE] != 0.0
    assert walls_on.sum() >= 3, "too few particle-wall contacts"
    assert np.abs(sim.wall_hist[walls_on, H_XI : H_XI + 3]).max() > 0.0
    assert sim.wall_force("upper")[2] > 0.0 and sim.wall_force("die").any()
    lower_v = sim.wall_velocity("lower")
    assert lower_v[2] == 0.01  # between the prescribed segments

    path = tmp_path / "run.nc"
    sim.save_checkpoint(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]  # no temporary file left
    builds_at_save = sim.nl.builds
    sim.run(N_AFTER, record_every=EVERY)
    reference, ref_records = _state(sim), sim.history()

    assert sim.nl.builds >= builds_at_save + 2, "no neighbour rebuild after the checkpoint"

    resumed = Simulation.load_checkpoint(path)
    assert resumed.step == N_BEFORE
    assert resumed.normal_model == normal_model and resumed.rolling_model == rolling_model
    resumed.run(N_AFTER, record_every=EVERY)
    _assert_bitwise(reference, _state(resumed))
    res_records = resumed.history()
    assert ref_records.keys() == res_records.keys()
    assert len(ref_records["time"]) == (N_BEFORE + N_AFTER) // EVERY + 1
    for k in ref_records:
        assert np.array_equal(ref_records[k], res_records[k]), f"record {k} differs after resuming"
    assert resumed.contact_count() == sim.contact_count()


def test_checkpoint_contains_the_records(tmp_path):
    sim = _build("hertz", "elastic_plastic")
    sim.run(600, record_every=EVERY)
    path = tmp_path / "run.nc"
    sim.save_checkpoint(path)
    rec = sim.history()
    assert len(rec["time"]) == 7
    with xr.open_dataset(path, group="records") as g:
        stored = {k: g[k].values for k in g.data_vars}
    for key in ("time", "kinetic_energy", "n_contacts", "coordination_number", "wall_force",
                "wall_position", "wall_velocity"):  # fmt: skip
        assert key in stored, f"records group lacks {key}"
        np.testing.assert_array_equal(stored[key], rec[key])
    assert stored["wall_force"].shape == (7, 4, 3)
    loaded = Simulation.load_checkpoint(path).history()
    for k in rec:
        np.testing.assert_array_equal(loaded[k], rec[k])


class _WriteFailure(RuntimeError):
    pass


@pytest.mark.parametrize("fail_on_call", [1, 2])
def test_failed_write_keeps_previous_checkpoint(tmp_path, monkeypatch, fail_on_call):
    """Saving writes the state (first ``to_netcdf`` call) and then the records group (second
    call) into a temporary file.  A failure in either leaves the earlier checkpoint byte for
    byte as it was, loadable, and no temporary file."""
    sim = _build("eepa", "elastic_plastic")
    sim.run(300, record_every=EVERY)
    path = tmp_path / "run.nc"
    sim.save_checkpoint(path)
    before = path.read_bytes()
    sim.run(300, record_every=EVERY)

    calls = {"n": 0}
    original = xr.Dataset.to_netcdf

    def flaky(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == fail_on_call:
            raise _WriteFailure("disk full (simulated)")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(xr.Dataset, "to_netcdf", flaky)
    with pytest.raises(_WriteFailure):
        sim.save_checkpoint(path)
    assert calls["n"] == fail_on_call
    monkeypatch.undo()

    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]
    assert path.read_bytes() == before
    old = Simulation.load_checkpoint(path)
    assert old.step == 300
    assert len(old.history()["time"]) == 4
    # and a later save that works replaces it
    sim.save_checkpoint(path)
    assert Simulation.load_checkpoint(path).step == 600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]
