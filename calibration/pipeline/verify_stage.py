"""Verification stage: a real DEM run at the chosen parameters, compared with the surrogate's
prediction there and with the measurements (the same misfits as the objectives)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from calibration.objectives import curve_misfit
from calibration.parameters import ParameterSpace
from calibration.responses import responses_from_run

from .settings import RESPONSES

__all__ = ["chosen_values", "compare_verification", "plausibility"]


def chosen_values(optimised: xr.Dataset, space: ParameterSpace) -> dict:
    """``{target: physical value}`` of the chosen (knee) point."""
    x = space.from_unit(optimised["chosen_unit"].sel(parameter=list(space.names)).values)
    return {p.target: float(v) for p, v in zip(space, x, strict=True)}


def _misfit(sim, mean, std, use_std: bool) -> float:
    scale = std if use_std and np.isfinite(std).any() else None
    try:
        return float(curve_misfit(sim, mean, scale, relative=True))
    except ValueError:  # no grid point where both curves are finite (a failed run)
        return float("nan")


def compare_verification(run, optimised: xr.Dataset, use_std: bool = True) -> xr.Dataset:
    """DEM curves of the verification ``run`` file on the grid of ``optimised`` (the
    optimisation dataset), beside the prediction and the measurements there.

    Per response variable ``v``: ``verification_v (pressure,)``; ``verification_<objective>``
    (the DEM run's misfit to the measurements, as the objective scales it);
    ``v_surrogate_error`` (RMSE of prediction - DEM) and ``v_within_2std`` (fraction of grid
    points where the DEM value lies within 2 predicted std)."""
    grid = optimised["pressure"].values
    res = responses_from_run(run, grid)
    with xr.open_dataset(run) as ds:
        status = str(ds.attrs.get("workflow_status", "ok"))
        message = str(ds.attrs.get("workflow_message", ""))
    data = {}
    for response, (var, units, long, obj) in RESPONSES.items():
        dem = np.asarray(res[f"{var}_on_grid"], float)
        pred = optimised[f"{var}_predicted"].values
        std = optimised[f"{var}_predicted_std"].values
        mean, mstd = optimised[f"measured_{var}"].values, optimised[f"measured_{var}_std"].values
        ok = np.isfinite(dem)
        data[f"verification_{var}"] = (
            ("pressure",),
            dem,
            {"units": units, "long_name": f"{long} of the verification DEM run"},
        )
        data[f"verification_{obj}"] = (
            (),
            _misfit(dem, mean, mstd, use_std),
            {"units": "1", "long_name": f"{response} misfit of the verification DEM run to the measurements"},
        )
        err = float(np.sqrt(np.mean((pred[ok] - dem[ok]) ** 2))) if ok.any() else float("nan")
        within = float(np.mean(np.abs(pred[ok] - dem[ok]) <= 2 * std[ok])) if ok.any() else float("nan")
        data[f"{var}_surrogate_error"] = (
            (),
            err,
            {"units": units, "long_name": "RMSE of the surrogate prediction against the verification run"},
        )
        data[f"{var}_within_2std"] = (
            (),
            within,
            {
                "units": "1",
                "long_name": "fraction of grid points where the verification run is within 2 predicted std",
            },
        )
    data["verification_status"] = ((), status, {"long_name": "verification run status"})
    data["verification_message"] = ((), message, {"long_name": "why the verification run stopped"})
    return xr.Dataset(
        data,
        coords={"pressure": optimised["pressure"]},
        attrs={"material": optimised.attrs.get("material", "")},
    )


def plausibility(run, material: str, metadata, literature=None) -> xr.Dataset:
    """The verification ``run`` file against the literature anchors of ``material``
    (:mod:`calibration.plausibility`; ``literature``: ``literature.yaml`` or None, then no
    anchors), pressures rescaled by the published shear modulus of the measured data's
    ``metadata`` file over the run's."""
    import yaml

    from calibration.measured import load_literature
    from calibration.plausibility import modulus_factor, plausibility_dataset

    anchors = load_literature(literature) if literature else []
    meta = yaml.safe_load(Path(metadata).read_text())
    with xr.open_dataset(run) as ds:
        ds = ds.load()
    if "stage" not in ds:  # a run that stopped before recording (workflow_status failed)
        anchors = []
    return plausibility_dataset(ds, anchors, material, modulus_factor=modulus_factor(meta, ds, material))
