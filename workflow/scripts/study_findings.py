"""Rule study_findings: the findings table, the study variables and the figures."""

import sys

log = open(snakemake.log[0], "w")  # noqa: F821
sys.stderr = sys.stdout = log

from calibration.studies.pipeline import study_findings  # noqa: E402

sm = snakemake  # noqa: F821
study_findings(list(sm.input.runs), sm.config, sm.output.findings, sm.output.table, list(sm.output.figures),
               dpi=sm.config["report"]["dpi"])  # fmt: skip
