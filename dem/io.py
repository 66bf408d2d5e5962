"""One netCDF file per run: the contract between ``dem/`` and ``calibration/``.

Layout (CF-1.8; every variable has ``long_name``, every numeric one UDUNITS ``units``):

==================================  ==========================  =========
variable                            dims                        units
==================================  ==========================  =========
time                                (time)                      s
step                                (time)                      1
kinetic_energy                      (time)                      J
n_contacts                          (time)                      1
coordination_number                 (time)                      1
intact_bonds                        (time)                      1
wall_force, wall_position,          (time, wall, xyz)           N, m,
wall_velocity [, wall_torque]                                   m s-1, N m
position, velocity,                 (particle, xyz)             m, m s-1,
angular_velocity                                                rad s-1
radius, mass, species               (particle)                  m, kg, 1
cluster (configs with clusters)     (particle)                  1
body (multisphere runs)             (particle)                  1
density, shear_modulus,             (species_name)              kg m-3, Pa,
poisson_ratio                                                   1
wall_type                           (wall)                      (string)
seed                                (run)                       1
==================================  ==========================  =========

Coordinates: ``time``, ``wall`` (wall names), ``xyz`` ("x", "y", "z"), ``species_name``
(``species`` holds indices into it), ``particle`` (index) and a length-1 ``run`` whose value is
the config hash prefix, so collecting runs is ``xarray.concat(..., dim="run")``.  Global
attributes: ``Conventions``, ``title``, ``source`` (package version and git revision),
``history``, ``config`` (the YAML text), ``config_sha256``, ``seed`` and the run settings.
"""

from __future__ import annotations

import datetime as _dt
import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr

__all__ = ["read_run", "run_dataset", "summarize", "summarize_press", "write_run", "source_string"]

# record key -> (long_name, units)
_RECORD_ATTRS = {
    "step": ("time step index", "1"),
    "kinetic_energy": ("translational plus rotational kinetic energy of the particles", "J"),
    "n_contacts": ("number of particle-particle contacts with positive overlap", "1"),
    "coordination_number": ("coordination number 2 Nc / Np (particle-particle)", "1"),
    "intact_bonds": ("number of intact bonds", "1"),
    "wall_force": ("force of the particles on the wall", "N"),
    "wall_torque": ("torque of the particles on the wall about its origin", "N m"),
    "wall_position": ("wall origin (plane point, die axis at z = 0, punch face centre)", "m"),
    "wall_velocity": ("wall velocity", "m s-1"),
}


def _package_version() -> str:
    try:
        from importlib.metadata import version

        return version("tabletdem")
    except Exception:
        from . import __version__

        return __version__


def _git_revision() -> str:
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "-C", str(here), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=5)  # fmt: skip
        if rev.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--", "."],
                               capture_output=True, text=True, timeout=5).stdout.strip()  # fmt: skip
        return rev.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def source_string() -> str:
    """``"tabletdem 0.1.0 (git abc1234)"``."""
    return f"tabletdem {_package_version()} (git {_git_revision()})"


def _records(sim) -> dict:
    rec = getattr(sim, "records", None) or {}
    return {k: np.asarray(v) for k, v in rec.items()}


def run_dataset(sim, cfg, history: str | None = None) -> xr.Dataset:
    """The run file's dataset (see the module docstring) from a finished simulation."""
    rec = _records(sim)
    names = list(sim.wall_names)
    species_names = [m.name for m in cfg.materials]
    nw = len(names)
    t = rec.get("time", np.zeros(0))
    k = len(t)
    data = {}
    for key, (long_name, units) in _RECORD_ATTRS.items():
        if key not in rec:
            continue
        arr = rec[key]
        if key.startswith("wall_"):
            arr = arr.reshape(k, nw, 3)
            data[key] = (("time", "wall", "xyz"), arr, {"long_name": long_name, "units": units})
        else:
            data[key] = (("time",), arr, {"long_name": long_name, "units": units})
    n = len(sim.radii)
    part = {
        "position": (sim.positions, "particle centre position at the end of the run", "m"),
        "velocity": (sim.velocities, "particle velocity at the end of the run", "m s-1"),
        "angular_velocity": (sim.angular_velocities, "particle angular velocity at the end of "
                             "the run", "rad s-1"),
    }  # fmt: skip
    for key, (arr, long_name, units) in part.items():
        data[key] = (("particle", "xyz"), np.asarray(arr, float).reshape(n, 3),
                     {"long_name": long_name, "units": units})  # fmt: skip
    data["radius"] = (("particle",), np.asarray(sim.radii, float),
                      {"long_name": "particle radius", "units": "m"})
    bodies = getattr(sim, "bodies", None)
    if bodies is not None and bodies.n_bodies:
        # members carry their body's mass (the engine's contact mass); sum over unique bodies
        data["mass"] = (("particle",), np.asarray(sim.masses, float), {
            "long_name": "mass of the particle's rigid body (each member of a body carries the "
                         "body's mass; total mass: sum over unique values of body)", "units": "kg"})
        data["body"] = (("particle",), np.asarray(bodies.member_body, np.int32),
                        {"long_name": "rigid multisphere body of the particle", "units": "1"})
    else:
        data["mass"] = (("particle",), np.asarray(sim.masses, float),
                        {"long_name": "particle mass", "units": "kg"})
    data["species"] = (("particle",), np.asarray(sim.species, np.int32), {
        "long_name": "particle species (index into species_name)", "units": "1",
        "flag_values": np.arange(len(species_names), dtype=np.int32),
        "flag_meanings": " ".join(s.replace(" ", "_") for s in species_names),
    })  # fmt: skip
    for key, long_name, units in (("density", "solid density of the species", "kg m-3"),
                                  ("shear_modulus", "shear modulus of the species", "Pa"),
                                  ("poisson_ratio", "Poisson ratio of the species", "1")):
        data[key] = (("species_name",), np.array([getattr(m, key) for m in cfg.materials]),
                     {"long_name": long_name, "units": units})  # fmt: skip
    spec = getattr(cfg, "bonds", None)
    if spec is not None:
        data["cluster"] = (("particle",), spec.cluster.astype(np.int32),
                           {"long_name": "bonded cluster of the particle (-1: none)", "units": "1"})
    data["wall_type"] = (("wall",), np.array([type(w).__name__.lower() for w in cfg.walls],
                                             dtype=object), {"long_name": "wall type"})
    data["seed"] = (("run",), np.array([cfg.seed], np.int64),
                    {"long_name": "random seed of the initial packing", "units": "1"})
    coords = {
        "time": (("time",), np.asarray(t, float), {"long_name": "simulated time",
                                                    "units": "s", "standard_name": "time"}),
        "wall": (("wall",), np.array(names, dtype=object), {"long_name": "wall name"}),
        "xyz": (("xyz",), np.array(["x", "y", "z"], dtype=object),
                {"long_name": "Cartesian component"}),
        "species_name": (("species_name",), np.array(species_names, dtype=object),
                         {"long_name": "species name"}),
        "particle": (("particle",), np.arange(n, dtype=np.int64),
                     {"long_name": "particle index", "units": "1"}),
        "run": (("run",), np.array([cfg.sha256[:16]], dtype=object),
                {"long_name": "run identifier (config_sha256 prefix)"}),
    }
    cmd = history or " ".join(shlex.quote(a) for a in sys.argv)
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    attrs = {
        "Conventions": "CF-1.8",
        "title": f"TabletDEM run of {Path(cfg.path).name if cfg.path else 'a config'}",
        "source": source_string(),
        "history": f"{now}: {cmd}",
        "config": cfg.text,
        "config_sha256": cfg.sha256,
        "config_path": str(cfg.path or ""),
        "seed": int(cfg.seed),
        "time_step": float(cfg.time_step),
        "time_step_units": "s",
        "n_steps": int(getattr(sim, "step", cfg.n_steps)),
        "final_time": float(getattr(sim, "time", cfg.duration)),
        "normal_model": cfg.normal_model,
        "rolling_model": cfg.rolling_model,
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_run(sim, cfg, path, history: str | None = None) -> Path:
    """Write the run file atomically: a temporary name in the same folder, then ``os.replace``.

    An interrupted write leaves no partial file at ``path``.  Returns ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds = run_dataset(sim, cfg, history)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    encoding = {v: {"zlib": True, "complevel": 4} for v in ds.data_vars
                if ds[v].dtype.kind in "fiu"}  # fmt: skip
    try:
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def read_run(path) -> xr.Dataset:
    """Load a run file fully into memory (the file is closed on return)."""
    with xr.open_dataset(path, engine="netcdf4", decode_timedelta=False) as ds:
        return ds.load()


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:10.3e}" for x in np.asarray(v, float)) + ")"


def _g(v, scale: float = 1.0, fmt: str = ".4g") -> str:
    v = float(v)
    return format(v / scale, fmt) if np.isfinite(v) else "n/a"


def _solid_fraction_at(ds: xr.Dataset, gap: float) -> float:
    """Solid fraction [1] when the punch rims are ``gap`` [m] apart: the solid volume between the
    punches (median of solid_fraction x tablet_volume over the compaction records) over the
    cavity volume, which is linear in the gap (a straight line fitted to tablet_volume vs
    thickness of the records)."""
    names = str(ds.attrs.get("stages", "")).split()
    need = {"stage", "thickness", "tablet_volume", "solid_fraction"}
    if "compaction" not in names or not need <= set(ds) or not np.isfinite(gap):
        return float("nan")
    h, v, phi = (ds[k].values.astype(float) for k in ("thickness", "tablet_volume", "solid_fraction"))
    ok = np.isfinite(h) & np.isfinite(v)
    comp = ok & np.isfinite(phi) & (ds["stage"].values == names.index("compaction"))
    if not comp.any() or np.ptp(h[ok]) <= 0:
        return float("nan")
    slope, offset = np.polyfit(h[ok], v[ok], 1)
    return float(np.median(phi[comp] * v[comp]) / (slope * gap + offset))


_TABLET_COLUMNS = (  # header, variable (None: solid fraction at min_thickness), scale
    ("max P [MPa]", "max_pressure", 1e6), ("phi peak [1]", None, 1.0), ("eject F [N]", "ejection_force", 1.0),
    ("ER in-die [%]", "in_die_elastic_recovery", 0.01), ("ER out [%]", "out_of_die_elastic_recovery", 0.01),
    ("ER radial [%]", "radial_elastic_recovery", 0.01), ("hardness [N]", "hardness", 1.0),
    ("tensile [MPa]", "tensile_strength", 1e6),
)  # fmt: skip
_PAD = "\n" + " " * 15


def _tablet_table(ds: xr.Dataset) -> list[str]:
    w = max(6, *(len(str(n)) for n in ds["tablet"].values))
    rows = [f"{'tablet':<{w}}  " + "  ".join(f"{h:>13}" for h, _, _ in _TABLET_COLUMNS)]
    for k, name in enumerate(ds["tablet"].values):
        cells = []
        for _, key, scale in _TABLET_COLUMNS:
            if key is None:
                v = _solid_fraction_at(ds, float(ds["min_thickness"].values[k])) if "min_thickness" in ds \
                    else float("nan")  # fmt: skip
            else:
                v = ds[key].values[k] if key in ds else float("nan")
            cells.append(f"{_g(v, scale):>13}")
        rows.append(f"{str(name):<{w}}  " + "  ".join(cells))
    return rows


def _stage_rows(ds: xr.Dataset) -> list[str]:
    names = str(ds.attrs.get("stages", "")).split()
    st, t = ds["stage"].values.astype(int), ds["time"].values
    cut = np.flatnonzero(np.diff(st)) + 1
    rows = []
    for s0, s1 in zip(np.r_[0, cut], np.r_[cut, len(st)], strict=True):
        name = names[st[s0]] if 0 <= st[s0] < len(names) else str(st[s0])
        end = t[s1] if s1 < len(t) else t[-1]
        rows.append(f"{name:<11} {t[s0] * 1e3:9.4g} - {end * 1e3:9.4g} ms  ({s1 - s0} records)")
    return rows


def summarize_press(ds: xr.Dataset, snapshots: list[dict] | None = None) -> str:
    """A terminal summary of a press run file: parameters, one row per tablet (max pressure,
    solid fraction at the peak (at min_thickness), ejection force, elastic recoveries, hardness,
    tensile strength), stage boundaries [ms], warnings and ``snapshots`` (the dicts of
    :func:`dem.press.dataset.snapshot_info`)."""
    from .press.dataset import run_warnings

    a = ds.attrs
    lines = [f"{a.get('title')}  [{a.get('source', '?')}]  seed {a.get('seed', '?')}"]
    if "config_sha256" in a:
        lines.append(f"config sha256  {a['config_sha256']}")
    params = []
    for k in ds.coords:
        if ds[k].dims == ("run",):
            v = np.asarray(ds[k].values).ravel()[0]
            text = _g(v) if np.asarray(v).dtype.kind in "fiu" else str(v)
            params.append(f"{k} = {text} {ds[k].attrs.get('units', '')}".rstrip())
    lines.append("parameters     " + (_PAD.join(params) if params else "none"))
    n_rec = ds.sizes.get("record", 0)
    if n_rec:
        t = ds["time"].values
        lines.append(f"records        {n_rec}, t = {t[0] * 1e3:.4g} - {t[-1] * 1e3:.4g} ms")
    if ds.sizes.get("tablet", 0):
        lines.append("tablets        " + _PAD.join(_tablet_table(ds)))
    if n_rec and "stage" in ds:
        lines.append("stages         " + _PAD.join(_stage_rows(ds)))
    marks = [(k, text) for k, text in (("rearrangement_end_time", "rearrangement ends"),
             ("breakage_end_time", "cluster breakage ends"), ("loading_end_time", "loading ends"))
             if k in ds]  # fmt: skip
    if marks:
        lines.append("compaction     " + ", ".join(f"{text} {_g(float(ds[k]), 1e-3)} ms"
                                                   for k, text in marks))  # fmt: skip
    warns = run_warnings(ds)
    lines.append(f"warnings       {len(warns)}" + "".join(f"{_PAD}- {x}" for x in warns))
    if snapshots is not None:
        rows = [f"{s['name']:<9} t = {s['time'] * 1e3:.4g} ms, step {s['step']}: {s['particles']} particles, "
                f"{s['contacts']} contacts, {s['bonds']} bonds, {s['force_chains']} force chains"
                for s in snapshots]  # fmt: skip
        lines.append("snapshots      " + (_PAD.join(rows) if rows else "none"))
    return "\n".join(lines)


def summarize(ds: xr.Dataset, snapshots: list[dict] | None = None) -> str:
    """A terminal summary of a run file (what ``tabletdem inspect`` prints); press run files
    (title ``"TabletDEM press run"``) get :func:`summarize_press` with ``snapshots``."""
    from .press.dataset import PRESS_TITLE

    if ds.attrs.get("title") == PRESS_TITLE:
        return summarize_press(ds, snapshots)
    lines = [f"{ds.attrs.get('title', 'TabletDEM run')}  [{ds.attrs.get('source', '?')}]"]
    species = [str(s) for s in ds["species_name"].values]
    counts = np.bincount(ds["species"].values, minlength=len(species))
    n = ds.sizes.get("particle", 0)
    lines.append(f"particles      {n}  (" + ", ".join(f"{s}: {c}" for s, c in zip(
        species, counts, strict=True)) + ")")  # fmt: skip
    k = ds.sizes.get("time", 0)
    t_end = float(ds["time"].values[-1]) if k else float(ds.attrs.get("final_time", 0.0))
    dt = ds.attrs.get("time_step")
    lines.append(f"duration       {t_end:.6g} s in {ds.attrs.get('n_steps', '?')} steps"
                 + (f" of {dt:.4g} s" if dt else "") + f", {k} records")  # fmt: skip
    lines.append(f"contact model  normal {ds.attrs.get('normal_model', '?')}, rolling "
                 f"{ds.attrs.get('rolling_model', '?')}; seed {ds.attrs.get('seed', '?')}")
    if k:
        lines.append(f"final KE       {float(ds['kinetic_energy'].values[-1]):.4g} J")
        lines.append(f"final contacts {int(ds['n_contacts'].values[-1])}, coordination number "
                     f"{float(ds['coordination_number'].values[-1]):.3f}")
        if "intact_bonds" in ds and int(ds["intact_bonds"].values[0]) > 0:
            n_cl = int(ds["cluster"].values.max()) + 1 if "cluster" in ds else "?"
            lines.append(f"bonds          intact {int(ds['intact_bonds'].values[0])} -> "
                         f"{int(ds['intact_bonds'].values[-1])} ({n_cl} clusters)")
    if ds.sizes.get("wall", 0):
        w = max(4, *(len(str(x)) for x in ds["wall"].values))
        lines.append(f"walls (final)  {'name':<{w}}  {'type':<8}  {'force [N]':<38}  "
                     f"{'position [m]':<38}  peak |force| [N]")
        for i, name in enumerate(ds["wall"].values):
            kind = str(ds["wall_type"].values[i]) if "wall_type" in ds else ""
            f = ds["wall_force"].values[-1, i] if k else np.full(3, np.nan)
            p = ds["wall_position"].values[-1, i] if k else np.full(3, np.nan)
            peak = float(np.linalg.norm(ds["wall_force"].values[:, i], axis=-1).max()) if k \
                else np.nan
            lines.append(f"               {str(name):<{w}}  {kind:<8}  {_vec(f)}  {_vec(p)}  "
                         f"{peak:.4g}")
    lines.append(f"config sha256  {ds.attrs.get('config_sha256', '?')}")
    return "\n".join(lines)
