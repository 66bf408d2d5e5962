rule fit_surrogate:
    """Kriging of both response curves, validated by leave-one-out and on the held-out points."""
    input:
        design="results/design/{material}.nc",
        responses="results/responses/{material}.nc",
    output:
        diagnostics="results/surrogate/{material}.nc",
    log:
        "logs/surrogate/{material}.log",
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/fit_surrogate.py"
