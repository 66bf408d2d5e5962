rule optimise_parameters:
    """NSGA-II on the surrogates (tabletability and compressibility misfits); knee point.
    The Kriging models are refitted here from the design and responses with the same seed
    (deterministic), so no model object is ever stored as a pickle."""
    input:
        design="results/design/{material}.nc",
        responses="results/responses/{material}.nc",
        diagnostics="results/surrogate/{material}.nc",
        measured=get_measured_files,
    output:
        optimised="results/optimise/{material}.nc",
    log:
        "logs/optimise/{material}.log",
    params:
        material=get_material,
        measured_data=lambda wildcards: project_path(config["measured_data"]),
        measured_name=lambda wildcards: get_measured_name(wildcards.material),
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/optimise_parameters.py"
