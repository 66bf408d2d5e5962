"""Responses stage: tabletability and compressibility of every run of a material on the fixed
pressure grid (:func:`calibration.responses.responses_from_run`), with the raw tablet points and
loading envelopes, the run's status, and whether the run can train a surrogate."""

from __future__ import annotations

import numpy as np
import xarray as xr

from calibration.responses import responses_from_run

__all__ = ["gather_responses"]


def _pad(rows, fill=np.nan) -> np.ndarray:
    n = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), n), fill, dtype=float)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out


def gather_responses(runs: dict, grid, material: str = "") -> xr.Dataset:
    """``runs = {point: run file}`` -> dataset on ``(point, pressure)`` plus raw points.

    ``usable (point,)`` is true when the run finished (status ``ok``) and both curves are finite
    on the whole grid; only usable runs are fitted or used to validate."""
    grid = np.asarray(grid, float)
    points = list(runs)
    res, status, code, message = [], [], [], []
    for p in points:
        res.append(responses_from_run(runs[p], grid))
        with xr.open_dataset(runs[p]) as ds:
            status.append(str(ds.attrs.get("workflow_status", "ok")))
            code.append(int(ds.attrs.get("workflow_exit_code", 0)))
            message.append(str(ds.attrs.get("workflow_message", "")))
    ts = np.array([r["tensile_strength_on_grid"] for r in res]).reshape(len(points), grid.size)
    vr = np.array([r["volume_reduction_on_grid"] for r in res]).reshape(len(points), grid.size)
    usable = np.isfinite(ts).all(axis=1) & np.isfinite(vr).all(axis=1) & (np.array(status) == "ok")
    data = {
        "tensile_strength": (
            ("point", "pressure"),
            ts,
            {"units": "Pa", "long_name": "tablet tensile strength on the pressure grid (DEM)"},
        ),
        "volume_reduction": (
            ("point", "pressure"),
            vr,
            {"units": "1", "long_name": "in-die volume reduction (V0 - V) / V0 on the pressure grid (DEM)"},
        ),
        "tablet_pressure": (
            ("point", "tablet"),
            _pad([r["tablet_pressure"] for r in res]),
            {"units": "Pa", "long_name": "largest upper punch pressure of each tablet"},
        ),
        "tablet_tensile_strength": (
            ("point", "tablet"),
            _pad([r["tensile_strength"] for r in res]),
            {"units": "Pa", "long_name": "tensile strength of each tablet"},
        ),
        "envelope_pressure": (
            ("point", "envelope_sample"),
            _pad([r["compaction_pressure"] for r in res]),
            {"units": "Pa", "long_name": "upper punch pressure on the loading envelope"},
        ),
        "envelope_volume_reduction": (
            ("point", "envelope_sample"),
            _pad([r["volume_reduction"] for r in res]),
            {"units": "1", "long_name": "volume reduction on the loading envelope"},
        ),
        "run_exit_code": (
            ("point",),
            np.array(code, np.int32),
            {"units": "1", "long_name": "tabletdem press exit code (0 ok, 1 unstable, 3 a stage stopped)"},
        ),
        "run_status": (("point",), np.array(status, dtype=object), {"long_name": "run status"}),
        "run_message": (("point",), np.array(message, dtype=object), {"long_name": "why the run stopped"}),
        "usable": (("point",), usable, {"long_name": "run finished and both curves are finite on the grid"}),
    }
    return xr.Dataset(
        data,
        coords={
            "point": points,
            "pressure": ("pressure", grid, {"units": "Pa", "long_name": "compaction pressure (grid)"}),
        },
        attrs={"material": material},
    )
