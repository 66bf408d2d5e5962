"""Rule gather_responses: the response curves of every run of one material on the grid."""

import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w")  # noqa: F821

import xarray as xr  # noqa: E402

from calibration.pipeline.io import write_netcdf  # noqa: E402
from calibration.pipeline.responses_stage import gather_responses  # noqa: E402
from calibration.pipeline.settings import point_names, pressure_grid  # noqa: E402

sm = snakemake  # noqa: F821
runs = dict(zip(point_names(sm.config), sm.input.runs, strict=True))
ds = gather_responses(runs, pressure_grid(sm.config), sm.wildcards.material)
with xr.open_dataset(sm.input.design) as design:
    ds = ds.assign_coords(role=design["role"].load())
write_netcdf(ds, sm.output.responses)
bad = [
    f"{p}: {s} {m}"
    for p, s, m, u in zip(
        ds.point.values, ds.run_status.values, ds.run_message.values, ds.usable.values, strict=True
    )
    if not u
]
print(f"{int(ds.usable.sum())} of {ds.sizes['point']} runs usable", *bad, sep="\n")
