"""Rules disc_*: one step of the discrepancy workflow (calibration/pipeline/discrepancy_stage.py)."""

import sys
from pathlib import Path

log = open(snakemake.log[0], "w")  # noqa: F821
sys.stderr = sys.stdout = log

from calibration.pipeline import discrepancy_stage as stage  # noqa: E402

sm = snakemake  # noqa: F821
root = Path(sm.params.root)
setup, analysis = stage.load_setup(sm.input.setup, root)
design = Path("results/discrepancy")  # design_point writes design/pNN.nc below it
step = sm.params.step
if step == "design":
    print(stage.design_point(setup, design, int(sm.wildcards.dpoint[1:]), log=log))
    sys.exit(0)
case = Path(f"results/discrepancy/{sm.wildcards.dcase}")
measured = Path(sm.input.measured[0]).parent if hasattr(sm.input, "measured") else None
if step == "baseline":
    print(stage.baseline(setup, design, measured, analysis, case))
elif step == "probe":
    print(stage.probe_point(setup, case, sm.wildcards.probe, log=log))
elif step == "analyse":
    v = stage.analyse(setup, design, measured, analysis, case)
    print(v["decision"], v["effect"], v.get("reason"))
elif step == "confirm":
    print(stage.confirm_point(setup, case, sm.wildcards.confirm, log=log))
elif step == "verdict":
    from calibration.discrepancy_report import write_figures

    v = stage.verdict(setup, measured, analysis, case)
    write_figures(v, Path(sm.output.figures[0]).parent)
    print(v["decision"], v["effect"], v["confirmation"])
else:
    raise ValueError(f"unknown discrepancy step {step!r}")
