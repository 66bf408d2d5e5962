"""Optimisation stage: NSGA-II on the surrogates with two objectives, the misfit of the
predicted tabletability and of the predicted compressibility to the measured curves
(:func:`calibration.objectives.curve_misfit`), the Pareto front kept whole, and one compromise
chosen by a stated rule: the knee point of the front (:func:`calibration.optimise.knee_point`).
The parameter intervals (identifiability) are computed around the front, by default as the
non-implausible set of history matching (Craig et al. 1997; Vernon et al. 2010): every point
whose implausibility

    I(U) = max over both curves and the grid of |z - m(U)| / sqrt(s_z^2 + s_m(U)^2)

is at most ``cutoff`` (3, Pukelsheim's three-sigma rule; raised to 1.1 x the best point's I when
no point reaches it, i.e. when the model cannot match the data), with z the measured mean, s_z
its standard error (the replicate std / sqrt(replicates)) and m, s_m the surrogate's prediction
and its std (DEM run scatter included: the measured tablets are one packing too).  The
surrogate's own uncertainty thus widens the intervals: a poor surrogate cannot make a parameter
look identified.  ``rule: misfit`` keeps the older cut on the objectives (within ``rel_tol`` of
the best), which ignores that uncertainty."""

from __future__ import annotations

import numpy as np
import xarray as xr

from calibration.objectives import curve_misfit
from calibration.optimise import knee_point, nsga2
from calibration.parameters import ParameterSpace

from .settings import RESPONSES

__all__ = ["COMPROMISE_RULE", "calibrate", "make_implausibility", "make_objectives", "measured_curves"]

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
    replicates: int = 1,
) -> xr.Dataset:
    """Run NSGA-II and return the front, the knee, the prediction there and the intervals
    (``replicates``: of the measured curves, for the implausibility)."""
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
    data.update(_identifiability(front, space, objectives, identifiability_settings or {}, seed,
                                 implausibility=make_implausibility(models, curves, replicates)))  # fmt: skip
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


def make_implausibility(models: dict, curves: dict, replicates: int = 1):
    """``U (k, d) -> I (k, 2)``: per response the largest implausibility over the grid points
    where the measured mean and std are known (module docstring; ``replicates`` [1] turns the
    measured std into the standard error of the mean)."""
    if int(replicates) < 1:
        raise ValueError(f"replicates must be >= 1, got {replicates!r}")
    parts = []
    for response, (var, *_) in RESPONSES.items():
        z, s = (np.asarray(a, float) for a in curves[var])
        s = s / np.sqrt(int(replicates))
        ok = np.isfinite(z) & np.isfinite(s)
        parts.append((models[response], ok, z[ok], s[ok]))

    def implausibility(U):
        U = np.atleast_2d(np.asarray(U, float))
        out = np.empty((U.shape[0], len(parts)))
        for j, (model, ok, z, s) in enumerate(parts):
            mean, std = model.predict(U, return_std=True, include_noise=True)
            mean, std = np.asarray(mean, float)[:, ok], np.asarray(std, float)[:, ok]
            out[:, j] = (np.abs(z - mean) / np.sqrt(s**2 + std**2)).max(axis=1) if ok.any() else np.inf
        return out

    return implausibility


IDENTIFIABILITY_RULES = ("implausibility", "misfit")


def _identifiability(front, space, objectives, settings: dict, seed: int, implausibility=None) -> dict:
    """Per-parameter interval of the non-implausible (or near-optimal) set (module docstring;
    calibration.optimise.identifiability)."""
    from calibration.optimise import identifiability

    settings = dict(settings)
    rule = settings.pop("rule", "implausibility")
    cutoff = float(settings.pop("cutoff", 3.0))
    if rule not in IDENTIFIABILITY_RULES:
        raise ValueError(f"optimiser.identifiability.rule must be one of {IDENTIFIABILITY_RULES}, "
                         f"got {rule!r}")  # fmt: skip
    if rule == "implausibility" and implausibility is not None:
        U = np.concatenate([front.U, front.evaluated_U])
        rep = identifiability((U, implausibility(U)), space, objectives=implausibility, seed=seed,
                              floor=cutoff, **settings)  # fmt: skip
        cut = (f"largest implausibility max |z - m| / sqrt(s_z^2 + s_m^2) of the set (at least {cutoff:g}; "
               "1.1 x the best point's where none reaches it)")  # fmt: skip
        best = "the best point's implausibility"
    else:
        rep = identifiability(front, space, objectives=objectives, seed=seed, **settings)
        cut = "cut on the largest objective that defines the near-optimal set"
        best = "the best point's largest objective"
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
            {"long_name": f"interval narrower than {rep.width_fraction:g} of the bounds"},
        ),
        "near_optimal_threshold": (
            (),
            float(rep.threshold),
            {"units": "1", "long_name": cut},
        ),
        "near_optimal_best": (
            (),
            float(rep.best),
            {"units": "1", "long_name": best},
        ),
    }
    for k, p in enumerate(space):
        out[f"near_optimal_{p.name}"] = (
            ("bound",),
            [float(rep.low[k]), float(rep.high[k])],
            {"units": p.units, "long_name": f"near-optimal interval of {p.name}"},
        )
    return out
