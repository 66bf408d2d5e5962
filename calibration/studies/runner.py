"""One study case run: fill, compaction to the target pressure, unloading, ejection, rest and a
diametrical compression, recording what the findings need (issue #7), into one netCDF file.

Reuses the press stages (:mod:`dem.press.stages`) and recorder, adding to every record the
strong-contact fabric <n_z^2> (F3); the hardness loop is that of
:func:`dem.press.hardness.hardness_test` (same turn, plates and break criterion) with frames
of the strong network (the two arches, F4) every ``frame_every`` force samples; the bond break
log of the whole run (time, position, species pair) goes into the file (F2, F4).
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import xarray as xr

from dem.analysis.break_detection import detect_break
from dem.analysis.tablet_strength import fell_newton_tensile_strength, pitt_tensile_strength
from dem.press.hardness import UPPER_PLATE, tester
from dem.press.records import STAGES, PressRecorder
from dem.press.snapshots import solid_fraction_map
from dem.press.stages import PressRun, compact, eject, rest, settle, unload

from .sections import pack_sections, section, thin_indices
from .statistics import arch_fit, strong_fabric_zz

__all__ = ["StudyRecorder", "run_case", "build_case_simulation"]


def _all_pairs(net):
    """Contacts and intact bonds together: i, j, force on i, point."""
    cat = np.concatenate
    return (
        cat([net.i, net.bond_i]).astype(np.int64),
        cat([net.j, net.bond_j]).astype(np.int64),
        cat([net.force.reshape(-1, 3), net.bond_force.reshape(-1, 3)]),
        cat([net.point.reshape(-1, 3), net.bond_point.reshape(-1, 3)]),
    )


MAP_RINGS = 8  # rings of the sections' density maps, as dem.press.snapshots.solid_fraction_map


def _normal_force(positions, i, j, f):
    """Normal force of each pair i-j [N], compression > 0, from the force ``f`` on i."""
    d = positions[j] - positions[i]
    return -np.einsum("ka,ka->k", f, d / np.linalg.norm(d, axis=1)[:, None])


class StudyRecorder(PressRecorder):
    """:class:`PressRecorder` rows plus ``strong_fabric_zz`` (contacts and bonds); with
    ``sections`` also the mid-plane section (:func:`.sections.section`) at every compaction
    record, in ``self.sections``."""

    def __init__(self, *args, sections: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        self.take_sections = bool(sections)
        self.sections: list[dict] = []
        self.map_grid = None  # (z_lower, layer height, layers) of the density maps, from the first section

    def measure(self, sim, stage: str, chains: bool = True) -> dict:
        row = super().measure(sim, stage, chains)
        net = sim.contacts()
        i, j, f, _ = _all_pairs(net)
        row["strong_fabric_zz"] = strong_fabric_zz(sim.positions, i, j, f)
        if self.take_sections and stage == "compaction":
            bond = np.concatenate([np.zeros(len(net.i), np.int8), np.ones(len(net.bond_i), np.int8)])
            fn = _normal_force(sim.positions, i, j, f) if i.size else np.zeros(0)
            sec = section(sim.positions, sim.radii, sim.species, i, j, fn, bond, sim.time, len(self.rows))
            sec["density_map"] = self._density_map(sim)
            self.sections.append(sec)
        return row

    def _density_map(self, sim):
        """r-z voxel solid fraction of the whole bed (8 rings to the die wall), on layers one
        mean diameter high fixed at the first section (the bed at compaction start)."""
        from dem.analysis.density_field import cylindrical_voxel_fraction

        if self.map_grid is None:
            lo = float((sim.positions[:, 2] - sim.radii).min())
            dz = 2.0 * float(sim.radii.mean())
            n = max(1, int(np.ceil((float((sim.positions[:, 2] + sim.radii).max()) - lo) / dz)))
            self.map_grid = (lo, dz, n)
        lo, dz, n = self.map_grid
        dr = self.tooling.radius / MAP_RINGS
        return cylindrical_voxel_fraction(sim.positions, sim.radii, (0.0, 0.0), lo, dr, MAP_RINGS, dz, n,
                                          voxel_size=0.4 * float(sim.radii.min()))  # fmt: skip


def build_case_simulation(study: str, case: str, cfg_dict: dict, settings: dict, seed: int):
    """(simulation, run config, per-particle solid volume) of a case config dict."""
    from dem.config import build_simulation, config_from_dict

    cfg = config_from_dict(cfg_dict)
    if study != "particles":
        return build_simulation(cfg, threads=1), cfg, None
    return (*_multisphere_simulation(cfg, case, settings, seed),)


def _multisphere_simulation(cfg, case: str, settings: dict, seed: int):
    from dem.bond_model import make_bonds
    from dem.config_press import check_fill
    from dem.multisphere_clusters import build_multisphere_cluster
    from dem.rigid_bodies import RigidBodies
    from dem.simulation import Simulation

    from .cases import multisphere_primary, place_granules

    scale, sub = settings["scale"], settings["particles"]
    prim = multisphere_primary(case, scale["primary_radius"], sub["overlap_ratio"], sub["spheroid_aspect"])
    species = cfg.species_names.index(sub["material"])
    dens = np.array([m.density for m in cfg.materials])
    built = [
        build_multisphere_cluster(
            prim, "sphere", scale["outer_size"], sub["target_solid_fraction"], seed=int(seed) * 1000 + k
        )
        for k in range(int(sub["granules"]))
    ]
    bound = [float(np.max(np.linalg.norm(c.positions, axis=1) + c.radii)) for c in built]
    tool = cfg.press.tooling
    centres = place_granules(seed, bound, tool.radius, max(scale["fill_height"], 2.05 * max(bound)))
    bodies, bi, bj, vol, start = None, [], [], [], 0
    for c, x0 in zip(built, centres, strict=True):
        b = RigidBodies.from_cluster(c, dens, species_of_tag={int(t): species for t in set(c.body_material)})
        b.centre = b.centre + x0
        bodies = b if bodies is None else bodies.concatenate(b)
        bi.append(c.bonds[:, 0] + start)
        bj.append(c.bonds[:, 1] + start)
        per = np.array([p.volume / s.count for p, s in zip(c.shape_properties, c.shapes, strict=True)])
        vol.append(per[c.body_shape][c.body])
        start += len(c.radii)
    pos, _, _ = bodies.member_state()
    r = bodies.member_radius
    spec = cfg.bonds
    bonds = make_bonds(
        np.concatenate(bi),
        np.concatenate(bj),
        r,
        float(spec.normal_stiffness[0]),
        float(spec.shear_stiffness[0]),
        float(np.mean(spec.sigma_c)),
        float(np.mean(spec.tau_c)),
        float(spec.radius_multiplier[0]),
        float(spec.damping_ratio[0]),
    )
    walls = tool.walls(check_fill(pos, r, tool))
    sim = Simulation.from_bodies(
        bodies,
        list(cfg.materials),
        walls=walls,
        pair_overrides=dict(cfg.pair_overrides) or None,
        time_step=cfg.time_step,
        gravity=cfg.gravity,
        normal_model=cfg.normal_model,
        rolling_model=cfg.rolling_model,
        skin=cfg.skin,
        threads=1,
        max_overlap_fraction=cfg.max_overlap_fraction,
        check_interval=cfg.check_interval,
        bonds=bonds,
    )
    return sim, cfg, np.concatenate(vol)


def _frame(test, radius: float) -> dict:
    """Strong network of the turned tablet now: fabric along the loading axis and the arches;
    ``_pairs`` the keys i * n + j of the contacts and intact bonds, ``_mid`` their mid-points,
    ``_fn`` their normal forces, compression > 0 [N]."""
    i, j, f, pt = _all_pairs(test.contacts())
    out = {
        "fabric_zz": strong_fabric_zz(test.positions, i, j, f),
        "_pairs": i * test.n + j,
        "_mid": 0.5 * (test.positions[i] + test.positions[j]),
        "_fn": np.zeros(0),
    }
    if i.size == 0:
        return {**out, **arch_fit(np.zeros((0, 2)), np.zeros(0), radius)}
    out["_fn"] = _normal_force(test.positions, i, j, f)
    fn = np.abs(out["_fn"])
    strong = fn > fn.mean()
    out.update(arch_fit(pt[strong][:, 1:3], fn[strong], radius))
    out["_points"], out["_forces"] = pt[strong][:, 1:3], fn[strong]
    return out


def hardness_with_frames(
    crack_travel: float,
    sim,
    tool,
    plate_speed: float,
    max_travel: float | None,
    drop_fraction: float,
    sample_every: int,
    frame_every: int,
) -> dict:
    """:func:`dem.press.hardness.hardness_test` with strong-network frames (see module doc).
    Returns the curve, frames, hardness and tensile strength, the break log of the test (turned
    frame: the tablet centre at the origin, loading along z, tablet axis x) and ``broke``."""
    test, ext = tester(sim, tool, plate_speed)
    radius = 0.5 * ext["diameter"]
    travel = float(max_travel if max_travel is not None else 0.5 * ext["diameter"])
    span = 0.01 * ext["diameter"]
    z0 = float(test.wall_position(UPPER_PLATE)[2])
    start_step, t0 = test.step, test.time
    curve = {"time": [], "displacement": [], "force": [], "intact_bonds": []}
    frames, brk, k, peak_frame, prev, lost_t, lost_x = [], None, 0, None, None, [], []
    opened = np.zeros(0, np.int64)
    while True:
        test.run(sample_every)
        d = z0 - float(test.wall_position(UPPER_PLATE)[2])
        for key, v in (
            ("time", test.time),
            ("displacement", d),
            ("force", float(test.wall_force(UPPER_PLATE)[2])),
            ("intact_bonds", int(test.bonds.intact.sum())),
        ):
            curve[key].append(v)
        if k % frame_every == 0:
            fr = _frame(test, radius)
            fr["time"], fr["force"] = test.time, curve["force"][-1]
            if prev is not None:  # the crack: pairs lost, or turned from compression to tension
                gone = ~np.isin(prev["_pairs"], fr["_pairs"])
                both, ip, ic = np.intersect1d(prev["_pairs"], fr["_pairs"], return_indices=True)
                turned = (prev["_fn"][ip] > 0) & (fr["_fn"][ic] <= 0)
                keys = np.concatenate([prev["_pairs"][gone], both[turned]])
                mids = np.vstack([prev["_mid"][gone], fr["_mid"][ic][turned]])
                keys, first = np.unique(keys, return_index=True)
                new = ~np.isin(keys, opened)
                opened = np.concatenate([opened, keys[new]])
                lost_t.append(np.full(int(new.sum()), test.time))
                lost_x.append(mids[first][new])
            prev = {key: fr.pop(key) for key in ("_pairs", "_mid", "_fn")}
            if peak_frame is None or fr["force"] >= peak_frame["force"]:
                peak_frame = fr
            frames.append(fr)
        k += 1
        if brk is None and len(curve["force"]) > 1:
            brk = detect_break(curve["force"], curve["displacement"], drop_fraction, min_drop_span=span)
            d_break = d
        if (brk is not None and d > d_break + crack_travel * ext["diameter"]) or d > travel:
            break
    f_peak = brk.peak_force if brk is not None else float(max(curve["force"]))
    if tool.cup_depth > 0:
        sigma = pitt_tensile_strength(f_peak, ext["diameter"], ext["thickness"], ext["band_thickness"])
    else:
        sigma = fell_newton_tensile_strength(f_peak, ext["diameter"], ext["thickness"])
    log = test.bond_breaks()
    new = log["step"] > start_step
    return {
        "curve": {k2: np.asarray(v) for k2, v in curve.items()},
        "frames": frames,
        "hardness": f_peak,
        "tensile_strength": sigma,
        "broke": brk is not None,
        "start_time": t0,
        "radius": radius,
        "breaks": {k2: np.asarray(v)[new] for k2, v in log.items()},
        "peak_frame": peak_frame,
        "lost_time": np.concatenate(lost_t) if lost_t else np.zeros(0),
        "lost_position": np.vstack(lost_x) if lost_x else np.zeros((0, 3)),
        "simulation": test,
    }


def run_case(study: str, case: str, cfg_dict: dict, settings: dict, seed: int) -> xr.Dataset:
    """Run one case (see the module docstring); returns its dataset."""
    t_wall = time.perf_counter()
    sim, cfg, vol = build_case_simulation(study, case, cfg_dict, settings, seed)
    tool = cfg.press.tooling
    s = cfg.press.settings_for(cfg.time_step)
    n_sections = int(settings.get("sections", 0))
    rec = StudyRecorder(sim, tool, cfg.species_names, solid_volume=vol, chain_every=s.chain_every,
                        sections=n_sections > 0)  # fmt: skip
    run = PressRun(sim, tool, rec, s.record_every, s.check_every)
    n_all = sim.bonds.n_bonds
    clock = [time.perf_counter()]

    def lap():
        clock.append(time.perf_counter())
        return clock[-1] - clock[-2]

    settle(run, s.fill_energy_ratio, s.fill_max_time)
    laps = {"fill": lap()}
    t_c0 = sim.time
    intact0 = sim.bonds.intact.copy()
    res = compact(run, s.compaction_speed, target_force=s.target_pressure * tool.face_area)
    peak_map, r_edges, z_edges = solid_fraction_map(sim, tool.radius)
    peak_state = {"position": sim.positions.copy(), "radius": sim.radii.copy(), "species": sim.species.copy()}
    sections = [rec.sections[k] for k in thin_indices(len(rec.sections), n_sections)]
    grid = rec.map_grid
    rec.take_sections, rec.sections = False, []
    laps["compaction"] = lap()
    unload(run, s.unloading_speed or s.compaction_speed)
    if settings.get("eject", True):
        eject(run, s.ejection_speed, slide=s.ejection_slide)
        rest(run, s.rest_time, res["min_thickness"])
    laps["unload_eject_rest"] = lap()
    h = hardness_with_frames(
        float(settings["crack_travel"]),
        run.sim,
        tool,
        s.plate_speed,
        s.max_plate_travel,
        s.break_drop,
        s.check_every,
        int(settings["frame_every"]),
    )
    laps["hardness"] = lap()
    # the break log of the whole run (compaction breaks and the test's, in the run's frame)
    log = h["simulation"].bond_breaks()
    sp = run.sim.species
    bi, bj = sim.bonds.i, sim.bonds.j
    names = cfg.species_names
    pair_of = np.array(
        [f"{names[min(a, b)]}-{names[max(a, b)]}" for a, b in zip(sp[bi], sp[bj], strict=True)]
    )
    return _dataset(
        study,
        case,
        seed,
        cfg,
        rec.rows,
        t_c0,
        res,
        intact0,
        pair_of,
        log,
        h,
        peak_map,
        r_edges,
        z_edges,
        peak_state,
        laps,
        n_all,
        time.perf_counter() - t_wall,
        sections,
        grid,
        tool.radius,
    )


def _dataset(
    study,
    case,
    seed,
    cfg,
    rows,
    t_c0,
    res,
    intact0,
    pair_of,
    log,
    h,
    peak_map,
    r_edges,
    z_edges,
    peak_state,
    laps,
    n_all,
    wall,
    sections=(),
    grid=None,
    radius=0.0,
) -> xr.Dataset:
    from dem.press.records import UNITS

    data = {}
    for key in rows[0]:
        units, long = UNITS.get(key, ("1", "intact bonds between species " + key[len("intact_bonds_") :]))
        if key == "strong_fabric_zz":
            units, long = "1", "<n_z^2> over the strong contacts and bonds (1/3 isotropic, 1 along z)"
        data[key] = (
            ("record",),
            np.array([r.get(key, math.nan) for r in rows], float),
            {"units": units, "long_name": long},
        )
    pairs = sorted(set(pair_of.tolist()))
    data["bonds_at_compaction_start"] = (
        ("bond_pair",),
        [int(np.sum(intact0.astype(bool) & (pair_of == p))) for p in pairs],
        {"units": "1"},
    )
    data["bonds_total"] = (("bond_pair",), [int(np.sum(pair_of == p)) for p in pairs], {"units": "1"})
    k = log["bond"]
    data["break_time"] = (("break",), log["time"], {"units": "s", "long_name": "bond break time"})
    data["break_pair"] = (("break",), pair_of[k].astype(str), {"long_name": "species pair of the bond"})
    data["break_mode"] = (
        ("break",),
        log["mode"].astype(np.int64),
        {"units": "1", "long_name": "1 tension, 2 shear"},
    )
    data["break_position"] = (
        ("break", "xyz"),
        log["position"],
        {"units": "m", "long_name": "bond centre at breakage; hardness-test breaks in the turned frame"},
    )
    hb = h["breaks"]
    data["test_break_time"] = (("test_break",), hb["time"], {"units": "s"})
    data["lost_time"] = (
        ("lost_pair",),
        h["lost_time"],
        {
            "units": "s",
            "long_name": "hardness-test frame at which a contact or bond of the previous frame was gone",
        },
    )
    data["lost_yz"] = (
        ("lost_pair", "disc_axis"),
        h["lost_position"][:, 1:3].reshape(-1, 2),
        {"units": "m", "long_name": "mid-point (y, z) of the lost pair in the disc plane, centre at 0"},
    )
    data["test_break_yz"] = (
        ("test_break", "disc_axis"),
        hb["position"][:, 1:3].reshape(-1, 2),
        {
            "units": "m",
            "long_name": "hardness-test break positions in the disc plane (y, z), centre at 0, "
            "loading along z",
        },
    )
    for key, units in (("time", "s"), ("displacement", "m"), ("force", "N"), ("intact_bonds", "1")):
        data[f"hardness_{key}"] = (("hardness_sample",), h["curve"][key].astype(float), {"units": units})
    fr = h["frames"]
    for key, units, long in (
        ("time", "s", "frame time"),
        ("force", "N", "plate force"),
        ("fabric_zz", "1", "<n_z^2> strong contacts, z the loading diameter"),
        ("h_pos", "m", "arch sag y > 0"),
        ("h_neg", "m", "arch sag y < 0"),
        ("curvature", "m-1", "mean apex curvature of both arches"),
        ("symmetry", "1", "1 - |load+ - load-| / (load+ + load-)"),
    ):
        data[f"frame_{key}"] = (
            ("frame",),
            np.array([f.get(key, math.nan) for f in fr], float),
            {"units": units, "long_name": long},
        )
    pf = h["peak_frame"] or {}
    pts = pf.get("_points", np.zeros((0, 2)))
    data["peak_chain_yz"] = (
        ("chain_point", "disc_axis"),
        pts,
        {"units": "m", "long_name": "strong contact points at the frame of the largest plate force"},
    )
    data["peak_chain_force"] = (("chain_point",), pf.get("_forces", np.zeros(0)), {"units": "N"})
    data["density_map"] = (
        ("ring", "layer"),
        peak_map,
        {"units": "1", "long_name": "r-z voxel solid fraction at peak compaction"},
    )
    data["ring_edge"] = (("ring_edge",), r_edges, {"units": "m"})
    data["layer_edge"] = (("layer_edge",), z_edges, {"units": "m"})
    data["peak_position"] = (("particle", "xyz"), peak_state["position"], {"units": "m"})
    data["peak_species"] = (("particle",), peak_state["species"].astype(np.int64), {"units": "1"})
    if sections:
        data.update(pack_sections(list(sections)))
        if grid is not None:
            lo, dz, n = grid
            data["section_density_map"] = (
                ("section", "section_ring", "section_layer"),
                np.stack([sec["density_map"] for sec in sections]),
                {"units": "1", "long_name": "r-z voxel solid fraction of the bed at the section's time"},
            )
            edges = {"ring": np.linspace(0, radius, MAP_RINGS + 1), "layer": lo + dz * np.arange(n + 1)}
            for name, v in edges.items():
                attrs = {"units": "m", "long_name": f"{name} edges of section_density_map"}
                data[f"section_{name}_edge"] = ((f"section_{name}_edge",), v, attrs)
    scalars = {
        "compaction_start_time": (t_c0, "s"),
        "compaction_end_time": (res["end_time"], "s"),
        "max_force": (res["max_force"], "N"),
        "hardness": (h["hardness"], "N"),
        "tensile_strength": (h["tensile_strength"], "Pa"),
        "hardness_start_time": (h["start_time"], "s"),
        "tablet_radius": (h["radius"], "m"),
        "broke": (int(h["broke"]), "1"),
        "n_bonds": (n_all, "1"),
        "wall_time": (wall, "s"),
        **{f"wall_time_{k}": (v, "s") for k, v in laps.items()},
    }
    for key, (v, units) in scalars.items():
        data[key] = ((), float(v), {"units": units})
    return xr.Dataset(
        data,
        coords={"bond_pair": pairs, "disc_axis": ["y", "z"], "xyz": ["x", "y", "z"]},
        attrs={
            "study": study,
            "case": case,
            "seed": int(seed),
            "species": " ".join(cfg.species_names),
            "stages": " ".join(STAGES),
            "config": json.dumps(cfg.raw, default=str),
            "Conventions": "CF-1.8",
        },
    )
