# Discrepancy workflow (issue #6): for each case (a measured data set), fit the base model (all
# candidate effects off), fingerprint every candidate effect with DEM probe runs at the fit,
# decide by a bootstrap-calibrated test which effect is missing (or none), and confirm the
# final model with real DEM runs. Steps: calibration/pipeline/discrepancy_stage.py.


rule disc_design_run:
    """One base-model DEM run of the discrepancy design (shared by every case)."""
    input:
        setup=DISC_SETUP,
    output:
        run="results/discrepancy/design/{dpoint}.nc",
        status="results/discrepancy/design/{dpoint}.json",
    log:
        "logs/discrepancy/design/{dpoint}.log",
    params:
        step="design",
        root=lambda wildcards: str(ROOT),
    threads: 1
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule disc_baseline:
    """theta0: the base model fitted to the case's measured data (Kriging of the design runs)."""
    input:
        setup=DISC_SETUP,
        design=get_disc_design_runs,
        measured=get_disc_measured_files,
    output:
        baseline="results/discrepancy/{dcase}/baseline.json",
    log:
        "logs/discrepancy/{dcase}/baseline.log",
    params:
        step="baseline",
        root=lambda wildcards: str(ROOT),
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule disc_probe_run:
    """A reference (ref_sK) or probe (<effect>_sK) DEM run at theta0."""
    input:
        setup=DISC_SETUP,
        baseline="results/discrepancy/{dcase}/baseline.json",
    output:
        run="results/discrepancy/{dcase}/probe/{probe}.nc",
        status="results/discrepancy/{dcase}/probe/{probe}.json",
    log:
        "logs/discrepancy/{dcase}/probe/{probe}.log",
    params:
        step="probe",
        root=lambda wildcards: str(ROOT),
    threads: 1
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule disc_analyse:
    """Discrepancy map, candidate scores, bootstrap null, naming, held-out gap (DEM model)."""
    input:
        setup=DISC_SETUP,
        design=get_disc_design_runs,
        measured=get_disc_measured_files,
        probes=get_disc_probe_runs,
    output:
        analysis="results/discrepancy/{dcase}/analysis.json",
    log:
        "logs/discrepancy/{dcase}/analysis.log",
    params:
        step="analyse",
        root=lambda wildcards: str(ROOT),
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule disc_confirm_run:
    """A real DEM run of the final model (theta and the named effects) at a reference seed."""
    input:
        setup=DISC_SETUP,
        analysis="results/discrepancy/{dcase}/analysis.json",
    output:
        run="results/discrepancy/{dcase}/confirm/{confirm}.nc",
        status="results/discrepancy/{dcase}/confirm/{confirm}.json",
    log:
        "logs/discrepancy/{dcase}/confirm/{confirm}.log",
    params:
        step="confirm",
        root=lambda wildcards: str(ROOT),
    threads: 1
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule disc_verdict:
    """verdict.json (the analysis confirmed by the DEM runs) and the case's figures."""
    input:
        setup=DISC_SETUP,
        analysis="results/discrepancy/{dcase}/analysis.json",
        confirm=get_disc_confirm_runs,
        measured=get_disc_measured_files,
    output:
        verdict="results/discrepancy/{dcase}/verdict.json",
        figures=report(
            expand("results/report/discrepancy/{{dcase}}/{figure}.png", figure=DISC_FIGURES),
            caption="../report/discrepancy.rst",
            category="Discrepancy",
        ),
    log:
        "logs/discrepancy/{dcase}/verdict.log",
    params:
        step="verdict",
        root=lambda wildcards: str(ROOT),
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule discrepancy:
    """Target: every case's verdict."""
    input:
        expand("results/discrepancy/{dcase}/verdict.json", dcase=DISC_CASES),
