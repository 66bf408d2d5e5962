"""Design stage: an optimal Latin hypercube of training points and a second, independent one
of held-out points (never used for fitting; they validate the surrogate), per material."""

from __future__ import annotations

import numpy as np
import xarray as xr

from calibration.design import centred_l2_discrepancy, maximin_distance, optimal_latin_hypercube
from calibration.parameters import ParameterSpace

__all__ = ["design_dataset", "point_values"]


def design_dataset(
    space: ParameterSpace,
    n_train: int,
    n_test: int,
    seed: int,
    criterion: str = "maximin",
    material: str = "",
) -> xr.Dataset:
    """Points ``train000..`` (an optimal LHS of ``n_train`` with ``seed``) and ``test000..``
    (one of ``n_test`` with ``seed + 1``), as unit-cube coordinates ``unit (point, parameter)``
    and physical values ``<name> (point,)`` with their units."""
    parts, metrics = [], {}
    for role, n, s in (("train", n_train, seed), ("test", n_test, seed + 1)):
        if n == 0:
            continue
        u = optimal_latin_hypercube(n, space.dim, seed=s, criterion=criterion)
        parts.append(u)
        metrics[f"{role}_maximin_distance"] = float(maximin_distance(u)) if n > 1 else float("nan")
        metrics[f"{role}_centred_l2_discrepancy"] = float(centred_l2_discrepancy(u))
    U = np.vstack(parts)
    names = [f"train{i:03d}" for i in range(n_train)] + [f"test{i:03d}" for i in range(n_test)]
    X = space.from_unit(U)
    data = {"unit": (("point", "parameter"), U, {"units": "1", "long_name": "design point in the unit cube"})}
    for k, p in enumerate(space):
        data[p.name] = (
            ("point",),
            X[:, k],
            {
                "units": p.units,
                "long_name": p.description or p.name,
                "target": p.target,
                "scale": p.scale,
                "low": p.low,
                "high": p.high,
            },
        )
    return xr.Dataset(
        data,
        coords={
            "point": names,
            "parameter": list(space.names),
            "role": (("point",), [n[:-3] for n in names], {"long_name": "train: fitted; test: held out"}),
        },
        attrs={"material": material, "seed": seed, "criterion": criterion, **metrics},
    )


def point_values(design: xr.Dataset, point: str, space: ParameterSpace) -> dict:
    """``{target: physical value}`` of one design point, for :func:`calibration.dem_config.point_config`."""
    row = design["unit"].sel(point=point).values
    x = space.from_unit(row)
    return {p.target: float(v) for p, v in zip(space, x, strict=True)}
