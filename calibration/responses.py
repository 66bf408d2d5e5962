"""The measured-curve counterparts of a TabletDEM press run (``tabletdem press ... -o RUN.nc``).

- tabletability: tensile strength [Pa] vs each tablet's largest upper punch pressure [Pa] (the
  main tablet and every tabletability branch), sorted by pressure; tablets without a strength
  (hardness test failed) are left out;
- compressibility: volume reduction C = (V0 - V) / V0 [1] vs upper punch pressure [Pa] in the
  compaction stage, V0 the tablet volume at the first compaction record with upper punch force
  > 0 (:func:`dem.press.figures.volume_reduction`), on the loading envelope: the records where
  the pressure reaches a new maximum (the DEM pressure fluctuates during rearrangement; C grows
  monotonically in time, so C at the first reach of each pressure is well defined); with
  ``with_tablets`` (default) each tablet's (max_pressure, volume at min_thickness) joins the
  curve: those are states of the same loading (a branch is saved on the way up), and they give
  the curve its peak, which the records (every ``record_interval``) usually miss;
- hardness: diametrical-compression peak force [N] per tablet.

Values on a pressure grid are linear interpolations, NaN outside the sampled pressures (no
extrapolation), the same convention as :meth:`calibration.measured.MeasuredMaterial.on_grid`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from dem.press.dataset import PRESS_TITLE
from dem.press.figures import volume_reduction

from .measured import interp_nan

__all__ = ["compressibility_curve", "responses_from_dataset", "responses_from_run", "tabletability_points"]


def tabletability_points(ds: xr.Dataset) -> dict:
    """``{"tablet", "pressure" [Pa], "tensile_strength" [Pa], "hardness" [N]}`` (n,) of the
    tablets with a finite strength and pressure, sorted by pressure."""
    p = ds["max_pressure"].values.astype(float)
    s = ds["tensile_strength"].values.astype(float)
    h = ds["hardness"].values.astype(float) if "hardness" in ds else np.full(p.shape, np.nan)
    names = np.asarray(ds["tablet"].values).astype(str)
    ok = np.isfinite(p) & np.isfinite(s)
    order = np.argsort(p[ok], kind="stable")
    return {"tablet": names[ok][order].tolist(), "pressure": p[ok][order], "tensile_strength": s[ok][order],
            "hardness": h[ok][order]}  # fmt: skip


def compressibility_curve(ds: xr.Dataset, with_tablets: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """``(pressure (m,) [Pa], C (m,) [1])`` on the loading envelope of the compaction stage,
    with the tablets' peak states if ``with_tablets`` (module docstring); empty without loaded
    compaction records."""
    need = ("stage", "upper_punch_force", "upper_punch_pressure", "tablet_volume")
    if any(k not in ds for k in need) or ds.sizes.get("record", 0) == 0:
        return np.zeros(0), np.zeros(0)
    idx, c = volume_reduction(ds)
    if idx.size == 0:
        return np.zeros(0), np.zeros(0)
    p = ds["upper_punch_pressure"].values.astype(float)[idx]
    new_max = np.r_[True, p[1:] > np.maximum.accumulate(p)[:-1]]  # in time order
    p, c = p[new_max], np.asarray(c, float)[new_max]
    if with_tablets and "thickness" in ds and "min_thickness" in ds and len(idx) > 1:
        gap = ds["thickness"].values.astype(float)[idx]
        if np.ptp(gap) > 0:
            vol = ds["tablet_volume"].values.astype(float)[idx]
            slope, offset = np.polyfit(gap, vol, 1)  # V = A gap + the cups' volume
            pt = ds["max_pressure"].values.astype(float)
            vt = slope * ds["min_thickness"].values.astype(float) + offset
            v0 = float(ds["tablet_volume"].values[idx[0]])
            ok = np.isfinite(pt) & np.isfinite(vt) & (pt > p[0])
            order = np.argsort(np.r_[p, pt[ok]], kind="stable")
            p, c = np.r_[p, pt[ok]][order], np.r_[c, (v0 - vt[ok]) / v0][order]
            keep = np.r_[True, np.diff(p) > 0]  # a tablet at a record's pressure: the record
            p, c = p[keep], c[keep]
    return p, c


def responses_from_dataset(ds: xr.Dataset, pressure_grid, with_tablets: bool = True) -> dict:
    """The responses of an open press run dataset; see :func:`responses_from_run`."""
    if ds.attrs.get("title") != PRESS_TITLE:
        raise ValueError(f"not a press run (title {ds.attrs.get('title')!r}, expected {PRESS_TITLE!r})")
    grid = np.asarray(pressure_grid, float)
    tab = tabletability_points(ds)
    pc, c = compressibility_curve(ds, with_tablets)
    return {
        "pressure_grid": grid,
        "tablet": tab["tablet"],
        "tablet_pressure": tab["pressure"],
        "tensile_strength": tab["tensile_strength"],
        "hardness": tab["hardness"],
        "tensile_strength_on_grid": interp_nan(tab["pressure"], tab["tensile_strength"], grid),
        "hardness_on_grid": interp_nan(tab["pressure"], tab["hardness"], grid),
        "compaction_pressure": pc,
        "volume_reduction": c,
        "volume_reduction_on_grid": interp_nan(pc, c, grid),
    }


def responses_from_run(path, pressure_grid, with_tablets: bool = True) -> dict:
    """Tabletability, compressibility and hardness of a press run file at ``pressure_grid (g,)``
    [Pa].

    Returns ``{"pressure_grid" (g,) [Pa]; per tablet, sorted by pressure: "tablet" (names),
    "tablet_pressure" (n,) [Pa] (its max_pressure), "tensile_strength" (n,) [Pa], "hardness"
    (n,) [N]; "tensile_strength_on_grid", "hardness_on_grid" (g,); the loading envelope:
    "compaction_pressure" (m,) [Pa], "volume_reduction" (m,) [1] (with the tablets' peak states
    if ``with_tablets``); "volume_reduction_on_grid" (g,) [1]}``; grid values NaN outside the
    sampled pressures.  ValueError for a file that is
    not a press run."""
    path = Path(path)
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    return responses_from_dataset(ds, pressure_grid, with_tablets)
