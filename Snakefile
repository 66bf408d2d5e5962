# TabletDEM calibration workflow: table of contents (see README.md, "Calibration workflow").
#   snakemake --cores 2                                   # default config: config/config.yaml
#   snakemake --cores 2 --configfile config/tiny.yaml     # a few minutes, end to end
#   snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml
#   snakemake --report results/report.html                # after a run


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/design.smk"
include: "workflow/rules/dem.smk"
include: "workflow/rules/surrogate.smk"
include: "workflow/rules/optimise.smk"
include: "workflow/rules/verify.smk"
include: "workflow/rules/studies_common.smk"
include: "workflow/rules/studies.smk"
include: "workflow/rules/collect.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/discrepancy.smk"


# Short bookkeeping steps run where snakemake runs, never as cluster jobs (on SLURM every job
# waits for a queue slot, a workflow start-up in the job and the executor's next status check).
localrules:
    sample_design,
    gather_responses,
    compare_verification,
    collect_dataset,
    plot_material,
    write_summary,
    study_findings,


rule all:
    input:
        get_final_outputs(),
    default_target: True
