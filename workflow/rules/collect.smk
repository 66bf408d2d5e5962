rule collect_dataset:
    """One CF dataset: design, every run's responses, surrogate diagnostics, Pareto front,
    chosen parameters, verification and provenance; the study variables and findings (studies.smk)."""
    input:
        design=expand("results/design/{material}.nc", material=MATERIALS),
        responses=expand("results/responses/{material}.nc", material=MATERIALS),
        surrogate=expand("results/surrogate/{material}.nc", material=MATERIALS),
        optimised=expand("results/optimise/{material}.nc", material=MATERIALS),
        verification=expand("results/verify/{material}.nc", material=MATERIALS),
        studies=get_study_findings(),
        verdicts=expand("results/discrepancy/{dcase}/verdict.json", dcase=DISC_CASES),
    output:
        dataset="results/dataset.nc",
    log:
        "logs/collect.log",
    params:
        materials=MATERIALS,
        root=str(ROOT),
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/collect_dataset.py"
