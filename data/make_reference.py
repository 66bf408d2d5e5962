"""Make the bundled reference data set ``data/reference/{pgs,mcc,blend}/`` with the engine.

SYNTHETIC data, not measurements: no measured compaction curves for these materials are public.
Each material's template (``data/reference/templates/<material>.yaml``: the source study's
published parameters with the calibration-scale reductions of ``dem/examples/press_small.yaml``,
finer primaries and another seed) is run once with ``tabletdem press`` (one loading run,
tabletability from 4 branch pressures + the target); the run's tablets and loading curve
(:mod:`calibration.responses`) then get multiplicative Gaussian measurement noise, drawn
:data:`REPLICATES` times with different noise seeds, and are written in the measured-data
format (:mod:`calibration.measured`, ``data/README.md``) with their provenance in
``metadata.yaml``.  The run files go to ``results/reference/`` (untracked).

    python data/make_reference.py                 # run all three (~25 min of CPU), write
    python data/make_reference.py --jobs 2        # two runs at a time
    python data/make_reference.py --reuse         # reuse results/reference/<m>.nc if its config
                                                  # hash matches the template (noise only)
    python data/make_reference.py --materials pgs

Reproducible: the runs are bitwise deterministic for a config and seed (README, "Threads"), and
the noise comes from ``numpy.random.default_rng([NOISE_SEED, material index, replicate])``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import date
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from calibration.measured import write_compressibility, write_tabletability  # noqa: E402
from calibration.responses import responses_from_run  # noqa: E402

OUT = ROOT / "data" / "reference"
RUNS = ROOT / "results" / "reference"
MATERIALS = ("pgs", "mcc", "blend")
REPLICATES = 3
NOISE_SEED = 20261214
NOISE = {  # coefficients of variation of the multiplicative Gaussian noise, x (1 + cv N(0, 1))
    "tensile_strength": 0.05,  # per tablet
    "compaction_pressure": 0.01,  # per tablet (the recorded peak pressure)
    "tablet_dimensions": 0.002,  # per tablet, diameter and thickness (micrometer)
    "volume_reduction_replicate": 0.02,  # per replicate curve (fill-weight variation)
    "volume_reduction_point": 0.005,  # per sample of a curve
}
COMPRESSIBILITY_POINTS = (20, 20)  # samples per replicate curve: even in C (as a simulator samples in time
# at constant punch speed: dense where the bed collapses at low pressure), and even in pressure
NAMES = {
    "pgs": "PGS (pregelatinised starch, Starch 1500 type): SYNTHETIC reference (TabletDEM)",
    "mcc": "MCC (microcrystalline cellulose, Avicel PH-102 type): SYNTHETIC reference (TabletDEM)",
    "blend": "PGS + MCC blend (layered: PGS lower, MCC upper half): SYNTHETIC reference (TabletDEM)",
}
PUBLISHED = {  # shared/README.md: the source study's table (Sci. Rep. 2023; a 2025 calibration paper)
    "pgs": {"poisson_ratio": 0.257, "shear_modulus": "1.0e9 Pa", "static_friction": 0.165,
            "rolling_friction": 0.208, "restitution": 0.1, "pull_off_force": "-0.0092 N",
            "plasticity_ratio": 0.8, "bond_normal_stiffness": "2.42e9 N/m3",
            "bond_shear_stiffness": "7.95e9 N/m3"},
    "mcc": {"poisson_ratio": 0.381, "shear_modulus": "1.04e9 Pa", "static_friction": 0.719,
            "rolling_friction": 0.294, "restitution": 0.1, "pull_off_force": "-0.0387 N",
            "plasticity_ratio": 0.9, "bond_normal_stiffness": "3.17e9 N/m3",
            "bond_shear_stiffness": "6.75e9 N/m3"},
    "pgs-mcc": {"restitution": 0.1, "pull_off_force": "-0.0604 N", "plasticity_ratio": 0.85},
}  # fmt: skip
REDUCTIONS = [
    "shear modulus / 100 (1.0e9 -> 1e7 Pa, 1.04e9 -> 1.04e7 Pa), as dem/examples/press_small.yaml",
    "EEPA pull-off forces / 400 (-0.0092 -> -2.3e-5 N, -0.0387 -> -9.675e-5 N, -0.0604 -> -1.51e-4 N), "
    "as press_small.yaml actually does (its PGS f0 -2.3e-5 N: the modulus factor 100 and a further 1/4 "
    "from a 0.1 mm-sphere case, benchmarks/README.md). Published / 100 was tried first: MCC could not "
    "be compacted past 30-50 kPa (a primary overlapped by 50 % of its radius at time steps 2.5e-7 s and "
    "1.25e-7 s alike)",
    "mass scaling 100 (every density x 100)",
    "bond strengths sigma_c 3 kPa, tau_c 10 kPa (the source gives none), as press_small.yaml",
    "pressures 0.025-0.125 MPa (press_small.yaml: 0.2 MPa): MCC reached the engine's overlap limit (a "
    "primary overlapping by 50 % of its radius) at 0.17 MPa; at G / 100 they stand for 2.5-12.5 MPa at "
    "the published moduli (stress scales with G at equal strain)",
    "blend only: numerics.max_overlap_fraction 0.7 instead of 0.5: the bed reached 50 % at 0.11 MPa in "
    "compaction at a low kinetic energy (plastic EEPA contacts under the PGS-MCC pull-off, not a blow-up)",
]


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _git(*args) -> str:
    try:
        out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True)
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_template(material: str, reuse: bool) -> dict:
    """Run (or reuse) a template; returns ``{path, wall_time [s], reused}``."""
    template = OUT / "templates" / f"{material}.yaml"
    out = RUNS / f"{material}.nc"
    info = RUNS / f"{material}.run.json"
    sha = hashlib.sha256(template.read_text().encode()).hexdigest()
    if reuse and out.is_file():
        import xarray as xr

        with xr.open_dataset(out) as ds:
            same = ds.attrs.get("config_sha256") == sha
        if same:
            saved = json.loads(info.read_text()) if info.is_file() else {}
            wall = saved.get("wall_time", _progress_wall(out))
            return {"path": out, "wall_time": wall, "reused": True, "note": saved.get("note", "one thread")}
        print(f"{material}: {out} is from another template version; running again", flush=True)
    RUNS.mkdir(parents=True, exist_ok=True)
    work = out.with_name(out.name + ".work")
    subprocess.run(["rm", "-rf", str(work)], check=True)
    t0 = time.perf_counter()
    print(f"{material}: running {template.relative_to(ROOT)}", flush=True)
    proc = subprocess.run([sys.executable, "-m", "dem", "press", str(template), "-o", str(out), "-q",
                           "--threads", "1"], cwd=ROOT, capture_output=True, text=True)  # fmt: skip
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{material}: tabletdem press failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    info.write_text(json.dumps({"wall_time": wall, "stages": _progress(out).get("wall_time", {})}))
    print(f"{material}: done in {wall:.0f} s", flush=True)
    return {"path": out, "wall_time": wall, "reused": False}


def _progress(out: Path) -> dict:
    p = out.with_name(out.name + ".work") / "progress.json"
    return json.loads(p.read_text()) if p.is_file() else {}


def _progress_wall(out: Path) -> float:
    return float(sum(_progress(out).get("wall_time", {}).values())) or math.nan


def _solids(material: str) -> dict:
    """Particle count, solid volume [m3], true (unscaled) mass [kg] per species of a template."""
    from dem.config import load_config

    cfg = load_config(OUT / "templates" / f"{material}.yaml")
    vol = 4.0 / 3.0 * math.pi * cfg.radii**3
    scale = cfg.press.mass_scaling
    out = {"n": int(cfg.n_particles), "bonds": int(cfg.bonds.n_bonds), "time_step": cfg.time_step,
           "volume": float(vol.sum()), "mass": {}, "density": {}}  # fmt: skip
    for k, m in enumerate(cfg.materials):
        sel = cfg.species == k
        out["mass"][m.name] = float(vol[sel].sum() * m.density / scale)
        out["density"][m.name] = m.density / scale
    return out


def make_material(index: int, material: str, run: dict) -> dict:
    """Write one material folder from its run; returns a summary."""
    import xarray as xr

    from dem.press.figures import volume_reduction

    with xr.open_dataset(run["path"]) as ds:
        ds = ds.load()
    res = responses_from_run(run["path"], [])
    solids = _solids(material)
    template = OUT / "templates" / f"{material}.yaml"
    # the run's tablets
    p, s = res["tablet_pressure"], res["tensile_strength"]
    names = list(ds["tablet"].values.astype(str))
    order = [names.index(n) for n in res["tablet"]]
    dia = ds["tablet_diameter"].values[order]
    thick = ds["tablet_thickness"].values[order]
    # the loading curve on an even pressure grid
    pc, c = res["compaction_pressure"], res["volume_reduction"]
    n_c, n_p = COMPRESSIBILITY_POINTS
    grid = np.unique(np.r_[np.interp(np.linspace(0.0, c[-1], n_c), c, pc), np.linspace(pc[0], pc[-1], n_p)])
    c_grid = np.interp(grid, pc, c)
    loaded, _ = volume_reduction(ds)  # the bed when the upper punch first carries load: V0
    fill_phi = float(ds["solid_fraction"].values[loaded[0]]) if loaded.size else math.nan

    reps, curves = [], []
    for r in range(1, REPLICATES + 1):
        rng = np.random.default_rng([NOISE_SEED, index, r])
        n = len(p)
        pr = p * (1 + NOISE["compaction_pressure"] * rng.standard_normal(n))
        sr = s * (1 + NOISE["tensile_strength"] * rng.standard_normal(n))
        dr = dia * (1 + NOISE["tablet_dimensions"] * rng.standard_normal(n))
        tr = thick * (1 + NOISE["tablet_dimensions"] * rng.standard_normal(n))
        cr = c_grid * (1 + NOISE["volume_reduction_replicate"] * rng.standard_normal()) * (
            1 + NOISE["volume_reduction_point"] * rng.standard_normal(len(grid)))
        hr = sr * math.pi * dr * tr / 2  # Fell-Newton: the breaking force of the noisy tablet
        phi = solids["volume"] / (math.pi * dr**2 * tr / 4)
        reps.append((pr, sr, np.full(n, r), hr, dr, tr, phi))
        curves.append((grid, cr))
    cat = [np.concatenate(col) for col in zip(*reps, strict=True)]
    folder = OUT / material
    label = (f"SYNTHETIC reference data for {material.upper()}, made with the TabletDEM engine by "
             "data/make_reference.py; NOT measured. Provenance: metadata.yaml")  # fmt: skip
    write_tabletability(folder / "tabletability.csv", cat[0], cat[1], cat[2], pressure_unit="MPa",
                        strength_unit="kPa", comment=label,
                        extra={"hardness": (cat[3], "mN"), "tablet_diameter": (cat[4], "mm"),
                               "tablet_thickness": (cat[5], "mm"),
                               "solid_fraction": (cat[6], "1")})  # fmt: skip
    write_compressibility(folder / "compressibility.csv", curves, pressure_unit="MPa", comment=label)

    true_density = 1.0 / sum(solids["mass"][k] / sum(solids["mass"].values()) / solids["density"][k]
                             for k in solids["mass"])  # fmt: skip
    total_mass = sum(solids["mass"].values())
    with open(template) as fh:
        raw = yaml.safe_load(fh)
    tool, press = raw["press"]["tooling"], raw["press"]
    engine_dirty = _git("status", "--porcelain", "--", "dem") != ""
    meta = {
        "material": NAMES[material],
        "synthetic": True,
        "source": ("SYNTHETIC, NOT MEASURED: TabletDEM press runs at the parameters published for these "
                   "materials (shared/README.md: Sci. Rep. 2023 source study, restated by a 2025 "
                   "calibration paper), scaled to calibration size (see provenance.reductions), with "
                   "multiplicative Gaussian measurement noise; no measured curves for these materials "
                   "are public."),  # fmt: skip
        "description": ("Tabletability: the tablets of one loading run (4 tabletability branches + the "
                        "target), each replicate a fresh noise draw of the same tablets (one packing). "
                        "Compressibility: the run's loading curve (upper punch pressure envelope with the "
                        "tablets' peak states, V0 at the first loaded record) at "
                        f"{COMPRESSIBILITY_POINTS[0]} pressures even in C and {COMPRESSIBILITY_POINTS[1]} "
                        "even in pressure, per replicate a noise draw.  Pressures are at G / 100 (see "
                        "reductions)."),  # fmt: skip
        "die_diameter": tool["diameter"],
        "punch": {"shape": "concave", "cup_radius": tool["cup_radius"]} if "cup_radius" in tool
                 else {"shape": "flat"},  # fmt: skip
        "punch_speed": press["compaction"]["speed"],
        "replicates": REPLICATES,
        "fill_mass": f"{total_mass * 1e6:.6g} mg",
        "true_density": f"{true_density:.6g} kg/m3",
        "bulk_density": f"{fill_phi * true_density:.4g} kg/m3",
        "composition": {k: round(v / total_mass, 4) for k, v in solids["mass"].items()},
        "notes": ("fill_mass is the true mass (the run's mass scaling not applied); bulk_density = the "
                  "solid fraction of the bed when the upper punch first carries load x true_density; "
                  "solid_fraction in tabletability.csv = solid volume / (pi D^2 t / 4) of the (noisy) "
                  "tablet dimensions."),  # fmt: skip
        "provenance": {
            "generator": "data/make_reference.py",
            "generator_sha256": _sha256(Path(__file__)),
            "engine": f"TabletDEM {_engine_version()}",
            "git_revision": _git("rev-parse", "HEAD"),
            "engine_files_modified": engine_dirty,
            "template": f"data/reference/templates/{material}.yaml",
            "template_sha256": hashlib.sha256(template.read_text().encode()).hexdigest(),
            "run_seed": int(raw["seed"]),
            "calibration_scale_seed": 11,
            "noise_seed": f"numpy default_rng([{NOISE_SEED}, {index}, replicate])",
            "noise_cv": dict(NOISE),
            "replicates": f"{REPLICATES} noise draws of one DEM run (one packing seed)",
            "published_parameters": {k: v for k, v in PUBLISHED.items()
                                     if material == "blend" or k == material},  # fmt: skip
            "reductions": list(REDUCTIONS),
            "resolution": {"primary_radius": _find_block(raw, "primary_radius"),
                           "granule_radius": _find_block(raw, "outer_size"),
                           "granules": sum(b["random"]["count"] for b in raw["particles"]),
                           "primaries": solids["n"], "bonds": solids["bonds"],
                           "calibration_scale": "dem/examples/press_small.yaml: 25 um primaries, 1940 "
                                                "primaries, seed 11"},  # fmt: skip
            "run": {"time_step": f"{solids['time_step']:g} s", "wall_time_s": round(run["wall_time"], 1),
                    "wall_time_note": run.get("note", "one thread"),
                    "threads": 1, "date": date.today().isoformat(), "tablets": len(p),
                    "strength_source": res["strength_source"],
                    "warnings": json.loads(ds.attrs.get("warnings", "[]"))},  # fmt: skip
            "noise_free": {"tablet_pressure_MPa": [round(float(v) / 1e6, 6) for v in p],
                           "tensile_strength_kPa": [round(float(v) / 1e3, 6) for v in s],
                           "hardness_mN": [round(float(v) * 1e3, 6) for v in res["hardness"]],
                           "fill_solid_fraction": round(fill_phi, 5),
                           "peak_volume_reduction": round(float(c[-1]), 5)},  # fmt: skip
        },
    }
    if material == "blend":
        meta["provenance"]["placement"] = (
            "PGS granules in the lower half of the fill (z 0-0.75 mm), MCC granules in the upper half "
            "(0.75-1.5 mm): two random cluster blocks over the same z range overlap (the config places "
            "each block on its own; tabletdem check refuses it), so the blend is layered, not mixed")
    head = (f"# {material}: SYNTHETIC reference data, NOT measured (made by data/make_reference.py).\n"
            "# Format: data/README.md; reader: calibration.measured.load_material.\n")  # fmt: skip
    (folder / "metadata.yaml").write_text(head + yaml.safe_dump(meta, sort_keys=False, width=100))
    return {"material": material, "tablets": len(p), "wall_time": run["wall_time"], "reused": run["reused"],
            "pressure_MPa": (p / 1e6).round(4).tolist(), "strength_kPa": (s / 1e3).round(4).tolist(),
            "peak_C": float(c[-1]), "fill_solid_fraction": fill_phi}  # fmt: skip


def _find_block(raw: dict, key: str):
    vals = sorted({str(b[key]) for b in raw["particles"]})
    return vals[0] if len(vals) == 1 else vals


def _engine_version() -> str:
    import dem

    return dem.__version__


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--materials", default=",".join(MATERIALS), help="comma list (default: all)")
    ap.add_argument("--reuse", action="store_true", help="reuse matching run files in results/reference/")
    ap.add_argument("--jobs", type=int, default=1, help="runs at a time (one thread each)")
    a = ap.parse_args(argv)
    mats = [m.strip() for m in a.materials.split(",") if m.strip()]
    bad = [m for m in mats if m not in MATERIALS]
    if bad:
        ap.error(f"unknown material(s) {bad}; known: {', '.join(MATERIALS)}")
    with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        runs = dict(zip(mats, pool.map(lambda m: run_template(m, a.reuse), mats), strict=True))
    for m in mats:
        summary = make_material(MATERIALS.index(m), m, runs[m])
        print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
