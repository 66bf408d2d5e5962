"""Bonded-cluster compaction benchmark: speed and memory of bonds next to the contacts.

Workload (details in ``benchmarks/README.md``, "Bonded-cluster compaction"): clusters (granules)
of ~256 bonded primaries (radius 25 um, sphere of radius 0.2 mm at solid fraction 0.5, built by
:func:`dem.clusters.build_cluster`, each from its own seed) are placed without overlap on an FCC
lattice of spacing 1.02 cluster diameters (:func:`dem.generators.lattice_in_cylinder`); the bed
is lowered onto the fixed lower flat punch and the die (``Cylinder``) closed around it (gaps of
0.02 primary radii), so there is no fill stage; gravity on.  The upper flat punch starts touching
the highest primary (H0) and moves down at the constant speed that compresses the bed by
``--strain`` (40 %) of H0 in ``--stroke-steps`` (20,000) steps: rearrangement and cluster
breakage.  Contacts: EEPA with plasticity (PGS-like, shear modulus reduced 100x as in
``dem/examples/compaction_small.yaml``) and constant-torque rolling friction; bonds (the source
study's PGS stiffness) act alongside (EDEM's overlay).  The time step is the smallest fraction
``DT_RULE`` of the Simulation's critical-step estimates and of the bond critical step.

Variants, each run from the same packing over the same steps with 1 and 2 threads:
(a) with bonds; (b) without bonds (``bonds=None``, same contact law); (c) with the same bonds
all marked broken before the run (the bond pass and gather still run: the fixed cost of
carrying bonds; the trajectory must equal (b) bit for bit).  Plus direct timings of the bond
pass (``bond_forces`` + ``gather_bond_forces``) and of the contact pass (``pair_forces``) on
the same arrays at the start and at the end of the (a) stroke.

    python benchmarks/bonded_compaction.py                 # full size (~20,000 primaries)
    python benchmarks/bonded_compaction.py --quick         # ~2,000 primaries, 4,000-step stroke
    python benchmarks/bonded_compaction.py --estimate      # print the run-time estimate only

Prints tables; writes ``benchmarks/out/bonded_compaction_N.json`` (atomic).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))  # the repository root: import dem
sys.path.insert(0, str(HERE))

from engine_vs_liggghts import BUSY_CORES, machine_info, watched  # noqa: E402

# ------------------------------------------------------------------------------ workload
PRIMARY_RADIUS = 25e-6  # [m] (source study: primary diameter 50 um)
CLUSTER_RADIUS = 0.2e-3  # [m] -> 256 primaries at solid fraction 0.5
CLUSTER_FRACTION = 0.5  # solid fraction inside a cluster (max_solid_fraction 0.54 here)
CLUSTER_SPACING = 1.02  # FCC site distance / cluster diameter
CLUSTER_JITTER = 0.005  # site jitter / cluster diameter
DIE_ASPECT = 1.0  # target bed height / die diameter, sets the lattice's cylinder
WALL_GAP = 0.02  # gap between the lattice and the lower punch / die [primary radii]
DENSITY = 1500.0  # [kg m-3]
SHEAR_MODULUS = 1.0e7  # [Pa], REDUCED 100x from the source's 1.0e9 (as compaction_small.yaml)
POISSON = 0.257
PULL_OFF = -2.3e-5  # [N]: compaction_small's -9.2e-5 N (r = 0.1 mm) scaled with the radius
PULL_OFF_WALL = -2.5e-6  # [N]: its -1e-5 N on steel, scaled the same way
BOND_SN = 2.42e9  # [N m-3] source study, PGS
BOND_ST = 7.95e9  # [N m-3] source study, PGS
BOND_SIGMA_C = 3.0e3  # [Pa]: tension breaks at ~5 % of r stretch (S_n 0.05 r); no source value
BOND_TAU_C = 1.0e4  # [Pa]: shear breaks at ~5 % of r (S_t 0.05 r); no source value
BOND_DAMPING = 0.1  # beta_b (physics §2.2: 0.05-0.2 against bond ringing)
STRAIN = 0.4  # punch travel / H0 (bed solid fraction ~0.24 -> ~0.40 at full size)
STROKE_STEPS = 20000
# time-step rule: the smallest of these fractions of the Simulation's estimates
DT_RULE = {"rayleigh": 0.1, "hertz": 0.1, "eepa_unloading": 0.1, "stiffest_contact": 0.2,
           "bond": 0.2}  # fmt: skip
# Rates for the up-front estimate [particle-steps/s] by (variant, threads), from --quick runs
# on a shared, busy 2-core machine (see README), rounded down; compile from an empty cache.
EST_RATE = {("a", 1): 1.2e6, ("b", 1): 2.8e6, ("c", 1): 2.3e6,
            ("a", 2): 2.0e6, ("b", 2): 4.5e6, ("c", 2): 3.7e6}  # fmt: skip
EST_COMPILE_S = 70.0
EST_CLUSTER_S = 0.08  # per cluster


def _ints(s: str) -> list[int]:
    return [int(x) for x in s.replace(" ", "").split(",") if x]


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--primaries", type=int, default=20000,
                    help="total primaries at least (clusters = ceil(primaries / per cluster))")
    ap.add_argument("--clusters", type=int, default=None, help="number of clusters (overrides)")
    ap.add_argument("--quick", action="store_true",
                    help="validation size: ~2,000 primaries, 4,000-step stroke")
    ap.add_argument("--strain", type=float, default=STRAIN, help="punch travel / bed height")
    ap.add_argument("--stroke-steps", type=int, default=None,
                    help=f"steps of the full stroke, sets the punch speed ({STROKE_STEPS})")
    ap.add_argument("--steps", type=int, default=None, help="timed steps per run (default: stroke)")
    ap.add_argument("--threads", default="1,2", help="thread counts")
    ap.add_argument("--reps", type=int, default=1, help="repeats of each timed run (median)")
    ap.add_argument("--variants", default="a,b,c", help="a: bonds, b: no bonds, c: bonds all broken")
    ap.add_argument("--model", choices=("eepa", "hertz"), default="eepa", help="normal contact law")
    ap.add_argument("--rolling", choices=("none", "constant_torque", "elastic_plastic"),
                    default="constant_torque")
    ap.add_argument("--pull-off", type=float, default=PULL_OFF, help="EEPA f0 [N] (<= 0)")
    ap.add_argument("--no-gravity", action="store_true")
    ap.add_argument("--warmup-steps", type=int, default=50, help="steps of the compile runs")
    ap.add_argument("--kernel-reps", type=int, default=20, help="repeats of each kernel timing")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--keep-numba-cache", action="store_true",
                    help="keep OUT/numba_cache_bonded (the cold figures are then a cache load)")
    ap.add_argument("--estimate", action="store_true", help="print the estimate and exit")
    ap.add_argument("--out", default=str(HERE / "out"))
    a = ap.parse_args(argv)
    if a.quick:
        a.primaries = 2000
        a.stroke_steps = a.stroke_steps or 4000
    a.stroke_steps = a.stroke_steps or STROKE_STEPS
    a.steps = a.steps or a.stroke_steps
    a.threads = _ints(a.threads)
    a.variants = [v for v in a.variants.replace(" ", "").split(",") if v]
    bad = set(a.variants) - {"a", "b", "c"}
    if bad:
        ap.error(f"unknown variants {sorted(bad)}")
    return a


def estimate_s(a, n_primaries: int, n_clusters: int) -> dict:
    """Up-front run-time estimate [s] from the EST_* reference figures."""
    def rate(v, t):
        return EST_RATE.get((v, t), EST_RATE[v, 1] * (1 + 0.6 * (t - 1)))

    runs = a.reps * sum(n_primaries * a.steps / rate(v, t) for v in a.variants for t in a.threads)
    warm = 2 * n_primaries * a.warmup_steps / EST_RATE["a", 1]
    kern = 2 * len(a.threads) * 3 * a.kernel_reps * n_primaries * 2 / EST_RATE["a", 1]
    comp = 0.0 if a.keep_numba_cache else EST_COMPILE_S
    clus = EST_CLUSTER_S * n_clusters
    return {"clusters_s": clus, "compile_s": comp, "runs_s": runs, "warmup_and_kernels_s": warm + kern,
            "total_s": clus + comp + runs + warm + kern}  # fmt: skip


# ------------------------------------------------------------------------------ set-up
def materials(model: str, pull_off: float):
    from dem.materials import Interaction, Material

    eepa = model == "eepa"
    it = Interaction(restitution=0.1, static_friction=0.165, rolling_friction=0.208,
                     pull_off_force=pull_off if eepa else 0.0,
                     plasticity_ratio=0.8 if eepa else 0.0, slope_exponent=1.5,
                     tensile_exponent=1.5, tangential_stiffness_multiplier=0.667)  # fmt: skip
    pgs = Material("pgs", DENSITY, SHEAR_MODULUS, POISSON, it)
    steel = Material("steel", 7800.0, 7.9e10, 0.3)
    wall_it = it.updated(static_friction=0.3, rolling_friction=0.1,
                         pull_off_force=PULL_OFF_WALL if eepa else 0.0)  # fmt: skip
    return pgs, steel, {"*": wall_it}


def build_bed(a) -> dict:
    """Clusters on an FCC lattice in the die.  Returns positions, radii, bond pairs, geometry."""
    from dem.clusters import build_cluster
    from dem.generators import lattice_in_cylinder

    t0 = time.perf_counter()
    first = build_cluster("sphere", CLUSTER_RADIUS, PRIMARY_RADIUS, CLUSTER_FRACTION, seed=a.seed)
    n_clusters = a.clusters or max(1, math.ceil(a.primaries / first.report()["primary_count"]))
    clusters = [first] + [build_cluster("sphere", CLUSTER_RADIUS, PRIMARY_RADIUS, CLUSTER_FRACTION,
                                        seed=a.seed + k) for k in range(1, n_clusters)]  # fmt: skip
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    reach = max(float(np.max(np.linalg.norm(c.positions, axis=1) + c.radii)) for c in clusters)
    v_bed = n_clusters * 4.0 / 3.0 * math.pi * CLUSTER_RADIUS**3 / 0.6  # FCC-ish 0.6 of the die
    die_r = max((v_bed / (2.0 * math.pi * DIE_ASPECT)) ** (1.0 / 3.0), 2.5 * CLUSTER_RADIUS)
    rng = np.random.default_rng(a.seed)
    centres, _ = lattice_in_cylinder(rng, n_clusters, reach, reach, die_r, 0.0,
                                     spacing_factor=CLUSTER_SPACING, jitter=CLUSTER_JITTER,
                                     arrangement="fcc")  # fmt: skip
    pos, rad, pairs, owner = [], [], [], []
    off = 0
    for k, (c, x0) in enumerate(zip(clusters, centres, strict=True)):
        pos.append(c.positions + x0)
        rad.append(c.radii)
        pairs.append(c.bonds + off)
        owner.append(np.full(len(c.radii), k))
        off += len(c.radii)
    pos, rad = np.vstack(pos), np.concatenate(rad)
    pairs = np.vstack(pairs)
    # start packed: the bed resting on the lower punch, the die closed around the lattice
    pos[:, 2] -= float((pos[:, 2] - rad).min()) - WALL_GAP * PRIMARY_RADIUS
    die_r = float((np.hypot(pos[:, 0], pos[:, 1]) + rad).max()) + WALL_GAP * PRIMARY_RADIUS
    h0 = float((pos[:, 2] + rad).max())
    place_s = time.perf_counter() - t0
    # no overlaps anywhere at the start (clusters relax to <= 1e-4 r internally)
    return {"positions": pos, "radii": rad, "pairs": pairs, "owner": np.concatenate(owner),
            "n_clusters": n_clusters, "die_radius": die_r, "h0": h0, "cluster_build_s": build_s,
            "placement_s": place_s, "cluster_report": first.report(),
            "solid_fraction_h0": solid_fraction(rad, die_r, h0),
            "bonds_per_primary": len(pairs) / len(rad)}  # fmt: skip


def solid_fraction(radii, die_radius: float, height: float) -> float:
    """Primary volume / die volume below ``height`` [1]."""
    return float(np.sum(4.0 / 3.0 * math.pi * radii**3) / (math.pi * die_radius**2 * height))


def make_bonds_for(bed, variant: str):
    from dem.bonds import make_bonds

    if variant == "b":
        return None
    p = bed["pairs"]
    b = make_bonds(p[:, 0], p[:, 1], bed["radii"], BOND_SN, BOND_ST, BOND_SIGMA_C, BOND_TAU_C,
                   damping_ratio=BOND_DAMPING)  # fmt: skip
    if variant == "c":
        b.mark_broken()
    return b


def make_walls(bed, speed: float, model: str, pull_off: float):
    from dem.walls import Cylinder, Prescribed, Punch

    _, steel, inter = materials(model, pull_off)
    d = 2.0 * (bed["die_radius"] + PRIMARY_RADIUS)
    return [
        Punch(name="lower_punch", material=steel, interactions=inter, facing="up", diameter=d,
              face_z=0.0),
        Cylinder(name="die", material=steel, interactions=inter, radius=bed["die_radius"]),
        Punch(name="upper_punch", material=steel, interactions=inter, facing="down", diameter=d,
              face_z=bed["h0"], motion=Prescribed.constant((0.0, 0.0, -speed))),
    ]  # fmt: skip


def make_sim(a, bed, variant: str, threads: int, dt: float, speed: float, check: bool = True):
    from dem.simulation import Simulation

    pgs, _, _ = materials(a.model, a.pull_off)
    n = len(bed["radii"])
    return Simulation(bed["positions"], bed["radii"], np.zeros(n, np.int64), [pgs],
                      walls=make_walls(bed, speed, a.model, a.pull_off), time_step=dt,
                      gravity=(0.0, 0.0, 0.0 if a.no_gravity else -9.81),
                      normal_model=a.model, rolling_model=a.rolling, threads=threads,
                      bonds=make_bonds_for(bed, variant), check_time_step=check)  # fmt: skip


def choose_time_step(a, bed, probe) -> tuple[float, float, dict]:
    """dt = min over DT_RULE of fraction x estimate (Simulation.critical_time_steps() and
    dem.bonds.bond_critical_time_step); the punch speed follows from dt, and the impact speed
    of the Hertz estimate from the punch speed, so iterate (converges in 2-3 passes)."""
    from dem.bonds import bond_critical_time_step
    from dem.walls import Prescribed

    bond = bond_critical_time_step(probe.radii, probe.masses, probe.inertia, make_bonds_for(bed, "a"))
    speed = 0.1
    for _ in range(5):
        probe.set_wall_motion("upper_punch", Prescribed.constant((0.0, 0.0, -speed)))
        est = {**probe.critical_time_steps(), "bond": bond["critical"]}
        dt = min(f * est[k] for k, f in DT_RULE.items() if k in est and math.isfinite(est[k]))
        new = a.strain * bed["h0"] / (a.stroke_steps * dt)
        done = abs(new - speed) < 1e-6 * speed
        speed = new
        if done:
            break
    limiting = min((k for k in DT_RULE if k in est and math.isfinite(est[k])),
                   key=lambda k: DT_RULE[k] * est[k])  # fmt: skip
    return dt, speed, {"estimates_s": est, "bond_estimates_s": bond, "rule": DT_RULE,
                       "limiting": limiting}  # fmt: skip


# ------------------------------------------------------------------------------ measurements
# Every array of dem.bond_model.Bonds, by what it scales with (memory_figures checks that none
# is left out): per bond, shared (the parameter-set table, a few rows), per particle (CSR starts).
BOND_ARRAYS_PER_BOND = ("j", "j_bond", "set_index", "strength", "state", "intact", "out")
BOND_ARRAYS_SHARED = ("sets",)
BOND_ARRAYS_PER_PARTICLE = ("i_start", "j_start")
# The layout before the compact one (measured with this script, --quick, 5,287 bonds): B per bond
LEGACY_BYTES_PER_BOND = {"i": 8, "j": 8, "table": 72, "fn": 8, "fs": 24, "mt": 24, "mb": 24,
                         "intact": 1, "break_step": 8, "break_mode": 1, "break_pos": 24, "out": 96,
                         "p_bond": 16, "p_side": 2}  # fmt: skip


def bond_memory(b) -> dict:
    """Bytes of every array of a Bonds object: per bond (total / bonds), shared, per particle."""
    nb = b.n_bonds
    arrays = {name: v for name, v in vars(b).items() if isinstance(v, np.ndarray)}
    unknown = set(arrays) - set(BOND_ARRAYS_PER_BOND + BOND_ARRAYS_SHARED + BOND_ARRAYS_PER_PARTICLE)
    if unknown:
        raise RuntimeError(f"memory accounting: unclassified Bonds arrays {sorted(unknown)}")
    per_bond = {k: int(arrays[k].nbytes) for k in BOND_ARRAYS_PER_BOND}
    return {"bond_arrays_bytes": per_bond,
            "bond_array_bytes_per_bond": {k: v / nb for k, v in per_bond.items()} if nb else {},
            "bond_bytes_per_bond": sum(per_bond.values()) / nb if nb else None,
            "bond_shared_arrays_bytes": {k: int(arrays[k].nbytes) for k in BOND_ARRAYS_SHARED},
            "bond_parameter_sets": int(b.sets.shape[0]),
            "bond_per_particle_arrays_bytes": {k: int(arrays[k].nbytes)
                                               for k in BOND_ARRAYS_PER_PARTICLE}}  # fmt: skip


def memory_figures(sim, bed=None) -> dict:
    """Bytes per bond (every per-bond array of the Bonds object) and per contact-history row;
    with ``bed``, also for the same bonds with Weibull-scattered strengths (kept per bond)."""
    b, nl = sim.bonds, sim.nl
    mem = bond_memory(b)
    scattered = None
    if bed is not None and b.n_bonds:
        from dem.bonds import make_bonds, weibull_strengths

        p, nbp = bed["pairs"], len(bed["pairs"])
        sb = make_bonds(p[:, 0], p[:, 1], bed["radii"], BOND_SN, BOND_ST,
                        weibull_strengths(nbp, BOND_SIGMA_C, 5.0, 1),
                        weibull_strengths(nbp, BOND_TAU_C, 5.0, 2), damping_ratio=BOND_DAMPING)  # fmt: skip
        scattered = bond_memory(sb)
    rows = nl.capacity
    row_b = nl.hist.nbytes / rows + nl.pair_j.nbytes / rows + nl.jt_pair.nbytes / rows
    nl_total = nl.hist.nbytes + nl.pair_j.nbytes + nl.jt_pair.nbytes + nl.row_start.nbytes \
        + nl.jt_start.nbytes  # fmt: skip
    nw = len(sim.walls)
    return {
        **mem,
        "bond_bytes_per_bond_scattered_strengths": scattered["bond_bytes_per_bond"] if scattered else None,
        "bond_array_bytes_per_bond_scattered_strengths": scattered["bond_array_bytes_per_bond"]
        if scattered else None,
        "legacy_bond_bytes_per_bond": LEGACY_BYTES_PER_BOND,
        "contact_row_bytes": row_b,
        "contact_row_parts": {"hist": nl.hist.nbytes / rows, "pair_j": nl.pair_j.nbytes / rows,
                              "jt_pair": nl.jt_pair.nbytes / rows},  # fmt: skip
        "nl_capacity_rows": rows,
        "nl_listed_pairs": nl.n_pairs,
        "nl_bytes_per_listed_pair": nl_total / max(nl.n_pairs, 1),
        "wall_history_bytes_per_particle": (sim.wall_hist.nbytes + sim.wall_flag.nbytes) / sim.n,
        "walls": nw,
    }


def bonded_pairs_listed(sim) -> dict:
    """How many bonded pairs the neighbour list also holds (overlay: they are evaluated by the
    contact pass too) and how many overlap."""
    b, nl = sim.bonds, sim.nl
    if not b.n_bonds:
        return {}
    rs = nl.row_start
    listed = 0
    for i, j in zip(b.i, b.j, strict=True):
        row = nl.pair_j[rs[i]:rs[i + 1]]
        k = np.searchsorted(row, j)
        listed += int(k < len(row) and row[k] == j)
    d = np.linalg.norm(sim.positions[b.i] - sim.positions[b.j], axis=1)
    over = d < sim.radii[b.i] + sim.radii[b.j]
    return {"bonded_pairs_in_neighbour_list": listed / b.n_bonds,
            "bonded_pairs_overlapping": float(over.mean()),
            "intact_bonds_overlapping": float(over[b.intact != 0].mean()) if b.intact.any() else 0.0}


def _median_time(fn, reps: int, prepare=None) -> float:
    ts = []
    for _ in range(reps):
        if prepare is not None:
            prepare()
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


_CONTACT_PASSES: dict = {}


def _contact_pass(normal_model: int, rolling_model: int):
    """``dem.forces.pair_forces`` with the two models as compile-time constants, as the step
    loop calls it (called from Python with plain ints, its ``literally`` arguments would
    re-dispatch on every call)."""
    key = (normal_model, rolling_model)
    if key not in _CONTACT_PASSES:
        import numba

        from dem.forces import pair_forces

        nm, rm = key

        @numba.njit(nogil=True, error_model="numpy")
        def contact_pass(pos, vel, omega, radius, mass, inertia, species, row_start, pair_j, hist,
                         table, dt, force, torque):  # fmt: skip
            pair_forces(pos, vel, omega, radius, mass, inertia, species, row_start, pair_j, hist,
                        table, nm, rm, dt, force, torque)  # fmt: skip

        _CONTACT_PASSES[key] = contact_pass
    return _CONTACT_PASSES[key]


def kernel_timings(sim, threads: list[int], reps: int) -> dict:
    """Direct timings of the contact pass (pair_forces) and the bond pass (bond_forces +
    gather_bond_forces) on the current arrays, on copies of every state they write."""
    import numba

    from dem.bonds import SET_DAMPING, bond_forces, gather_bond_forces
    from dem.contact_laws import NORMAL_MODELS, ROLLING_MODELS

    nl, b = sim.nl, sim.bonds
    contact_pass = _contact_pass(NORMAL_MODELS[sim.normal_model], ROLLING_MODELS[sim.rolling_model])
    hist = nl.hist.copy()
    force = np.zeros_like(sim.force)
    torque = np.zeros_like(sim.torque)
    parts = (sim.positions, sim.velocities, sim.angular_velocities, sim.radii, sim.masses,
             sim.inertia)  # fmt: skip
    state0 = [x.copy() for x in b.state_arrays()]
    state = [x.copy() for x in state0]

    def reset_hist():
        hist[:] = nl.hist

    def reset_bonds():
        for w, s0 in zip(state, state0, strict=True):
            w[:] = s0

    def contact():
        contact_pass(*parts, sim.species, nl.row_start, nl.pair_j, hist, sim.table, sim.dt, force,
                     torque)  # fmt: skip

    # state_arrays(): (i_start, j, set_index, sets, strength, state, intact, out)
    out, intact = state[7], state[6]

    def bond_pass():
        bond_forces(*parts, *state, sim.dt, sim.step + 1, force, torque)

    undamped = [x.copy() for x in state0]
    undamped[3][:, SET_DAMPING] = 0.0  # the parameter sets: damping ratio 0 (no damping terms)

    def reset_undamped():
        for w, s0 in zip(undamped[5:], state0[5:], strict=True):
            w[:] = s0

    def bond_pass_undamped():
        bond_forces(*parts, *undamped, sim.dt, sim.step + 1, force, torque)

    def gather():
        gather_bond_forces(b.j_start, b.j_bond, intact, out, force, torque)

    n_contacts = sim.contact_count()
    n_intact = int(b.intact.sum())
    res = {"listed_pairs": nl.n_pairs, "contacts": n_contacts, "bonds": b.n_bonds,
           "intact_bonds": n_intact, "by_threads": {}}  # fmt: skip
    for t in threads:
        if t > numba.config.NUMBA_NUM_THREADS:
            continue
        numba.set_num_threads(t)
        reset_hist()
        contact()  # compile / warm
        if b.n_bonds:
            reset_bonds()
            bond_pass()
            gather()
        tc = _median_time(contact, reps, reset_hist)
        r = {"pair_forces_s": tc,
             "ns_per_listed_pair": 1e9 * tc / max(nl.n_pairs, 1),
             "ns_per_contact": 1e9 * tc / n_contacts if n_contacts else None}  # fmt: skip
        if b.n_bonds:
            tb = _median_time(bond_pass, reps, reset_bonds)
            tg = _median_time(gather, reps)
            tu = _median_time(bond_pass_undamped, reps, reset_undamped)
            r.update(bond_forces_s=tb, gather_bond_forces_s=tg, bond_forces_undamped_s=tu,
                     ns_per_intact_bond_undamped=1e9 * (tu + tg) / max(n_intact, 1),
                     ns_per_bond=1e9 * (tb + tg) / b.n_bonds,
                     ns_per_intact_bond=1e9 * (tb + tg) / max(n_intact, 1),
                     bond_pass_over_contact_pass=(tb + tg) / tc)
        res["by_threads"][t] = r
    return res


def end_stats(sim) -> dict:
    out = {"step": int(sim.step), "contacts": int(sim.contact_count()),
           "coordination": float(sim.coordination_number()),
           "intact_bonds": int(sim.bonds.intact.sum()), "bonds": sim.bonds.n_bonds,
           "upper_punch_z": float(sim.wall_position("upper_punch")[2]),
           "upper_punch_force_z": float(sim.wall_force("upper_punch")[2]),
           "lower_punch_force_z": float(sim.wall_force("lower_punch")[2]),
           "die_force_z": float(sim.wall_force("die")[2]),
           "solid_fraction_end": solid_fraction(sim.radii, sim.walls[sim.wall_names.index("die")].radius,
                                                float(sim.wall_position("upper_punch")[2])),
           "kinetic_energy": float(sim.kinetic_energy()),
           "stability_number": float(sim.stability_number),
           "neighbour_builds": int(sim.nl.builds), "nl_grows": int(sim.nl.grows)}  # fmt: skip
    brk = sim.bond_breaks()
    out["broken_tension"] = int(np.sum(brk["mode"] == 1))
    out["broken_shear"] = int(np.sum(brk["mode"] == 2))
    return out


def timed_run(a, bed, variant, threads, dt, speed) -> tuple[dict, object]:
    """``a.reps`` fresh simulations of one (variant, threads), each over ``a.steps`` steps with
    20 records; returns the median run (and the last simulation)."""
    holder = {}

    def go():
        t0 = time.perf_counter()
        sim = make_sim(a, bed, variant, threads, dt, speed)
        setup = time.perf_counter() - t0
        b0 = sim.nl.builds
        t0 = time.perf_counter()
        sim.run(a.steps, record_every=max(1, a.steps // 20))
        loop = time.perf_counter() - t0
        holder["sim"] = sim
        h = sim.history()
        res = {"variant": variant, "threads": threads, "steps": a.steps, "setup_s": setup,
               "loop_s": loop, "builds_in_loop": sim.nl.builds - b0,
               "mean_contacts": float(h["n_contacts"].mean()),
               "mean_intact_bonds": float(h["intact_bonds"].mean())}  # fmt: skip
        res["us_per_step"] = 1e6 * loop / a.steps
        res["particle_steps_per_s"] = sim.n * a.steps / loop
        res.update(end_stats(sim))
        return res

    reps = []
    try:
        for _ in range(a.reps):
            reps.append(watched(go))
    except Exception as exc:  # a failed variant is reported, the others still run
        err = f"{type(exc).__name__}: {exc}"
        return {"variant": variant, "threads": threads, "ok": False, "error": err}, holder.get("sim")
    res = dict(sorted(reps, key=lambda r: r["loop_s"])[(len(reps) - 1) // 2])
    res.update(ok=True, reps=len(reps), loop_s_all=[r["loop_s"] for r in reps],
               others_cores=max(r["others_cores"] or 0.0 for r in reps))  # fmt: skip
    return res, holder.get("sim")


def write_json(path: Path, doc: dict) -> None:
    """Atomic: write a temporary file next to it, then rename."""
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(doc, indent=1, default=_jsonable))
    os.replace(tmp, path)


def _jsonable(x):
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)


def spec_check(kernels: dict, memory: dict, comparison: dict) -> dict:
    """'Bonds must not cost more than the contacts they replace': time per bond (bond pass) vs
    time per contact (contact pass) on the same arrays, memory per bond vs per history row."""
    out = {"memory_bond_over_contact_row": (memory["bond_bytes_per_bond"] or 0)
           / memory["contact_row_bytes"], "time": {}}  # fmt: skip
    k = kernels.get("end of the (a) stroke")
    if k:
        for t, r in k["by_threads"].items():
            if r.get("ns_per_intact_bond") and r.get("ns_per_contact"):
                out["time"][t] = {
                    "ns_per_intact_bond": r["ns_per_intact_bond"],
                    "ns_per_contact": r["ns_per_contact"],
                    "ns_per_listed_pair": r["ns_per_listed_pair"],
                    "bond_over_contact": r["ns_per_intact_bond"] / r["ns_per_contact"],
                }
    out["step_c_over_b"] = {t: v.get("c_over_b") for t, v in comparison.items()}
    return out


# ------------------------------------------------------------------------------ report
def _f(x, fmt="{:.3g}"):
    return "-" if x is None else fmt.format(x)


def print_report(doc: dict) -> None:
    s, m = doc["setup"], doc["memory"]
    print("\n== Bonded-cluster compaction: " + doc["workload"]["summary"])
    print(f"set-up: clusters {s['cluster_build_s']:.2f} s ({s['n_clusters']} x ~"
          f"{s['primaries_per_cluster']}), placement {s['placement_s']:.3f} s, "
          f"neighbour build (warm) {s['nl_build_warm_s'] * 1e3:.1f} ms, "
          f"Simulation() warm {s['sim_setup_warm_s']:.2f} s")
    c = doc["compile"]
    print(f"compile: cold construction {c['cold_setup_s']:.1f} s + first {c['warmup_steps']} steps "
          f"{c['cold_run_s']:.2f} s vs warm {c['warm_setup_s']:.2f} s + {c['warm_run_s']:.2f} s "
          f"-> compile/cache-load ~{c['compile_est_s']:.1f} s ({c['cache']})")
    print(f"bonds per primary {s['bonds_per_primary']:.3f}; memory: {_f(m['bond_bytes_per_bond'], '{:.0f}')}"
          f" B per bond, {m['contact_row_bytes']:.0f} B per contact-history row "
          f"(hist {m['contact_row_parts']['hist']:.0f} + pair_j {m['contact_row_parts']['pair_j']:.0f}"
          f" + jt_pair {m['contact_row_parts']['jt_pair']:.0f}; {m['nl_bytes_per_listed_pair']:.0f} B"
          f" per listed pair incl. spare capacity)")
    if m.get("bond_array_bytes_per_bond"):
        print("bytes per bond by array: " + " + ".join(
            f"{k} {v:.3g}" for k, v in m["bond_array_bytes_per_bond"].items())
            + f" = {m['bond_bytes_per_bond']:.1f} B; shared: parameter sets "
            f"{m['bond_parameter_sets']} x 48 B; per particle: "
            + ", ".join(f"{k} {v} B" for k, v in m["bond_per_particle_arrays_bytes"].items()))
        sc = m.get("bond_array_bytes_per_bond_scattered_strengths")
        if sc:
            print("  the same bonds with Weibull-scattered strengths (kept per bond): "
                  + " + ".join(f"{k} {v:.3g}" for k, v in sc.items())
                  + f" = {m['bond_bytes_per_bond_scattered_strengths']:.1f} B")
        print(f"  (the layout before: {sum(m['legacy_bond_bytes_per_bond'].values())} B per bond: "
              + " + ".join(f"{k} {v}" for k, v in m["legacy_bond_bytes_per_bond"].items()) + ")")
    print("\n| variant | threads | us/step | particle-steps/s | 2-thr eff. | contacts end | Z end "
          "| bonds intact end | punch F_z end [N] | others cores |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    t1 = {r["variant"]: r["loop_s"] for r in doc["runs"] if r.get("ok") and r["threads"] == 1}
    for r in doc["runs"]:
        if not r.get("ok"):
            print(f"| {r['variant']} | {r['threads']} | FAILED: {r['error']} |||||||")
            continue
        eff = t1[r["variant"]] / (r["threads"] * r["loop_s"]) if r["threads"] > 1 and \
            r["variant"] in t1 else None  # fmt: skip
        busy = r.get("others_cores")
        mark = " *" if (busy or 0) > BUSY_CORES else ""
        print(f"| {r['variant']} | {r['threads']} | {r['us_per_step']:.0f} | "
              f"{r['particle_steps_per_s']:.3g} | {_f(eff, '{:.0%}')} | {r['contacts']} | "
              f"{r['coordination']:.2f} | {r['intact_bonds']}/{r['bonds']} | "
              f"{r['upper_punch_force_z']:.4g} | {_f(busy, '{:.2f}')}{mark} |")
    cmp_ = doc["comparison"]
    if cmp_:
        print("\nStep cost, same thread count: " + "; ".join(
            f"{t} thr: a/b {_f(v.get('a_over_b'))}, c/b {_f(v.get('c_over_b'))}, "
            f"(a-b) per bond {_f(v.get('a_minus_b_ns_per_bond'))} ns vs b per contact "
            f"{_f(v.get('b_ns_per_contact'))} ns" for t, v in cmp_.items()))
    for where, k in doc["kernels"].items():
        busy = k.get("others_cores")
        mark = " * machine busy, timings suspect" if (busy or 0) > BUSY_CORES else ""
        print(f"\nkernels at the {where} ({k['listed_pairs']} listed pairs, {k['contacts']} contacts, "
              f"{k['intact_bonds']}/{k['bonds']} bonds intact; others used {_f(busy, '{:.2f}')} "
              f"cores{mark}):")
        print("| threads | pair_forces ms | ns/listed pair | ns/contact | bond pass ms | ns/bond "
              "| ns/intact bond | same, no bond damping | bond pass / contact pass |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for t, r in k["by_threads"].items():
            tb = r.get("bond_forces_s", 0) + r.get("gather_bond_forces_s", 0)
            print(f"| {t} | {r['pair_forces_s'] * 1e3:.3f} | {r['ns_per_listed_pair']:.1f} | "
                  f"{_f(r['ns_per_contact'], '{:.1f}')} | {tb * 1e3:.3f} | "
                  f"{_f(r.get('ns_per_bond'), '{:.1f}')} | "
                  f"{_f(r.get('ns_per_intact_bond'), '{:.1f}')} | "
                  f"{_f(r.get('ns_per_intact_bond_undamped'), '{:.1f}')} | "
                  f"{_f(r.get('bond_pass_over_contact_pass'), '{:.2f}')} |")
    sc = doc["spec_check"]
    end_busy = (doc["kernels"].get("end of the (a) stroke", {}).get("others_cores") or 0) > BUSY_CORES
    print("\n'Bonds must not cost more than the contacts they replace':")
    for t, r in sc["time"].items():
        verdict = "OK" if r["bond_over_contact"] <= 1 else "MORE"
        print(f"- time, {t} thr, end of stroke: {r['ns_per_intact_bond']:.1f} ns per intact bond "
              f"vs {r['ns_per_contact']:.1f} ns per contact ({r['ns_per_listed_pair']:.1f} per listed "
              f"pair): x{r['bond_over_contact']:.2f} {verdict}{' (machine busy)' if end_busy else ''}")
    mr = sc["memory_bond_over_contact_row"]
    print(f"- memory: {m['bond_bytes_per_bond']:.0f} B per bond vs {m['contact_row_bytes']:.0f} B per "
          f"contact-history row: x{mr:.2f} {'OK' if mr <= 1 else 'MORE'}")
    ms = m.get("bond_bytes_per_bond_scattered_strengths")
    if ms:
        r = ms / m["contact_row_bytes"]
        print(f"- memory with per-bond (Weibull) strengths: {ms:.0f} B per bond: x{r:.2f} "
              f"{'OK' if r <= 1 else 'MORE'}")
    for t, v in sc["step_c_over_b"].items():
        if v:
            print(f"- carrying bonds that are all broken, {t} thr: step time x{v:.2f} of no bonds")
    print()
    for note in doc["notes"]:
        print(f"- {note}")


# ------------------------------------------------------------------------------ main
def main(argv=None) -> int:
    a = parse_args(argv)
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    per_cluster = 256  # at the default cluster size; the built count is reported
    n_clusters = a.clusters or math.ceil(a.primaries / per_cluster)
    est = estimate_s(a, n_clusters * per_cluster, n_clusters)
    print(f"[bonded] ~{n_clusters * per_cluster} primaries in {n_clusters} clusters, {a.steps} timed "
          f"steps x variants {','.join(a.variants)} x threads {a.threads}: estimated "
          f"{est['total_s'] / 60:.1f} min on a quiet 2-core machine (runs {est['runs_s'] / 60:.1f} "
          f"min, compile {est['compile_s']:.0f} s; assumed particle-steps/s: "
          + ", ".join(f"({v}) {t} thr {r:.2g}" for (v, t), r in EST_RATE.items()) + ")",
          flush=True)  # fmt: skip
    if a.estimate:
        return 0
    cache = out / "numba_cache_bonded"
    cache_state = "kept cache (cold = cache load)" if a.keep_numba_cache and cache.exists() \
        else "empty cache (cold = compile)"  # fmt: skip
    if not a.keep_numba_cache and cache.exists():
        shutil.rmtree(cache)
    os.environ["NUMBA_CACHE_DIR"] = str(cache)  # before numba is imported

    notes: list[str] = []
    t0 = time.perf_counter()
    import numba

    import dem.simulation  # noqa: F401  (the engine)

    import_s = time.perf_counter() - t0
    info = machine_info()
    bed = build_bed(a)
    n = len(bed["radii"])
    print(f"[bonded] {n} primaries, {len(bed['pairs'])} bonds ({bed['bonds_per_primary']:.3f} per "
          f"primary), die radius {bed['die_radius'] * 1e3:.3f} mm, H0 {bed['h0'] * 1e3:.3f} mm, solid "
          f"fraction {bed['solid_fraction_h0']:.3f}; "
          f"clusters built in {bed['cluster_build_s']:.2f} s", flush=True)  # fmt: skip

    # cold: the first construction compiles the neighbour and step kernels (or loads them from
    # the cache); critical_time_steps() compiles the contact statistics
    t0 = time.perf_counter()
    probe = make_sim(a, bed, "a", 1, 1e-12, 0.1, check=False)
    cold_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    dt, speed, dtinfo = choose_time_step(a, bed, probe)
    cold_dt = time.perf_counter() - t0
    del probe
    print(f"[bonded] dt {dt:.4g} s (limited by {dtinfo['limiting']}), punch speed {speed:.4g} m/s; "
          f"first construction {cold_setup:.1f} s", flush=True)  # fmt: skip
    w = min(a.warmup_steps, a.steps)
    t0 = time.perf_counter()
    cold = make_sim(a, bed, "a", 1, dt, speed)
    cold_setup2 = time.perf_counter() - t0
    t0 = time.perf_counter()
    cold.run(w, record_every=w)
    cold_run = time.perf_counter() - t0
    t0 = time.perf_counter()
    warm = make_sim(a, bed, "a", 1, dt, speed)
    warm_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    warm.run(w, record_every=w)
    warm_run = time.perf_counter() - t0
    t0 = time.perf_counter()
    warm.nl.build(warm.positions, warm.radii)
    nl_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    choose_time_step(a, bed, warm)  # the warm twin of the probe's estimates
    warm_dt = time.perf_counter() - t0
    compile_est = max(0.0, (cold_setup - warm_setup) + (cold_dt - warm_dt) + (cold_run - warm_run))
    start = make_sim(a, bed, "a", 1, dt, speed)  # initial state, for memory and kernel timings
    memory = memory_figures(start, bed)
    overlay = bonded_pairs_listed(start)
    del cold, warm

    runs, final = [], {}
    t_start = time.perf_counter()
    total_runs = len(a.variants) * len(a.threads)
    for v in a.variants:
        for t in a.threads:
            if t > numba.config.NUMBA_NUM_THREADS:
                notes.append(f"skipped {t} threads: NUMBA_NUM_THREADS is {numba.config.NUMBA_NUM_THREADS}")
                continue
            res, sim = timed_run(a, bed, v, t, dt, speed)
            runs.append(res)
            if sim is not None:
                final[(v, t)] = sim
            done = len(runs)
            el = time.perf_counter() - t_start
            msg = (f"loop {res['loop_s']:.1f} s, {res['particle_steps_per_s']:.3g} particle-steps/s, "
                   f"{res['intact_bonds']}/{res['bonds']} bonds intact" if res["ok"] else res["error"])
            print(f"[bonded] ({v}) {t} thr: {msg}; ~{el / done * (total_runs - done) / 60:.1f} min of "
                  f"runs left", flush=True)  # fmt: skip

    # checks: (c) == (b) bitwise (the broken bonds add exact zeros); threads agree bitwise
    for t in a.threads:
        if ("b", t) in final and ("c", t) in final:
            same = np.array_equal(final["b", t].positions, final["c", t].positions)
            notes.append(f"(c) all-broken bonds vs (b) no bonds, {t} thr: final positions "
                         f"{'bit-identical' if same else 'DIFFER'}")
    for v in a.variants:
        ts = [t for t in a.threads if (v, t) in final]
        if len(ts) > 1:
            same = all(np.array_equal(final[v, ts[0]].positions, final[v, t].positions) for t in ts)
            notes.append(f"({v}) threads {ts}: final positions {'bit-identical' if same else 'DIFFER'}")

    comparison = {}
    by = {(r["variant"], r["threads"]): r for r in runs if r.get("ok")}
    nb = len(bed["pairs"])
    for t in a.threads:
        ra, rb, rc = by.get(("a", t)), by.get(("b", t)), by.get(("c", t))
        if rb is None:
            continue
        cmp_t = {"b_ns_per_contact": 1e3 * rb["us_per_step"] / max(rb["mean_contacts"], 1)}
        if ra:
            cmp_t["a_over_b"] = ra["loop_s"] / rb["loop_s"]
            cmp_t["a_minus_b_ns_per_bond"] = (1e3 * (ra["us_per_step"] - rb["us_per_step"])
                                              / max(ra["mean_intact_bonds"], 1))  # fmt: skip
        if rc:
            cmp_t["c_over_b"] = rc["loop_s"] / rb["loop_s"]
            cmp_t["c_minus_b_ns_per_bond"] = 1e3 * (rc["us_per_step"] - rb["us_per_step"]) / nb
        comparison[t] = cmp_t

    kernels = {"start of the stroke": watched(kernel_timings, start, a.threads, a.kernel_reps)}
    end_a = final.get(("a", max(a.threads))) or final.get(("a", min(a.threads)))
    if end_a is not None:
        kernels["end of the (a) stroke"] = watched(kernel_timings, end_a, a.threads, a.kernel_reps)
    spec = spec_check(kernels, memory, comparison)
    notes.append("(a)-(b) mixes two trajectories (without bonds the clusters fall apart, so the "
                 "contacts differ); the kernel tables compare the passes on the same arrays.")
    notes.append("Overlay (EDEM): every bonded pair is also in the neighbour list and goes "
                 "through the contact pass; bonds replace no contacts "
                 f"({_f(overlay.get('bonded_pairs_in_neighbour_list'), '{:.0%}')} of bonded pairs "
                 f"listed, {_f(overlay.get('bonded_pairs_overlapping'), '{:.0%}')} overlapping at "
                 "the start).")  # fmt: skip
    busy = [r for r in runs if (r.get("others_cores") or 0) > BUSY_CORES]
    if busy:
        notes.append("machine busy (timings suspect, * in the table): " + ", ".join(
            f"({r['variant']}) {r['threads']} thr {r['others_cores']:.2f} cores" for r in busy))

    rep = bed["cluster_report"]
    doc = {
        "machine": info,
        "args": vars(a),
        "workload": {
            "summary": (f"{n} primaries r = {PRIMARY_RADIUS * 1e6:.0f} um in {bed['n_clusters']} "
                        f"clusters, {a.model} + {a.rolling} rolling, bonds S_n {BOND_SN:.3g} "
                        f"S_t {BOND_ST:.3g} N/m3, dt {dt:.3g} s, punch {speed:.3g} m/s, "
                        f"strain {a.strain:.0%} over {a.stroke_steps} steps, {a.steps} timed"),
            "primaries": n, "clusters": bed["n_clusters"], "primary_radius_m": PRIMARY_RADIUS,
            "cluster_radius_m": CLUSTER_RADIUS, "cluster_solid_fraction": CLUSTER_FRACTION,
            "die_radius_m": bed["die_radius"], "h0_m": bed["h0"], "strain": a.strain,
            "stroke_steps": a.stroke_steps, "time_step_s": dt, "punch_speed_m_s": speed,
            "time_step_choice": dtinfo, "model": a.model, "rolling": a.rolling,
            "shear_modulus_pa": SHEAR_MODULUS, "pull_off_n": a.pull_off if a.model == "eepa" else 0,
            "bond": {"S_n": BOND_SN, "S_t": BOND_ST, "sigma_c": BOND_SIGMA_C, "tau_c": BOND_TAU_C,
                     "damping_ratio": BOND_DAMPING, "radius_multiplier": 1.0},
            "gravity": not a.no_gravity,
        },
        "setup": {"import_s": import_s, "cluster_build_s": bed["cluster_build_s"],
                  "placement_s": bed["placement_s"], "n_clusters": bed["n_clusters"],
                  "primaries_per_cluster": rep["primary_count"], "cluster_report": rep,
                  "bonds": nb, "bonds_per_primary": bed["bonds_per_primary"],
                  "nl_build_warm_s": nl_build, "sim_setup_warm_s": warm_setup},
        "compile": {"cache": cache_state, "cold_setup_s": cold_setup, "time_step_probe_s": cold_dt,
                    "cold_setup_second_s": cold_setup2, "cold_run_s": cold_run,
                    "warm_setup_s": warm_setup, "warm_time_step_probe_s": warm_dt,
                    "warm_run_s": warm_run, "warmup_steps": w, "compile_est_s": compile_est},
        "memory": memory,
        "overlay": overlay,
        "runs": runs,
        "comparison": comparison,
        "kernels": kernels,
        "spec_check": spec,
        "estimate_s": est,
        "wall_s": time.perf_counter() - t_start,
        "notes": notes,
    }  # fmt: skip
    print_report(doc)
    path = out / f"bonded_compaction_{n}.json"
    write_json(path, doc)
    print(f"\nwritten: {path}")
    return 0 if all(r.get("ok") for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
