"""Synthetic "measured" data made with the real DEM engine, with chosen effects hidden in it.

:func:`synthesize` runs the press protocol of a template (the material's reference template by
default: finer primaries and another packing seed than the calibration runs) once per
replicate, each replicate its own packing (seed ``1000 * seed + replicate``), with every effect
of :mod:`calibration.effects` off except the ones asked for, and writes a data set in the
``data/`` format (``data/README.md``):

- ``tabletability.csv``: every tablet's compaction pressure and tensile strength, replicate id;
- ``compressibility.csv``: each replicate's loading curve (upper punch pressure, C);
- ``punch_curves.csv``: loading (upper and lower punch pressure, C) and unloading curves;
- ``metadata.yaml``: material, die, punch, speed, replicates and the provenance: effects and
  strengths, seed, noise level, template and its SHA-256, engine version and git revision.

Measurement noise at ``noise`` times the realistic level (:data:`REALISTIC_NOISE`): per
replicate a load-cell gain error and a volume offset (correlated along each curve), per point
white noise on pressure (a fraction of the full scale) and C, and per tablet a multiplicative
error on the strength.  The noisy curves are then taken on their pressure envelope (strictly
rising on loading, falling on unloading, pressure > 0), as a real simulator export is.  All of
it is reproducible from ``seed``.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from .effects import effect_values, off_values
from .measured import write_compressibility, write_tabletability
from .run_curves import run_curves

__all__ = ["REALISTIC_NOISE", "add_noise", "curveset_of", "synthesize"]

# standard deviations at noise level 1 (fractions; "fs": of the full-scale pressure)
REALISTIC_NOISE = {
    "pressure_gain": 0.005,  # per replicate, multiplies every pressure of its curves
    "pressure_point_fs": 0.005,  # per point, x the replicate's peak pressure
    "volume_offset": 0.003,  # per replicate, added to every C of its curves
    "volume_point": 0.002,  # per point, added to C
    "strength_cv": 0.07,  # per tablet, multiplies the tensile strength
}


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _git_revision() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).parent, check=True).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def add_noise(curves: dict, level: float, rng: np.random.Generator) -> dict:
    """A noisy copy of one replicate's :func:`calibration.run_curves.run_curves` output at
    ``level`` x :data:`REALISTIC_NOISE` (``level`` 0: the copy is exact)."""
    n = {k: v * float(level) for k, v in REALISTIC_NOISE.items()}
    pu, pl, c = (np.asarray(a, float) for a in curves["loading"])
    fs = float(np.max(pu))
    gain = 1.0 + n["pressure_gain"] * rng.standard_normal()
    dc = n["volume_offset"] * rng.standard_normal()

    def pressure(p):
        return p * gain + n["pressure_point_fs"] * fs * rng.standard_normal(p.shape)

    def volume(v):
        return v + dc + n["volume_point"] * rng.standard_normal(v.shape)

    out = {"loading": _envelope(pressure(pu), pressure(pl), volume(c), rising=True), "unloading": None}
    if curves.get("unloading") is not None:
        up, uc = (np.asarray(a, float) for a in curves["unloading"])
        out["unloading"] = _envelope(pressure(up), volume(uc), rising=False)
    sp, ss = (np.asarray(a, float) for a in curves["strength"])
    out["strength"] = (sp * gain, ss * (1.0 + n["strength_cv"] * rng.standard_normal(ss.shape)))
    return out


def _envelope(p, *others, rising: bool):
    """The samples where the (noisy) pressure ``p`` reaches a new maximum (``rising``) or
    minimum, with ``p > 0``: a strictly monotone curve, as a simulator export's curve is taken
    (:func:`calibration.measured.from_simulator_export`)."""
    keep = p > 0
    q = np.where(keep, p, np.nan)
    idx = np.flatnonzero(keep)
    q = q[idx]
    best = np.maximum.accumulate(q) if rising else np.minimum.accumulate(q)
    new = np.r_[True, (q[1:] > best[:-1]) if rising else (q[1:] < best[:-1])]
    idx = idx[new]
    return (p[idx],) + tuple(np.asarray(o)[idx] for o in others)


def curveset_of(curves: list[dict], punch_speed: float | None = None):
    """A :class:`calibration.discrepancy.observations.CurveSet` with one replicate per
    :func:`calibration.run_curves.run_curves` (or :func:`add_noise`) dict of ``curves``."""
    from .discrepancy.observations import CurveSet

    if not curves:
        raise ValueError("no curves")
    unloading = [c["unloading"] for c in curves]
    p = np.concatenate([c["strength"][0] for c in curves])
    s = np.concatenate([c["strength"][1] for c in curves])
    rep = np.concatenate([np.full(len(c["strength"][0]), i + 1) for i, c in enumerate(curves)])
    return CurveSet(loading=[c["loading"] for c in curves],
                    unloading=None if any(u is None for u in unloading) else unloading,
                    strength=(p, s, rep) if len(p) else None, punch_speed=punch_speed)  # fmt: skip


def _run_replicate(cfg: dict, work: Path, threads: int, log) -> Path:
    from .pipeline.dem_stage import run_press

    out = work / "run.nc"
    if not out.is_file():
        status = run_press(cfg, out, work / "work", threads=threads, keep_failed=False, log=log)
        print(f"  {work.name}: {status['status']} in {status['wall_time']:.0f} s", file=log, flush=True)
    return out


#: a packing seed whose random placement fails is replaced by seed + PLACEMENT_STEP x attempt
PLACEMENT_STEP = 10_000_000


def placeable_config(base: dict, values: dict, seed: int, tries: int = 10) -> dict:
    """The run config of ``base`` with ``values`` and packing seed ``seed``, or, where the random
    placement of that seed fails (a die too full for its granules: "placed only 4 of 5
    objects"), with the first of ``seed + PLACEMENT_STEP k`` (k = 1 .. tries - 1) that places
    them all, so a replicate is a packing and not a failed run; reproducible from ``seed``."""
    from calibration.dem_config import placement_error, point_config

    for k in range(tries):
        cfg = point_config(base, {**values, "seed": int(seed) + PLACEMENT_STEP * k})
        last = placement_error(cfg)
        if last is None:
            return cfg
    raise ValueError(f"packing seed {seed}: no random placement in {tries} tries: {last}")


def synthesize(template, out_dir, effects: dict[str, float] | None = None, seed: int = 1, noise: float = 1.0,
               replicates: int = 3, overrides: dict | None = None, threads: int = 1,
               material: str | None = None,
               log=None) -> dict:  # fmt: skip
    """Make the data set (module docstring) in ``out_dir``; ``overrides = {path: value}`` set
    run-config fields first (:func:`calibration.pipeline.dem_stage.apply_overrides`, e.g. a
    smaller scale).  The DEM runs go to ``out_dir/runs/rNN/`` and are reused by a rerun, so
    an interrupted call resumes.  Returns the metadata dict."""
    from .pipeline.dem_stage import apply_overrides

    effects = dict(effects or {})
    values = {**off_values(), **effect_values(effects)}  # validates the effects before any run
    if not (0.0 <= float(noise) <= 10.0):
        raise ValueError(f"noise level {noise} outside [0, 10] (1 = realistic)")
    if not 1 <= int(replicates) <= 50:
        raise ValueError(f"replicates {replicates} outside [1, 50]")
    template, out_dir = Path(template), Path(out_dir)
    base = apply_overrides(yaml.safe_load(template.read_text()), dict(overrides or {}))
    for block in base.get("particles") or []:
        if isinstance(block, dict) and "weibull_modulus" in (block.get("bonds") or {}) and \
                "bond_strength_scatter" not in effects:  # fmt: skip
            raise ValueError(f"{template}: particles.bonds.weibull_modulus is set; the base model has no "
                             "bond strength scatter (remove it, or pass --effect bond_strength_scatter=CV)")

    species = [s["name"] for s in base.get("species", [])]
    rng = np.random.default_rng([int(seed), 20261217])
    curves = []
    out_dir.mkdir(parents=True, exist_ok=True)
    packing_seeds = []
    for r in range(1, int(replicates) + 1):
        cfg = placeable_config(base, values, 1000 * int(seed) + r)
        packing_seeds.append(int(cfg["seed"]))
        run = _run_replicate(cfg, out_dir / "runs" / f"r{r:02d}", threads, log)
        with xr.open_dataset(run) as ds:
            curves.append(add_noise(run_curves(ds.load()), noise, rng))
    label = material or (species[0] if len(species) == 1 else "+".join(species))
    what = ", ".join(f"{k}={v:g}" for k, v in effects.items()) or "none (base model)"
    comment = (f"SYNTHETIC data for {label}, made by tabletdem synthesize with the TabletDEM engine; NOT "
               f"measured. Hidden effects: {what}. Provenance: metadata.yaml")  # fmt: skip
    p = np.concatenate([c["strength"][0] for c in curves])
    s = np.concatenate([c["strength"][1] for c in curves])
    rep = np.concatenate([np.full(len(c["strength"][0]), i + 1) for i, c in enumerate(curves)])
    write_tabletability(out_dir / "tabletability.csv", p, s, rep, strength_unit="kPa", comment=comment)
    loads = [(c["loading"][0], c["loading"][2]) for c in curves]
    write_compressibility(out_dir / "compressibility.csv", loads,
                          comment=comment)  # fmt: skip
    from .discrepancy.observations import write_punch_curves

    write_punch_curves(out_dir / "punch_curves.csv", curveset_of(curves), comment=comment)
    press = base.get("press", {})
    tooling = press.get("tooling", {})
    meta = {
        "material": f"{label}: SYNTHETIC (tabletdem synthesize)",
        "synthetic": True,
        "source": f"SYNTHETIC, NOT MEASURED: TabletDEM press runs of {template} with hidden effects: {what}",
        "die_diameter": str(tooling.get("diameter")),
        "punch": {"shape": "concave" if tooling.get("cup_radius") else "flat"},
        "punch_speed": str((press.get("compaction") or {}).get("speed")),
        "replicates": int(replicates),
        "composition": {name: 1.0 / max(len(species), 1) for name in species},
        "provenance": {
            "generator": "tabletdem synthesize (calibration/synthesize.py)",
            "effects": {k: float(v) for k, v in effects.items()},
            "effect_fields": {k: float(v) for k, v in values.items()},
            "seed": int(seed),
            "packing_seeds": packing_seeds,
            "noise_level": float(noise),
            "noise_sd_at_level_1": dict(REALISTIC_NOISE),
            "template": str(template),
            "template_sha256": _sha256(template),
            "overrides": {k: v for k, v in (overrides or {}).items()},
            "git_revision": _git_revision(),
        },
    }
    tmp = out_dir / f".metadata.yaml.tmp{os.getpid()}"
    tmp.write_text("# SYNTHETIC data, NOT measured (tabletdem synthesize). Format: data/README.md\n"
                   + yaml.safe_dump(meta, sort_keys=False))  # fmt: skip
    os.replace(tmp, out_dir / "metadata.yaml")
    return meta
