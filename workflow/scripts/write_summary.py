"""Rule write_summary: the Markdown summary of the calibration from results/dataset.nc."""

import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w")  # noqa: F821

import xarray as xr  # noqa: E402

from calibration.pipeline.figures import summary_text  # noqa: E402
from calibration.pipeline.io import write_text  # noqa: E402

sm = snakemake  # noqa: F821
with xr.open_dataset(sm.input.dataset) as ds:
    text = summary_text(ds.load())
write_text(text, sm.output.summary)
print(text)
