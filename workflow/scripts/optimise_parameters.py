"""Rule optimise_parameters: NSGA-II on the surrogates of one material; the knee point."""

import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w")  # noqa: F821

from calibration.measured import load_set  # noqa: E402
from calibration.pipeline.io import read_pickle, write_netcdf  # noqa: E402
from calibration.pipeline.optimise_stage import calibrate, measured_curves  # noqa: E402
from calibration.pipeline.settings import material_seed, parameter_space, pressure_grid  # noqa: E402

sm = snakemake  # noqa: F821
o = sm.config["optimiser"]
grid = pressure_grid(sm.config)
measured = load_set(sm.params.measured_data)[sm.params.measured_name]
ident = dict(o["identifiability"])
ds = calibrate(
    read_pickle(sm.input.models),
    parameter_space(sm.params.material),
    measured_curves(measured, grid),
    pop_size=o["pop_size"],
    generations=o["generations"],
    seed=material_seed(sm.config, "optimiser", sm.wildcards.material),
    use_std=o["use_measured_std"],
    identifiability_settings=ident,
    grid=grid,
)
ds.attrs["material"] = sm.wildcards.material
write_netcdf(ds, sm.output.optimised)
print(ds[[k for k in ds.data_vars if k.startswith("chosen_")]])
