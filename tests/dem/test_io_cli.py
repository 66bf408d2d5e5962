"""End to end: ``tabletdem simulate`` / ``inspect`` and the run file (dem.io, dem.cli)."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from dem import io
from dem.cli import main
from dem.config import build_simulation, load_config

TINY = """\
# tiny run for the io / cli tests
seed: 3
time_step: 8e-7 s
steps: 400
output_interval: 8e-5 s   # every 100 steps
contact: {normal: hertz}
species:
  - {name: grain, density: 1500 kg/m3, shear_modulus: 1e7 Pa, poisson_ratio: 0.3}
particles:
  generator: lattice_in_cylinder
  count: 40
  radius: 0.1 mm
  cylinder_radius: 0.5 mm
  z_min: 0 m
geometry:
  - {name: floor, type: plane, material: grain, point: [0 m, 0 m, 0 m]}
  - {name: die, type: cylinder, material: grain, radius: 0.5 mm}
  - {name: upper, type: punch, material: grain, diameter: 1 mm, face_z: 2 mm, facing: down}
"""
UDUNITS = {"m", "s", "N", "J", "kg", "m s-1", "rad s-1", "1", "N m", "kg m-3", "Pa"}


@pytest.fixture
def tiny(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(TINY)
    return cfg


@pytest.fixture
def run_file(tiny, tmp_path):
    out = tmp_path / "out" / "run.nc"
    assert main(["simulate", str(tiny), "-o", str(out), "--quiet"]) == 0
    return out


def test_simulate_writes_a_cf_run_file(run_file, tiny):
    assert sorted(p.name for p in run_file.parent.iterdir()) == ["run.nc"]  # no temp file left
    ds = io.read_run(run_file)
    assert ds.sizes["particle"] == 40 and ds.sizes["wall"] == 3 and ds.sizes["xyz"] == 3
    assert ds.sizes["time"] == 5 and ds.sizes["run"] == 1
    np.testing.assert_allclose(ds["time"], np.arange(5) * 100 * 8e-7)
    assert list(ds["wall"].values) == ["floor", "die", "upper"]
    assert list(ds["species_name"].values) == ["grain"]
    for name in ("kinetic_energy", "n_contacts", "coordination_number", "wall_force",
                 "wall_position", "wall_velocity", "position", "velocity", "angular_velocity",
                 "radius", "species", "mass"):
        assert name in ds, name
    assert ds["wall_force"].dims == ("time", "wall", "xyz")
    assert ds["position"].dims == ("particle", "xyz")
    expected = {"time": "s", "kinetic_energy": "J", "wall_force": "N", "wall_position": "m",
                "wall_velocity": "m s-1", "position": "m", "velocity": "m s-1",
                "angular_velocity": "rad s-1", "radius": "m", "mass": "kg", "species": "1",
                "n_contacts": "1", "coordination_number": "1"}
    for name, var in ds.variables.items():
        assert var.attrs.get("long_name"), name
        if var.dtype.kind in "fiu":
            assert var.attrs.get("units") in UDUNITS, (name, var.attrs)
    for name, units in expected.items():
        assert ds[name].attrs["units"] == units, name
    a = ds.attrs
    assert a["Conventions"] == "CF-1.8" and a["title"] and a["history"]
    assert a["source"].startswith("tabletdem ") and "git" in a["source"]
    assert a["config"] == tiny.read_text()
    assert a["config_sha256"] == hashlib.sha256(tiny.read_bytes()).hexdigest()
    assert a["seed"] == 3
    np.testing.assert_allclose(ds["radius"], 1e-4)
    np.testing.assert_allclose(ds["mass"], 1500 * 4 / 3 * np.pi * 1e-12)
    assert float(ds["position"].sel(xyz="z").max()) < 2e-3  # under the punch


def test_run_file_round_trips(tiny, tmp_path):
    cfg = load_config(tiny)
    sim = build_simulation(cfg)
    sim.run(cfg.n_steps, record_every=cfg.record_every)
    path = io.write_run(sim, cfg, tmp_path / "a.nc")
    ds = io.read_run(path)
    np.testing.assert_array_equal(ds["position"].values, sim.positions)
    np.testing.assert_array_equal(ds["velocity"].values, sim.velocities)
    np.testing.assert_array_equal(ds["species"].values, sim.species)
    np.testing.assert_array_equal(ds["kinetic_energy"].values, np.asarray(sim.records["kinetic_energy"]))
    np.testing.assert_array_equal(ds["wall_force"].values, np.asarray(sim.records["wall_force"]))
    ds.to_netcdf(tmp_path / "b.nc")
    xr.testing.assert_identical(io.read_run(tmp_path / "b.nc"), ds)


def test_interrupted_write_leaves_no_file(tiny, tmp_path, monkeypatch):
    cfg = load_config(tiny)
    sim = build_simulation(cfg)
    sim.run(100, record_every=100)

    def broken(self, path, *args, **kwargs):
        Path(path).write_bytes(b"half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(xr.Dataset, "to_netcdf", broken)
    with pytest.raises(KeyboardInterrupt):
        io.write_run(sim, cfg, tmp_path / "out" / "run.nc")
    assert list((tmp_path / "out").iterdir()) == []


def test_inspect_prints_a_summary(run_file, capsys):
    assert main(["inspect", str(run_file)]) == 0
    out = capsys.readouterr().out
    for text in ("particles      40", "grain: 40", "400 steps", "final KE", "final contacts",
                 "coordination number", "floor", "die", "upper", "force [N]", "position [m]"):
        assert text in out, text


def test_checkpoint_resume_matches_a_straight_run(run_file, tiny, tmp_path):
    ck = tmp_path / "ck.nc"
    first = tmp_path / "first.nc"
    assert main(["simulate", str(tiny), "-o", str(first), "-q", "--checkpoint", str(ck),
                 "--checkpoint-every", "200"]) == 0
    resumed = tmp_path / "resumed.nc"
    assert main(["simulate", str(tiny), "-o", str(resumed), "-q", "--resume", str(ck)]) == 0
    a, b = io.read_run(run_file), io.read_run(resumed)
    xr.testing.assert_allclose(a.drop_attrs(), b.drop_attrs())


def test_resume_with_another_config_is_refused(tiny, tmp_path, capsys):
    ck = tmp_path / "ck.nc"
    assert main(["simulate", str(tiny), "-o", str(tmp_path / "a.nc"), "-q", "--checkpoint",
                 str(ck), "--checkpoint-every", "200"]) == 0
    other = tmp_path / "other.yaml"
    other.write_text(TINY.replace("seed: 3", "seed: 4"))
    assert main(["simulate", str(other), "-o", str(tmp_path / "b.nc"), "-q", "--resume",
                 str(ck)]) == 2
    assert "different config" in capsys.readouterr().err


def test_bad_config_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.replace("poisson_ratio: 0.3", "poisson_ratio: 0.7"))
    out = tmp_path / "run.nc"
    proc = subprocess.run([sys.executable, "-m", "dem", "simulate", str(bad), "-o", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "bad.yaml" in lines[0] and "species[0].poisson_ratio" in lines[0]
    assert "[0, 0.5)" in lines[0]
    assert not out.exists()


def test_missing_run_file_exits_2(tmp_path, capsys):
    assert main(["inspect", str(tmp_path / "nope.nc")]) == 2
    assert "not found" in capsys.readouterr().err


def test_engine_set_up_errors_exit_2(tiny, tmp_path, capsys):
    too_big = tmp_path / "dt.yaml"
    too_big.write_text(TINY.replace("time_step: 8e-7 s", "time_step: 5e-6 s"))
    assert main(["simulate", str(too_big), "-o", str(tmp_path / "a.nc"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "dt.yaml" in err and "Rayleigh" in err
    assert main(["simulate", str(tiny), "-o", str(tmp_path / "a.nc"), "-q", "--threads",
                 "999"]) == 2
    assert "threads" in capsys.readouterr().err
    assert not (tmp_path / "a.nc").exists()


@pytest.mark.slow
def test_compaction_example_end_to_end(tmp_path):
    """The bundled compaction example: the punch loads the bed, then lets go (~15 s)."""
    example = Path(__file__).resolve().parents[2] / "dem" / "examples" / "compaction_small.yaml"
    out = tmp_path / "c.nc"
    assert main(["simulate", str(example), "-o", str(out), "-q"]) == 0
    ds = io.read_run(out)
    fz = ds["wall_force"].sel(wall="upper_punch", xyz="z")
    assert float(fz.max()) > 1e-3  # compacted: mN on the upper punch
    assert float(fz[-1]) == 0.0  # unloaded
    assert float(ds["coordination_number"][-1]) > 4.0


def test_multisphere_run_file_names_each_members_body(tiny, tmp_path):
    """In a run of rigid bodies every member carries its body's mass (the engine's contact
    mass), so the run file also writes ``body``: per body the mass is density x the union
    volume of its two overlapping spheres (2 V - lens, V_lens = pi (4r + d)(2r - d)^2 / 12;
    the body's mass is integrated on a grid, stated accuracy 5e-4), and the plain sum over
    particles counts each body twice."""
    from dem.materials import Interaction, Material
    from dem.multisphere import MultisphereShape
    from dem.rigid_bodies import RigidBodies
    from dem.simulation import Simulation

    r, rho, n = 0.1e-3, 1500.0, 3
    shape = MultisphereShape.dual(r, 0.3)
    d = 2.0 * r * (1.0 - 0.3)
    body_mass = rho * (2.0 * 4.0 / 3.0 * np.pi * r**3 - np.pi * (4 * r + d) * (2 * r - d) ** 2 / 12.0)
    centres = np.array([[0.0, 0.0, 1e-3], [0.0, 0.0, 2e-3], [0.0, 0.0, 3e-3]])
    quats = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    rb = RigidBodies.from_shapes([shape], np.zeros(n, int), centres, quats, np.zeros(n, int), [rho])
    mat = Material("grain", rho, 1e7, 0.3, Interaction())
    cfg = load_config(tiny)
    sim = Simulation.from_bodies(rb, [mat], walls=cfg.walls, time_step=1e-7, gravity=(0, 0, 0))
    ds = io.run_dataset(sim, cfg)
    assert ds["body"].values.tolist() == [0, 0, 1, 1, 2, 2]
    per_body = ds["mass"].groupby(ds["body"]).first()
    np.testing.assert_allclose(per_body, body_mass, rtol=5e-4)
    assert float(ds["mass"].sum()) == pytest.approx(2 * n * body_mass, rel=5e-4)
    assert "body" not in io.run_dataset(build_simulation(cfg), cfg)
    assert ds["body"].attrs["units"] == "1"
