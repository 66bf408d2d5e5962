"""Rule plot_material: the report figures of one material from results/dataset.nc."""

import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w")  # noqa: F821

import xarray as xr  # noqa: E402

from calibration.pipeline.figures import FIGURES, material_figures  # noqa: E402

sm = snakemake  # noqa: F821
with xr.open_dataset(sm.input.dataset) as ds:
    material_figures(
        ds.load(), sm.wildcards.material, {f: sm.output[f] for f in FIGURES}, dpi=sm.config["report"]["dpi"]
    )
