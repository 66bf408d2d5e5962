"""Rule run_dem: the press run of one design point (config from the template, the calibration
scale overrides and the point's parameter values)."""

import sys

log = open(snakemake.log[0], "w")  # noqa: F821
sys.stderr = sys.stdout = log

import xarray as xr  # noqa: E402

from calibration.pipeline.dem_stage import run_config, run_press  # noqa: E402
from calibration.pipeline.design_stage import point_values  # noqa: E402
from calibration.pipeline.settings import parameter_space  # noqa: E402

sm = snakemake  # noqa: F821
material = sm.params.material
space = parameter_space(material)
with xr.open_dataset(sm.input.design) as design:
    values = point_values(design.load(), sm.wildcards.point, space)
cfg = run_config(sm.input.template, material["overrides"], values, sm.config["seeds"]["dem"])
status = run_press(
    cfg,
    sm.output.run,
    sm.params.work,
    threads=sm.threads,
    keep_failed=sm.config["dem"]["keep_failed_runs"],
    log=log,
)
print(f"{sm.wildcards.material}/{sm.wildcards.point}: {values} -> {status}")
