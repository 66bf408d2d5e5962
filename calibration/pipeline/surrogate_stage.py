"""Surrogate stage: one Kriging model per response curve (tabletability: tensile strength vs
pressure; compressibility: volume reduction vs pressure) on the usable training runs, validated
by closed-form leave-one-out and on the held-out design points (never fitted), with R2, RMSE,
95 % coverage and a quality flag (``poor`` below ``r2_min``; reported, the pipeline goes on),
and variance-based sensitivities of each curve to each parameter (Jansen's first-order and
total-effect estimators on the surrogate mean, as listed in Saltelli et al. 2010, table 2),
aggregated over the grid with each grid point weighted by its variance."""

from __future__ import annotations

import numpy as np
import xarray as xr

from calibration.surrogate import CurveSurrogate, quality_flag, validate

from .settings import RESPONSES, split_points

__all__ = ["fit_surrogates", "sensitivities"]


def sensitivities(predict, dim: int, n: int = 512, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """First-order and total-effect indices ``(d,)`` of ``predict: U (k, d) -> Y (k, m)`` over the
    unit cube (Jansen estimators, ``n`` base samples, ``(d + 2) n`` evaluations); NaN when the
    predicted curves do not vary."""
    rng = np.random.default_rng(seed)
    A, B = rng.random((n, dim)), rng.random((n, dim))
    fA, fB = predict(A), predict(B)
    var = np.var(np.vstack([fA, fB]), axis=0)
    total_var = var.sum()
    first, total = np.full(dim, np.nan), np.full(dim, np.nan)
    if not total_var > 0:
        return first, total
    for i in range(dim):
        ABi = A.copy()
        ABi[:, i] = B[:, i]
        fABi = predict(ABi)
        first[i] = (total_var - 0.5 * np.mean((fB - fABi) ** 2, axis=0).sum()) / total_var
        total[i] = 0.5 * np.mean((fA - fABi) ** 2, axis=0).sum() / total_var
    return first, total


def _metric_vars(prefix: str, m: dict, units: str, kind: str) -> dict:
    def f(key):
        return float(m.get(key, np.nan)) if m else np.nan

    return {
        f"{prefix}_{kind}_r2": ((), f("R2"), {"units": "1", "long_name": f"{kind} R2"}),
        f"{prefix}_{kind}_rmse": ((), f("RMSE"), {"units": units, "long_name": f"{kind} RMSE"}),
        f"{prefix}_{kind}_coverage_95": (
            (),
            f("coverage_95"),
            {"units": "1", "long_name": f"{kind}: fraction within 1.96 predicted std"},
        ),
    }


def fit_surrogates(
    responses: xr.Dataset,
    design: xr.Dataset,
    noise: bool = True,
    r2_min: float = 0.8,
    seed: int = 0,
    n_sensitivity: int = 512,
) -> tuple[dict, xr.Dataset]:
    """Fit and validate the two surrogates of one material.

    Returns ``(models, diagnostics)``: ``models = {response: CurveSurrogate}`` (plus
    ``"parameters"``, the names in column order), and a dataset on ``(point, pressure,
    parameter)`` with, per response variable ``v``: ``v_validation_prediction`` and ``_std``
    (leave-one-out at training points, the held-out prediction at test points), ``v_loo_r2``,
    ``_rmse``, ``_coverage_95``, the same for ``holdout``, ``v_quality``, ``v_length_scale``
    (component, parameter), ``v_first_order_sensitivity`` and ``v_total_sensitivity``."""
    names = [str(p) for p in responses["point"].values]
    roles = split_points(names)
    usable = responses["usable"].values.astype(bool)
    train = [i for i in roles["train"] if usable[i]]
    test = [i for i in roles["test"] if usable[i]]
    if len(train) < 3:
        raise ValueError(
            f"{responses.attrs.get('material', '')}: only {len(train)} usable training runs of "
            f"{len(roles['train'])}; a surrogate needs 3 (see run_status in the responses)"
        )
    U = design["unit"].sel(point=names).values
    models = {"parameters": [str(p) for p in design["parameter"].values]}
    data = {}
    kind = np.array(["unused"] * len(names), dtype=object)
    kind[train], kind[test] = "leave-one-out", "held-out"
    data["validation_kind"] = (("point",), kind, {"long_name": "how each point validates the surrogates"})
    for response, (var, units, long, _) in RESPONSES.items():
        Y = responses[var].values
        model = CurveSurrogate(noise=noise, seed=seed).fit(U[train], Y[train])
        models[response] = model
        loo = model.leave_one_out()
        pred = np.full(Y.shape, np.nan)
        std = np.full(Y.shape, np.nan)
        pred[train], std[train] = loo["prediction"], loo["std"]
        held = validate(model, U[test], Y[test]) if len(test) >= 2 else {}
        if test:  # one held-out run still gets its prediction (R2 needs two)
            pred[test], std[test] = model.predict(U[test], return_std=True, include_noise=True)
        flags = [quality_flag(loo, r2_min)] + ([quality_flag(held, r2_min)] if held else [])
        quality = "poor" if "poor" in flags else ("good" if held else "good (leave-one-out only)")
        data[f"{var}_validation_prediction"] = (
            ("point", "pressure"),
            pred,
            {"units": units, "long_name": f"surrogate prediction of the {long} (LOO or held-out)"},
        )
        data[f"{var}_validation_std"] = (
            ("point", "pressure"),
            std,
            {"units": units, "long_name": "predicted standard deviation, run scatter included"},
        )
        data.update(_metric_vars(var, loo, units, "loo"))
        data.update(_metric_vars(var, held, units, "holdout"))
        data[f"{var}_quality"] = ((), quality, {"long_name": f"surrogate quality (R2 >= {r2_min} good)"})
        ls = np.atleast_2d(np.asarray(model.length_scales, float))
        data[f"{var}_length_scale"] = (
            (f"{var}_component", "parameter"),
            ls,
            {"units": "1", "long_name": "Kriging length scale per basis component, unit-cube units"},
        )
        first, total = sensitivities(model.predict, U.shape[1], n_sensitivity, seed)
        data[f"{var}_first_order_sensitivity"] = (
            ("parameter",),
            first,
            {"units": "1", "long_name": f"first-order variance share of the {long} curve"},
        )
        data[f"{var}_total_sensitivity"] = (
            ("parameter",),
            total,
            {"units": "1", "long_name": f"total-effect variance share of the {long} curve"},
        )
    ds = xr.Dataset(
        data,
        coords={"point": names, "pressure": responses["pressure"], "parameter": design["parameter"].values},
        attrs={
            "material": responses.attrs.get("material", ""),
            "seed": seed,
            "r2_min": r2_min,
            "n_train_used": len(train),
            "n_test_used": len(test),
        },
    )
    return models, ds
