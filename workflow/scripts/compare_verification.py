"""Rule compare_verification: the verification run vs the surrogate, the measurements and the
literature anchors."""

import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w")  # noqa: F821

import xarray as xr  # noqa: E402

from calibration.pipeline.io import write_netcdf  # noqa: E402
from calibration.pipeline.verify_stage import compare_verification, plausibility  # noqa: E402

sm = snakemake  # noqa: F821
with xr.open_dataset(sm.input.optimised) as optimised:
    ds = compare_verification(
        sm.input.run, optimised.load(), use_std=sm.config["optimiser"]["use_measured_std"]
    )
literature = sm.input.literature[0] if sm.input.literature else None
ds = xr.merge([ds, plausibility(sm.input.run, sm.wildcards.material, sm.input.metadata, literature)])
write_netcdf(ds, sm.output.comparison)
print(ds)
