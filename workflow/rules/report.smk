rule plot_material:
    """Report figures of one material, drawn from the dataset alone."""
    input:
        dataset="results/dataset.nc",
    output:
        curves=report(
            "results/report/{material}/curves.png",
            caption="../report/curves.rst",
            category="Calibration",
            subcategory="{material}",
            labels={"material": "{material}", "figure": "measured vs simulated"},
        ),
        pareto=report(
            "results/report/{material}/pareto.png",
            caption="../report/pareto.rst",
            category="Calibration",
            subcategory="{material}",
            labels={"material": "{material}", "figure": "Pareto front"},
        ),
        surrogate_validation=report(
            "results/report/{material}/surrogate_validation.png",
            caption="../report/surrogate_validation.rst",
            category="Surrogates",
            subcategory="{material}",
            labels={"material": "{material}", "figure": "predicted vs simulated"},
        ),
        sensitivity=report(
            "results/report/{material}/sensitivity.png",
            caption="../report/sensitivity.rst",
            category="Surrogates",
            subcategory="{material}",
            labels={"material": "{material}", "figure": "parameter sensitivities"},
        ),
    log:
        "logs/report/{material}.log",
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/plot_material.py"


rule write_summary:
    """Short summary: chosen parameters, surrogate quality, misfits, failed runs, provenance."""
    input:
        dataset="results/dataset.nc",
    output:
        summary=report(
            "results/report/summary.md",
            caption="../report/summary.rst",
            category="Summary",
            labels={"file": "summary"},
        ),
    log:
        "logs/report/summary.log",
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/write_summary.py"
