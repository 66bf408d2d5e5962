"""TabletDEM side of the LIGGGHTS benchmark: one configuration per fresh process.

Run by ``engine_vs_liggghts.py`` as ``python benchmarks/tabletdem_side.py SPEC.json`` with
``NUMBA_NUM_THREADS`` set, so every configuration starts with a clean thread pool.  The last
stdout line is ``RESULT {json}``.  Tasks (``spec["task"]``):

- ``settle``: the 'settle' workload from ``init_N.csv``: warm-up simulation (compile, untimed),
  then a fresh identical simulation timed over ``steps`` steps;
- ``compress``: the 'compress' workload from a relaxed bed (``.npz``: positions, velocities,
  angular_velocities, radii), punch face at ``H0 = max(z) + r`` moving down at
  ``v = 0.2 H0 / (stroke_steps dt)``; punch force recorded every ``record_every`` steps;
- ``relax``: untimed preparation when no LIGGGHTS bed exists: 'settle' for ``settle_steps``,
  then chunks of 2000 steps until the rms speed ``sqrt(sum m v^2 / sum m) < 5 mm/s`` after a
  chunk (at most 40 chunks, as ``relax.lig``); writes the bed ``.npz``.

The workload (physics reference: ``shared/bench-liggghts/README.md``, mirrored in
``benchmarks/README.md``): glass spheres E = 5e7 Pa, nu = 0.3, rho = 1500 kg m-3, e = 0.5,
mu = 0.5 on every contact, Hertz-Mindlin with tangential history, no rolling resistance,
dt = 2e-6 s, skin 0.25 mm, gravity -9.81 m s-2 along z, floor z = 0 and die radius R_die.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

TIME_STEP = 2e-6  # [s]
SKIN = 2.5e-4  # [m]
YOUNG = 5e7  # [Pa]
POISSON = 0.3
DENSITY = 1500.0  # [kg m-3]
RELAX_CHUNK = 2000  # steps
RELAX_VRMS = 5e-3  # [m s-1]
RELAX_MAX_CHUNKS = 40
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the repository root: import dem


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def glass():
    from dem.materials import Interaction, Material

    return Material(
        name="glass",
        density=DENSITY,
        shear_modulus=YOUNG / (2.0 * (1.0 + POISSON)),
        poisson_ratio=POISSON,
        interaction=Interaction(restitution=0.5, static_friction=0.5),
    )


def make_walls(die_radius: float, punch: dict | None = None) -> list:
    """Floor z = 0, die of radius ``die_radius``; optional flat upper punch.

    ``punch``: ``{"diameter": [m], "face_z": [m], "speed": [m s-1]}`` (moving down).
    """
    from dem.walls import Cylinder, Plane, Prescribed, Punch

    mat = glass()
    walls = [
        Plane(name="floor", material=mat, point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0)),
        Cylinder(name="die", material=mat, radius=die_radius),
    ]
    if punch is not None:
        walls.append(
            Punch(
                name="punch",
                material=mat,
                facing="down",
                diameter=punch["diameter"],
                face_z=punch["face_z"],
                motion=Prescribed.constant((0.0, 0.0, -punch["speed"])),
            )
        )
    return walls


def make_sim(pos, radii, die_radius, threads, punch=None, vel=None, omega=None):
    from dem.simulation import Simulation

    return Simulation(
        np.array(pos, dtype=float),
        np.array(radii, dtype=float),
        np.zeros(len(radii), dtype=np.int64),
        [glass()],
        walls=make_walls(die_radius, punch),
        time_step=TIME_STEP,
        gravity=(0.0, 0.0, -9.81),
        normal_model="hertz",
        rolling_model="none",
        skin=SKIN,
        threads=threads,
        velocities=None if vel is None else np.array(vel, dtype=float),
        angular_velocities=None if omega is None else np.array(omega, dtype=float),
        # 'compress' squeezes these soft spheres (E = 5e7 Pa) by 20 % of the bed height: the
        # largest overlaps pass 30 % of the radius (LIGGGHTS has no such guard); allow 60 %.
        max_overlap_fraction=0.6,
        # The workload fixes dt = 2e-6 s.  Near the end of the stroke TabletDEM's stability
        # estimate (a Gershgorin-type upper bound summed over each particle's contacts)
        # reaches omega dt ~ 1, the default limit; LIGGGHTS checks nothing.  Allow up to 1.6,
        # the damped (e = 0.5) single-oscillator limit 2 (sqrt(1 + zeta^2) - zeta).
        max_stability_number=1.6,
    )


def rms_speed(sim) -> float:
    """sqrt(2 KE_translational / M) = sqrt(sum m v^2 / sum m) [m s-1] (LIGGGHTS' vrms)."""
    m = np.asarray(sim.masses)
    v2 = np.einsum("ij,ij->i", sim.velocities, sim.velocities)
    return float(math.sqrt(np.dot(m, v2) / m.sum()))


def sim_stats(sim) -> dict:
    """End-of-run diagnostics (engine-independent definitions)."""
    pos = np.asarray(sim.positions)
    out = {
        "step": int(sim.step),
        "z_end": float(sim.coordination_number()),
        "n_contacts": int(sim.contact_count()),
        "zmax": float(pos[:, 2].max()),
        "vrms": rms_speed(sim),
        "kinetic_energy": float(sim.kinetic_energy()),
    }
    builds = _builds(sim)
    if builds is not None:
        out["neighbour_builds_total"] = builds
    return out


def _builds(sim) -> int | None:
    """Neighbour-list builds so far (engine internal ``sim.nl.builds``; None if absent)."""
    val = getattr(getattr(sim, "nl", None), "builds", None)
    return int(val) if isinstance(val, int | np.integer) else None


def _timed_run(sim, steps, record_every):
    t0 = time.perf_counter()
    if record_every:
        sim.run(steps, record_every=record_every)
    else:
        sim.run(steps)
    return time.perf_counter() - t0


def punch_setup(spec: dict, pos, radii) -> dict:
    h0 = float(pos[:, 2].max() + radii[pos[:, 2].argmax()])
    return {
        "diameter": 2.0 * (spec["die_radius"] + 1e-3),
        "face_z": h0,
        "speed": 0.2 * h0 / (spec["stroke_steps"] * TIME_STEP),
    }


def load_state(spec: dict):
    """(positions, radii, velocities, angular velocities) of the starting state."""
    if spec["task"] == "compress":
        b = np.load(spec["bed"])
        return b["positions"], b["radii"], b["velocities"], b["angular_velocities"]
    a = np.loadtxt(spec["init_csv"], delimiter=",", skiprows=1, ndmin=2)
    return a[:, :3].copy(), a[:, 3].copy(), None, None


def run_benchmark(spec: dict) -> dict:
    """'settle' or 'compress': warm-up (compile) simulation, then a fresh timed one."""
    threads = int(spec["threads"])
    pos, radii, vel, omega = load_state(spec)
    punch = punch_setup(spec, pos, radii) if spec["task"] == "compress" else None
    rec = spec.get("record_every") if punch else None

    t0 = time.perf_counter()
    import dem.simulation  # noqa: F401  (numba and the engine modules)

    import_s = time.perf_counter() - t0
    warm_steps = int(min(spec.get("warmup_steps", 100), spec["steps"]))
    t0 = time.perf_counter()
    warm = make_sim(pos, radii, spec["die_radius"], threads, punch, vel, omega)
    warm_setup_s = time.perf_counter() - t0
    warm_run_s = _timed_run(warm, warm_steps, rec)
    cold_s = warm_setup_s + warm_run_s
    sim_stats(warm)  # compiles the diagnostics too
    del warm

    t0 = time.perf_counter()
    sim = make_sim(pos, radii, spec["die_radius"], threads, punch, vel, omega)
    setup_s = time.perf_counter() - t0
    builds0 = _builds(sim)
    loop_s = _timed_run(sim, int(spec["steps"]), rec)
    builds1 = _builds(sim)
    res = {
        "loop_s": loop_s,
        "import_s": import_s,
        "cold_s": cold_s,
        "warmup_steps": warm_steps,
        "setup_s": setup_s,
        # compile (or cache load) time: first call minus what the same work costs when warm
        "compile_est_s": max(0.0, cold_s - setup_s - loop_s * warm_steps / spec["steps"]),
        **sim_stats(sim),
    }
    if builds0 is not None and builds1 is not None:
        res["neighbour_builds"] = builds1 - builds0  # during the timed loop, as LIGGGHTS counts
    if punch:
        r = sim.records
        iw = list(sim.wall_names).index("punch")
        t = np.asarray(r["time"], float)
        fz = np.asarray(r["wall_force"])[:, iw, 2]
        zp = np.asarray(r["wall_position"])[:, iw, 2]
        np.savetxt(
            spec["curve_out"],
            np.column_stack([np.rint(t / TIME_STEP), t, zp, fz]),
            header="step time_s punch_z_m force_z_N  (force of the particles on the punch)",
            fmt=["%d", "%.9e", "%.12e", "%.9e"],
        )
        res.update(
            h0=punch["face_z"],
            punch_speed=punch["speed"],
            final_force=float(sim.wall_force("punch")[2]),
            final_punch_z=float(sim.wall_position("punch")[2]),
            curve=str(spec["curve_out"]),
        )
    return res


def run_relax(spec: dict) -> dict:
    """Untimed preparation of the 'compress' bed (no contact history is kept in the file)."""
    pos, radii, _, _ = load_state(spec)
    t0 = time.perf_counter()
    sim = make_sim(pos, radii, spec["die_radius"], int(spec["threads"]))
    sim.run(int(spec["settle_steps"]))
    _log(f"relax: settled to step {sim.step}, vrms {rms_speed(sim):.4g} m/s")
    for _ in range(RELAX_MAX_CHUNKS):  # as relax.lig: run a chunk, then test
        sim.run(RELAX_CHUNK)
        vrms = rms_speed(sim)
        _log(f"relax: step {sim.step} vrms {vrms:.4g} m/s Z {sim.coordination_number():.3f}")
        if vrms < RELAX_VRMS:
            break
    np.savez(
        spec["bed_out"],
        positions=np.asarray(sim.positions),
        velocities=np.asarray(sim.velocities),
        angular_velocities=np.asarray(sim.angular_velocities),
        radii=np.asarray(sim.radii),
        step=sim.step,
    )
    return {"wall_s": time.perf_counter() - t0, "relaxed": vrms < RELAX_VRMS, **sim_stats(sim)}


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    spec = json.loads(Path(argv[0]).read_text())
    res = {
        "task": spec["task"],
        "n": spec["n"],
        "threads": spec["threads"],
        "numba_num_threads_env": os.environ.get("NUMBA_NUM_THREADS"),
    }
    if spec["task"] == "relax":
        res.update(run_relax(spec))
    else:
        res.update(run_benchmark(spec))
    import numba

    res["numba_threads"] = numba.get_num_threads()
    res["numba_version"] = numba.__version__
    print("RESULT " + json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
