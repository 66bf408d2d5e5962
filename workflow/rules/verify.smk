rule run_verification:
    """A real press run at the chosen parameters (same scale and seed as the design runs)."""
    input:
        optimised="results/optimise/{material}.nc",
        template=get_template,
    output:
        run="results/verify/{material}/run.nc",
    log:
        "logs/verify/{material}/run.log",
    params:
        material=get_material,
        work=lambda wildcards: f"results/verify/{wildcards.material}/run.work",
    threads: 1
    resources:
        runtime=get_dem_runtime,
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/run_verification.py"


rule compare_verification:
    """The verification run against the surrogate's prediction and the measurements, and against
    the real literature anchor points of its material (calibration.plausibility)."""
    input:
        run="results/verify/{material}/run.nc",
        optimised="results/optimise/{material}.nc",
        metadata=lambda wildcards: get_measured_files(wildcards)[0],
        literature=get_literature,
    output:
        comparison="results/verify/{material}.nc",
    log:
        "logs/verify/{material}/compare.log",
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/compare_verification.py"
