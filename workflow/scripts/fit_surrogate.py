"""Rule fit_surrogate: Kriging of both curves of one material, LOO and held-out validation."""

import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w")  # noqa: F821

import xarray as xr  # noqa: E402

from calibration.pipeline.io import write_netcdf  # noqa: E402
from calibration.pipeline.settings import material_seed  # noqa: E402
from calibration.pipeline.surrogate_stage import fit_surrogates  # noqa: E402

sm = snakemake  # noqa: F821
s = sm.config["surrogate"]
with xr.open_dataset(sm.input.responses) as responses, xr.open_dataset(sm.input.design) as design:
    models, diag = fit_surrogates(
        responses.load(),
        design.load(),
        noise=s["noise"],
        r2_min=s["r2_min"],
        seed=material_seed(sm.config, "surrogate", sm.wildcards.material),
        n_sensitivity=s["n_sensitivity"],
    )
write_netcdf(diag, sm.output.diagnostics)
for v in ("tensile_strength", "volume_reduction"):
    print(
        v,
        {k: float(diag[f"{v}_{k}"]) for k in ("loo_r2", "loo_rmse", "holdout_r2", "holdout_rmse")},
        str(diag[f"{v}_quality"].values),
    )
