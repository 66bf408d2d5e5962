# The source study's three studies at the calibrated parameters and its six findings (issue #7):
# one press run per case and seed (calibration/studies), then the findings table and figures.
# Cases, seeds and helpers: workflow/rules/studies_common.smk.


rule run_study_case:
    """One study case at one seed: the press run with the study records (F1-F4 inputs)."""
    input:
        optimised=expand("results/optimise/{material}.nc", material=MATERIALS),
        template=get_study_template,
    output:
        run="results/studies/{study}/{case}/seed{seed}.nc",
    log:
        "logs/studies/{study}/{case}/seed{seed}.log",
    benchmark:
        "results/benchmarks/studies/{study}/{case}/seed{seed}.tsv"
    params:
        materials=MATERIALS,
    threads: 1
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/run_study_case.py"


rule study_findings:
    """The six findings from every study run: table, study variables, figures."""
    input:
        runs=get_study_runs(),
    output:
        findings="results/studies/findings.nc",
        table=report(
            "results/report/studies/findings.md",
            caption="../report/findings.rst",
            category="Studies",
            labels={"file": "findings"},
        ),
        figures=report(
            expand("results/report/studies/{figure}.png", figure=STUDY_FIGURES),
            caption="../report/study_figures.rst",
            category="Studies",
        ),
    log:
        "logs/studies/findings.log",
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/study_findings.py"


rule studies:
    """Target: the studies and their findings only (snakemake studies)."""
    input:
        get_study_outputs(),
