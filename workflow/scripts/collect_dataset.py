"""Rule collect_dataset: results/dataset.nc from every stage of every material."""

import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w")  # noqa: F821

import xarray as xr  # noqa: E402

from calibration.pipeline.collect import collect_dataset  # noqa: E402
from calibration.pipeline.io import write_netcdf  # noqa: E402
from calibration.pipeline.settings import provenance  # noqa: E402

sm = snakemake  # noqa: F821
stages = ("design", "responses", "surrogate", "optimised", "verification")
parts = {}
for k, material in enumerate(sm.params.materials):
    parts[material] = []
    for stage in stages:
        with xr.open_dataset(sm.input[stage][k]) as ds:
            parts[material].append(ds.load())
studies = None
if sm.input.studies:  # the study variables and findings (workflow/rules/studies.smk)
    with xr.open_dataset(sm.input.studies[0]) as ds:
        studies = ds.load()
discrepancy = None
if sm.input.verdicts:  # the discrepancy verdicts (workflow/rules/discrepancy.smk)
    import json
    from pathlib import Path

    from calibration.pipeline.discrepancy_stage import verdict_dataset

    verdicts = {Path(p).parent.name: json.loads(Path(p).read_text()) for p in sm.input.verdicts}
    discrepancy = verdict_dataset(verdicts)
root = sm.params.root
dataset = collect_dataset(parts, sm.config, provenance(root), studies, discrepancy, root=root)
write_netcdf(dataset, sm.output.dataset)
print(dataset)
