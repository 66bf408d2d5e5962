"""Rule run_study_case: one study case at one seed, at the calibrated parameters."""

import sys

log = open(snakemake.log[0], "w")  # noqa: F821
sys.stderr = sys.stdout = log

from calibration.studies.pipeline import run_study_case  # noqa: E402

sm = snakemake  # noqa: F821
optimised = dict(zip(sm.params.materials, sm.input.optimised, strict=True))
run_study_case(sm.wildcards.study, sm.wildcards.case, int(sm.wildcards.seed), sm.input.template, optimised,
               sm.config, sm.output.run)  # fmt: skip
