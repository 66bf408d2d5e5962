"""One netCDF file per press run: the time series, one row per tablet (the main run and each
tabletability branch), the hardness curves, the compaction stages, the snapshots (groups
``snapshot_<name>``), parameters as coordinates on a length-1 ``run`` dimension, and the
config text, its SHA-256 and the seed as attributes.  Every numeric variable carries CF
``units``; the file is written under a temporary name and renamed.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import xarray as xr

from ..analysis.compaction_stages import compaction_stages
from .records import STAGES

TABLET_FIELDS = {  # result key: (units, long name)
    "max_pressure": ("Pa", "largest upper punch pressure"),
    "min_thickness": ("m", "rim gap at the largest pressure"),
    "release_thickness": ("m", "rim gap when the upper punch loses contact"),
    "in_die_elastic_recovery": ("1", "(H_release - H_min) / H_min"),
    "ejection_force": ("N", "largest lower punch force during ejection"),
    "tablet_thickness": ("m", "overall tablet thickness after rest"),
    "tablet_band_thickness": ("m", "band (rim) thickness after rest"),
    "tablet_diameter": ("m", "tablet diameter after rest"),
    "out_of_die_elastic_recovery": ("1", "(T_rest - T_min) / T_min, overall thickness"),
    "radial_elastic_recovery": ("1", "(D_rest - D_die) / D_die"),
    "hardness": ("N", "diametrical-compression peak force"),
    "tensile_strength": ("Pa", "Fell-Newton (flat) or Pitt et al. (convex) tensile strength"),
    "peak_displacement": ("m", "plate travel at the peak force"),
    "crack_span": ("1", "fraction of the loaded diameter crossed by bonds broken in the hardness test"),
}
CURVES = {"displacement": "m", "force": "N", "intact_bonds": "1"}
PRESS_TITLE = "TabletDEM press run"


def _tablets(progress: dict) -> list[tuple[str, dict]]:
    rows = [("main", progress["results"])]
    for key, res in sorted(progress["branches"].items(), key=lambda kv: float(kv[0])):
        rows.append((f"branch {key} Pa", res))
    return rows


def _volume_reduction(rows) -> np.ndarray:
    """Kawakita volume reduction of the compaction and unloading records from the first
    compaction record with upper punch force > 0 on (NaN elsewhere: ejection moves both punches)."""
    comp, unl = STAGES.index("compaction"), STAGES.index("unloading")
    first = next((k for k, r in enumerate(rows) if r["stage"] == comp and r["upper_punch_force"] > 0), None)
    c = np.full(len(rows), math.nan)
    if first is not None:
        v = np.array([r["tablet_volume"] for r in rows], float)
        keep = np.array([r["stage"] in (comp, unl) for r in rows]) & (np.arange(len(rows)) >= first)
        c[keep] = (v[first] - v[keep]) / v[first]
    return c


def _stages(progress: dict) -> dict:
    rows = [r for r in progress["rows"] if r["stage"] == STAGES.index("compaction")]
    if len(rows) < 12:
        return {}
    t = np.array([r["time"] for r in rows])
    p = np.array([r["upper_punch_pressure"] for r in rows])
    phi = np.array([r["solid_fraction"] for r in rows])
    nb = np.array([r["intact_bonds"] for r in rows], float)
    st = compaction_stages(t, p, phi, nb if nb[0] > 0 else None)
    return {"rearrangement_end_time": (st.rearrangement_end_time, "s", "end of rearrangement"),
            "breakage_end_time": (st.breakage_end_time, "s", f"end of cluster breakage ({st.method})"),
            "loading_end_time": (st.loading_end_time, "s", "peak of the loading")}  # fmt: skip


def press_dataset(progress: dict, parameters: dict | None = None, attrs: dict | None = None) -> xr.Dataset:
    """The run's dataset from a :class:`~dem.press.protocol.Protocol` progress dict.

    ``parameters``: ``{name: (value, units)}`` stored as coordinates on the ``run`` dimension.
    """
    data = {}
    rows = progress["rows"]
    if rows:
        from .records import UNITS

        for key in rows[0]:
            vals = np.array([r.get(key, math.nan) for r in rows])
            units, long = UNITS.get(key, ("1", "intact bonds between species " + key[len("intact_bonds_"):]))
            data[key] = (("record",), vals, {"units": units, "long_name": long})
    if rows and "tablet_volume" in data:
        data["volume_reduction"] = (("record",), _volume_reduction(rows), {
            "units": "1", "long_name": "(V0 - V) / V0 in compaction and unloading, V0 the cavity "
            "volume at the first loaded compaction record"})  # fmt: skip
    tablets = _tablets(progress)
    for key, (units, long) in TABLET_FIELDS.items():
        vals = np.array([float(res.get(key, math.nan)) for _, res in tablets])
        data[key] = (("tablet",), vals, {"units": units, "long_name": long})
    n = max((len(res.get("hardness_curve", {}).get("force", [])) for _, res in tablets), default=0)
    for key, units in CURVES.items():
        arr = np.full((len(tablets), n), math.nan)
        for k, (_, res) in enumerate(tablets):
            v = res.get("hardness_curve", {}).get(key, [])
            arr[k, : len(v)] = v
        data[f"hardness_{key}"] = (("tablet", "hardness_sample"), arr,
                                   {"units": units, "long_name": f"hardness test {key}"})  # fmt: skip
    for key, (value, units, long) in _stages(progress).items():
        data[key] = ((), value, {"units": units, "long_name": long})
    coords = {"tablet": [name for name, _ in tablets]}
    for name, (value, units) in (parameters or {}).items():
        coords[name] = (("run",), [value], {"units": units})
    errors = [res["hardness_error"] for _, res in tablets if "hardness_error" in res]
    ds = xr.Dataset(data, coords=coords, attrs={
        "title": PRESS_TITLE, "Conventions": "CF-1.8", "stages": " ".join(STAGES),
        "warnings": json.dumps(progress.get("warnings", []) + errors), **(attrs or {})})  # fmt: skip
    return ds


def write_press_run(path, ds: xr.Dataset, work) -> Path:
    """Write ``ds`` and the snapshots of ``work`` (groups ``snapshot_<name>``) atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        ds.to_netcdf(tmp)
        for snap in sorted(Path(work).glob("snapshot_*.nc")):
            with xr.open_dataset(snap) as s:
                s.load().to_netcdf(tmp, mode="a", group=snap.stem)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def read_snapshot(path, name: str) -> xr.Dataset:
    """Snapshot ``name`` (e.g. ``"peak"``) of a press run file."""
    with xr.open_dataset(path, group=f"snapshot_{name}") as ds:
        return ds.load()


def _snapshot_groups(nc) -> list[str]:
    """Snapshot names of an open netCDF4 file, sorted by time."""
    times = {g[len("snapshot_"):]: float(getattr(nc.groups[g], "time", math.nan))
             for g in nc.groups if g.startswith("snapshot_")}  # fmt: skip
    return sorted(times, key=lambda k: (times[k], k))


def snapshot_names(path) -> list[str]:
    """Names of the snapshot groups of a press run file (``snapshot_<name>``), sorted by time."""
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        return _snapshot_groups(nc)


def snapshot_info(path) -> list[dict]:
    """Per snapshot group: name, time [s], step, particles, contacts, bonds, force_chains (no data read)."""
    import netCDF4

    out = []
    with netCDF4.Dataset(path) as nc:
        for name in _snapshot_groups(nc):
            g = nc.groups[f"snapshot_{name}"]
            dims = {k: len(v) for k, v in g.dimensions.items()}
            out.append({"name": name, "time": float(getattr(g, "time", math.nan)),
                        "step": int(getattr(g, "step", -1)), "particles": dims.get("particle", 0),
                        "contacts": dims.get("contact", 0), "bonds": dims.get("bond", 0),
                        "force_chains": int(getattr(g, "force_chains", -1))})  # fmt: skip
    return out


def _read(path, root: bool = True) -> tuple[xr.Dataset | None, dict]:
    """The root dataset and every snapshot, loaded through one netCDF4 handle (opening the file
    once: several handles opened and closed while xarray caches another can crash HDF5)."""
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        ds = xr.open_dataset(xr.backends.NetCDF4DataStore(nc)).load() if root else None
        snaps = {n: xr.open_dataset(xr.backends.NetCDF4DataStore(nc.groups[f"snapshot_{n}"])).load()
                 for n in _snapshot_groups(nc)}  # fmt: skip
    return ds, snaps


def load_press_run(path_or_dataset, snapshots: dict | None = None) -> tuple[xr.Dataset, dict]:
    """``(dataset, {name: snapshot})`` of a press run file or of an in-memory dataset.

    A dataset comes with the ``snapshots`` given (default: those of the file it was opened
    from, if any).  ValueError when the title is not ``"TabletDEM press run"``."""
    if isinstance(path_or_dataset, xr.Dataset):
        ds = path_or_dataset
        source = ds.encoding.get("source")
        if snapshots is None:
            snapshots = _read(source, root=False)[1] if source and Path(source).is_file() else {}
    else:
        ds, found = _read(Path(path_or_dataset))
        snapshots = found if snapshots is None else snapshots
    if ds.attrs.get("title") != PRESS_TITLE:
        raise ValueError(f"not a press run (title {ds.attrs.get('title')!r}, expected {PRESS_TITLE!r})")
    return ds, dict(snapshots)


def run_warnings(ds: xr.Dataset) -> list[str]:
    """The run's warnings (the JSON list in the ``warnings`` attribute)."""
    try:
        return [str(w) for w in json.loads(ds.attrs.get("warnings", "[]"))]
    except (TypeError, ValueError):
        return [str(ds.attrs["warnings"])]
