"""Rule optimise_parameters: NSGA-II on the surrogates of one material; the knee point."""

import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w")  # noqa: F821

import xarray as xr  # noqa: E402

from calibration.measured import load_set  # noqa: E402
from calibration.pipeline.io import write_netcdf  # noqa: E402
from calibration.pipeline.optimise_stage import calibrate, measured_curves  # noqa: E402
from calibration.pipeline.settings import material_seed, parameter_space, pressure_grid  # noqa: E402
from calibration.pipeline.surrogate_stage import fit_surrogates  # noqa: E402

sm = snakemake  # noqa: F821
o = sm.config["optimiser"]
grid = pressure_grid(sm.config)
measured = load_set(sm.params.measured_data)[sm.params.measured_name]
ident = dict(o["identifiability"])
s = sm.config["surrogate"]
with xr.open_dataset(sm.input.responses) as responses, xr.open_dataset(sm.input.design) as design:
    models, _ = fit_surrogates(responses.load(), design.load(), noise=s["noise"], r2_min=s["r2_min"],
                               seed=material_seed(sm.config, "surrogate", sm.wildcards.material),
                               n_sensitivity=s["n_sensitivity"])  # the fit_surrogate rule's models
ds = calibrate(
    models,
    parameter_space(sm.params.material),
    measured_curves(measured, grid),
    pop_size=o["pop_size"],
    generations=o["generations"],
    seed=material_seed(sm.config, "optimiser", sm.wildcards.material),
    use_std=o["use_measured_std"],
    identifiability_settings=ident,
    grid=grid,
    replicates=int(measured.metadata["replicates"]),
)
ds.attrs["material"] = sm.wildcards.material
write_netcdf(ds, sm.output.optimised)
print(ds[[k for k in ds.data_vars if k.startswith("chosen_")]])
