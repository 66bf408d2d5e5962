rule run_dem:
    """One press run (tabletdem press) per design point and material. The run's work folder
    (checkpoints, resume) is results/dem/{material}/{point}.work; the run file appears only when
    the run is over."""
    input:
        design="results/design/{material}.nc",
        template=get_template,
    output:
        run="results/dem/{material}/{point}.nc",
    log:
        "logs/dem/{material}/{point}.log",
    params:
        material=get_material,
        work=lambda wildcards: f"results/dem/{wildcards.material}/{wildcards.point}.work",
    threads: 1
    resources:
        runtime=get_dem_runtime,
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/run_dem.py"


rule gather_responses:
    """Tabletability and compressibility of every run of a material on the pressure grid."""
    input:
        design="results/design/{material}.nc",
        runs=get_runs,
    output:
        responses="results/responses/{material}.nc",
    log:
        "logs/responses/{material}.log",
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/gather_responses.py"
