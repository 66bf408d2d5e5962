"""Rule run_verification: the press run at the chosen (knee) parameters of one material."""

import sys

log = open(snakemake.log[0], "w")  # noqa: F821
sys.stderr = sys.stdout = log

import xarray as xr  # noqa: E402

from calibration.pipeline.dem_stage import run_config, run_press  # noqa: E402
from calibration.pipeline.settings import parameter_space  # noqa: E402
from calibration.pipeline.verify_stage import chosen_values  # noqa: E402

sm = snakemake  # noqa: F821
material = sm.params.material
with xr.open_dataset(sm.input.optimised) as optimised:
    values = chosen_values(optimised.load(), parameter_space(material))
cfg = run_config(sm.input.template, material["overrides"], values, sm.config["seeds"]["dem"])
status = run_press(cfg, sm.output.run, sm.params.work, threads=sm.threads, keep_failed=True, log=log)
print(f"{sm.wildcards.material} verification: {values} -> {status}")
