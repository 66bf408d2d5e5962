"""Optimisation stage: NSGA-II on the surrogates with two objectives, the misfit of the
predicted tabletability and of the predicted compressibility to the measured curves
(:func:`calibration.objectives.curve_misfit`), the Pareto front kept whole, and one compromise
chosen by a stated rule: the knee point of the front (:func:`calibration.optimise.knee_point`).
The near-optimal parameter intervals (identifiability) are computed around the front."""

from __future__ import annotations

import numpy as np
import xarray as xr

from calibration.objectives import curve_misfit
from calibration.optimise import knee_point, nsga2
from calibration.parameters import ParameterSpace

from .settings import RESPONSES

__all__ = ["COMPROMISE_RULE", "calibrate", "make_objectives", "measured_curves"]

COMPROMISE_RULE = (
    "knee point of the Pareto front (calibration.optimise.knee_point: on the front "
    "normalised per objective, the point farthest from the line through the two extremes)"
)


def measured_curves(measured, grid) -> dict:
    """``{var: (mean (g,), std (g,))}`` of a :class:`~calibration.measured.MeasuredMaterial` on
    the grid, for both response variables."""
    on = measured.on_grid(np.asarray(grid, float))
    return {
        var: (np.asarray(on[f"{var}_mean"], float), np.asarray(on[f"{var}_std"], float))
        for var, *_ in RESPONSES.values()
    }


def make_objectives(models: dict, curves: dict, relative: bool = True, use_std: bool = True):
    """``U (k, d) -> F (k, 2)``: misfit of each surrogate's mean curve to the measured curve
    (scaled by the measured std where ``use_std`` and it is known, else by the measured range)."""
    parts = []
    for response, (var, *_) in RESPONSES.items():
        mean, std = curves[var]
        scale = std if use_std and relative and np.isfinite(std).any() else None
        parts.append((models[response], mean, scale))

    def objectives(U):
        U = np.atleast_2d(np.asarray(U, float))
        F = np.empty((U.shape[0], len(parts)))
        for j, (model, mean, scale) in enumerate(parts):
            pred = model.predict(U)
            F[:, j] = [curve_misfit(row, mean, scale, relative=relative) for row in pred]
        return F

    return objectives


def calibrate(
    models: dict,
    space: ParameterSpace,
    curves: dict,
    pop_size: int = 40,
    generations: int = 50,
    seed: int = 0,
    relative: bool = True,
    use_std: bool = True,
    identifiability_settings: dict | None = None,
    grid=None,
) -> xr.Dataset:
    """Run NSGA-II and return the front, the knee, the prediction there and the intervals."""
    objectives = make_objectives(models, curves, relative, use_std)
    front = nsga2(objectives, space.dim, pop_size=pop_size, generations=generations, seed=seed)
    knee = int(knee_point(front.F))
    X = space.from_unit(front.U)
    chosen_u = front.U[knee]
    x = X[knee]
    names = list(space.names)
    data = {
        "pareto_unit": (
            ("pareto", "parameter"),
            front.U,
            {"units": "1", "long_name": "Pareto front, unit cube"},
        )
    }
    for k, p in enumerate(space):
        data[f"pareto_{p.name}"] = (
            ("pareto",),
            X[:, k],
            {"units": p.units, "long_name": f"Pareto front: {p.name}"},
        )
        data[f"chosen_{p.name}"] = (
            (),
            float(x[k]),
            {"units": p.units, "long_name": f"chosen {p.name} (knee)"},
        )
    data["chosen_unit"] = (("parameter",), chosen_u, {"units": "1", "long_name": "chosen point, unit cube"})
    data["knee_index"] = ((), knee, {"units": "1", "long_name": "index of the chosen point on the front"})
    for j, (response, (var, units, long, obj)) in enumerate(RESPONSES.items()):
        data[obj] = (
            ("pareto",),
            front.F[:, j],
            {"units": "1", "long_name": f"{response} misfit (surrogate)"},
        )
        data[f"chosen_{obj}"] = (
            (),
            float(front.F[knee, j]),
            {"units": "1", "long_name": f"{response} misfit at the chosen point (surrogate)"},
        )
        mean, std = models[response].predict(chosen_u[None, :], return_std=True, include_noise=True)
        data[f"{var}_predicted"] = (
            ("pressure",),
            mean[0],
            {"units": units, "long_name": f"surrogate {long} at the chosen point"},
        )
        data[f"{var}_predicted_std"] = (
            ("pressure",),
            std[0],
            {"units": units, "long_name": "its standard deviation, run scatter included"},
        )
        m, s = curves[var]
        data[f"measured_{var}"] = (("pressure",), m, {"units": units, "long_name": f"measured {long} (mean)"})
        data[f"measured_{var}_std"] = (
            ("pressure",),
            s,
            {"units": units, "long_name": f"measured {long} (std)"},
        )
    data.update(_identifiability(front, space, objectives, identifiability_settings or {}, seed))
    coords = {"parameter": names, "bound": ["low", "high"]}
    if grid is not None:
        coords["pressure"] = (
            "pressure",
            np.asarray(grid, float),
            {"units": "Pa", "long_name": "compaction pressure (grid)"},
        )
    return xr.Dataset(
        data,
        coords=coords,
        attrs={
            "compromise_rule": COMPROMISE_RULE,
            "seed": seed,
            "pop_size": pop_size,
            "generations": generations,
            "misfit_scale": "measured std" if use_std else ("measured range" if relative else "none"),
        },
    )


def _identifiability(front, space, objectives, settings: dict, seed: int) -> dict:
    """Per-parameter interval of the near-optimal set (calibration.optimise.identifiability)."""
    from calibration.optimise import identifiability

    rep = identifiability(front, space, objectives=objectives, seed=seed, **settings)
    unit = space.to_unit(np.vstack([rep.low, rep.high]))
    out = {
        "near_optimal_unit": (
            ("parameter", "bound"),
            unit.T,
            {"units": "1", "long_name": "near-optimal interval in the unit cube"},
        ),
        "near_optimal_width": (
            ("parameter",),
            np.asarray(rep.width, float),
            {"units": "1", "long_name": "near-optimal interval as a fraction of the bounds"},
        ),
        "identified": (
            ("parameter",),
            np.asarray(rep.identified, bool),
            {"long_name": f"near-optimal interval narrower than {rep.width_fraction:g} of the bounds"},
        ),
        "near_optimal_threshold": (
            (),
            float(rep.threshold),
            {"units": "1", "long_name": "cut on the largest objective that defines the near-optimal set"},
        ),
    }
    for k, p in enumerate(space):
        out[f"near_optimal_{p.name}"] = (
            ("bound",),
            [float(rep.low[k]), float(rep.high[k])],
            {"units": p.units, "long_name": f"near-optimal interval of {p.name}"},
        )
    return out
