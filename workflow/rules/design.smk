rule sample_design:
    """Optimal Latin hypercube of the training and held-out points of one material."""
    output:
        design="results/design/{material}.nc",
    log:
        "logs/design/{material}.log",
    params:
        material=get_material,
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/sample_design.py"
