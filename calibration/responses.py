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

First breaks from the curve (``first_break``, default on): a tablet whose hardness test found
no break (the engine needs the force to stay ``break_drop`` below its peak over 1 % of the
diameter of plate travel; a sticky, plastic tablet cracks, then the plates re-load the pieces
within that span and crush on) but whose force curve is stored gets its hardness from that
curve: the peak before the first drop of ``break_drop`` (the run's setting, default 0.25) that
lasts three samples (:func:`dem.analysis.break_detection.detect_break` with no span), and its
strength by Fell-Newton or, for concave punches, Pitt et al. from its diameter and thicknesses.
``strength_source`` says which tablets: ``"engine"`` or ``"first_break"``.

Values on a pressure grid are linear interpolations, NaN outside the sampled pressures (no
extrapolation), the same convention as :meth:`calibration.measured.MeasuredMaterial.on_grid`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from dem.press.dataset import PRESS_TITLE
from dem.press.figures import volume_reduction

from .measured import interp_nan

__all__ = ["compressibility_curve", "first_break", "responses_from_dataset", "responses_from_run",
           "tabletability_points"]


def _run_config(ds: xr.Dataset) -> dict:
    try:
        cfg = yaml.safe_load(ds.attrs.get("config", "")) or {}
    except yaml.YAMLError:
        cfg = {}
    return cfg if isinstance(cfg, dict) else {}


def first_break(ds: xr.Dataset, k: int, drop_fraction: float | None = None) -> tuple[float, float]:
    """``(hardness [N], tensile strength [Pa])`` of tablet ``k`` from its stored hardness curve
    (module docstring); NaN when the curve holds no such drop."""
    from dem.analysis.break_detection import detect_break
    from dem.analysis.tablet_strength import fell_newton_tensile_strength, pitt_tensile_strength

    if "hardness_force" not in ds or "hardness_displacement" not in ds:
        return math.nan, math.nan
    press = _run_config(ds).get("press") or {}
    if drop_fraction is None:
        hard = press.get("hardness")
        drop_fraction = float(hard.get("break_drop", 0.25)) if isinstance(hard, dict) else 0.25
    f = ds["hardness_force"].values[k].astype(float)
    x = ds["hardness_displacement"].values[k].astype(float)
    ok = np.isfinite(f) & np.isfinite(x)
    if ok.sum() < 5:
        return math.nan, math.nan
    brk = detect_break(f[ok], x[ok], drop_fraction, min_drop_span=0.0)
    if brk is None:
        return math.nan, math.nan
    d, t = float(ds["tablet_diameter"].values[k]), float(ds["tablet_thickness"].values[k])
    if not (d > 0 and t > 0):
        return float(brk.peak_force), math.nan
    if (press.get("tooling") or {}).get("cup_radius") is not None:
        w = float(ds["tablet_band_thickness"].values[k])
        return float(brk.peak_force), float(pitt_tensile_strength(brk.peak_force, d, t, w))
    return float(brk.peak_force), float(fell_newton_tensile_strength(brk.peak_force, d, t))


def tabletability_points(ds: xr.Dataset, first_breaks: bool = True) -> dict:
    """``{"tablet", "pressure" [Pa], "tensile_strength" [Pa], "hardness" [N],
    "strength_source"}`` (n,) of the tablets with a finite strength and pressure, sorted by
    pressure; with ``first_breaks`` a tablet without an engine break gets its first break from
    the curve (module docstring)."""
    p = ds["max_pressure"].values.astype(float)
    s = ds["tensile_strength"].values.astype(float).copy()
    h = ds["hardness"].values.astype(float).copy() if "hardness" in ds else np.full(p.shape, np.nan)
    source = np.array(["engine"] * len(p), dtype=object)
    if first_breaks:
        for k in np.flatnonzero(~np.isfinite(s) & np.isfinite(p)):
            h[k], s[k] = first_break(ds, int(k))
            source[k] = "first_break"
    names = np.asarray(ds["tablet"].values).astype(str)
    ok = np.isfinite(p) & np.isfinite(s)
    order = np.argsort(p[ok], kind="stable")
    return {"tablet": names[ok][order].tolist(), "pressure": p[ok][order], "tensile_strength": s[ok][order],
            "hardness": h[ok][order], "strength_source": source[ok][order].tolist()}  # fmt: skip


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


def responses_from_dataset(ds: xr.Dataset, pressure_grid, with_tablets: bool = True,
                           first_breaks: bool = True) -> dict:  # fmt: skip
    """The responses of an open press run dataset; see :func:`responses_from_run`."""
    if ds.attrs.get("title") != PRESS_TITLE:
        raise ValueError(f"not a press run (title {ds.attrs.get('title')!r}, expected {PRESS_TITLE!r})")
    grid = np.asarray(pressure_grid, float)
    tab = tabletability_points(ds, first_breaks)
    pc, c = compressibility_curve(ds, with_tablets)
    return {
        "pressure_grid": grid,
        "tablet": tab["tablet"],
        "tablet_pressure": tab["pressure"],
        "tensile_strength": tab["tensile_strength"],
        "hardness": tab["hardness"],
        "strength_source": tab["strength_source"],
        "tensile_strength_on_grid": interp_nan(tab["pressure"], tab["tensile_strength"], grid),
        "hardness_on_grid": interp_nan(tab["pressure"], tab["hardness"], grid),
        "compaction_pressure": pc,
        "volume_reduction": c,
        "volume_reduction_on_grid": interp_nan(pc, c, grid),
    }


def responses_from_run(path, pressure_grid, with_tablets: bool = True, first_breaks: bool = True) -> dict:
    """Tabletability, compressibility and hardness of a press run file at ``pressure_grid (g,)``
    [Pa].

    Returns ``{"pressure_grid" (g,) [Pa]; per tablet, sorted by pressure: "tablet" (names),
    "tablet_pressure" (n,) [Pa] (its max_pressure), "tensile_strength" (n,) [Pa], "hardness"
    (n,) [N], "strength_source" (n,) ("engine" | "first_break"); "tensile_strength_on_grid",
    "hardness_on_grid" (g,); the loading envelope: "compaction_pressure" (m,) [Pa],
    "volume_reduction" (m,) [1] (with the tablets' peak states if ``with_tablets``);
    "volume_reduction_on_grid" (g,) [1]}``; grid values NaN outside the sampled pressures.
    ValueError for a file that is not a press run."""
    path = Path(path)
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    return responses_from_dataset(ds, pressure_grid, with_tablets, first_breaks)
