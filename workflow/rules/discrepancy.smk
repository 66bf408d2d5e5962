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
        root=str(ROOT),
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
        baseline="results/discrepancy/{case}/baseline.json",
    log:
        "logs/discrepancy/{case}/baseline.log",
    params:
        step="baseline",
        root=str(ROOT),
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule disc_probe_run:
    """A reference (ref_sK) or probe (<effect>_sK) DEM run at theta0."""
    input:
        setup=DISC_SETUP,
        baseline="results/discrepancy/{case}/baseline.json",
    output:
        run="results/discrepancy/{case}/probe/{probe}.nc",
        status="results/discrepancy/{case}/probe/{probe}.json",
    log:
        "logs/discrepancy/{case}/probe/{probe}.log",
    params:
        step="probe",
        root=str(ROOT),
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
        analysis="results/discrepancy/{case}/analysis.json",
    log:
        "logs/discrepancy/{case}/analysis.log",
    params:
        step="analyse",
        root=str(ROOT),
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule disc_confirm_run:
    """A real DEM run of the final model (theta and the named effects) at a reference seed."""
    input:
        setup=DISC_SETUP,
        analysis="results/discrepancy/{case}/analysis.json",
    output:
        run="results/discrepancy/{case}/confirm/{confirm}.nc",
        status="results/discrepancy/{case}/confirm/{confirm}.json",
    log:
        "logs/discrepancy/{case}/confirm/{confirm}.log",
    params:
        step="confirm",
        root=str(ROOT),
    threads: 1
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule disc_verdict:
    """verdict.json (the analysis confirmed by the DEM runs) and the case's figures."""
    input:
        setup=DISC_SETUP,
        analysis="results/discrepancy/{case}/analysis.json",
        confirm=get_disc_confirm_runs,
        measured=get_disc_measured_files,
    output:
        verdict="results/discrepancy/{case}/verdict.json",
        figures=report(
            expand("results/report/discrepancy/{{case}}/{figure}.png", figure=DISC_FIGURES),
            caption="../report/discrepancy.rst",
            category="Discrepancy",
        ),
    log:
        "logs/discrepancy/{case}/verdict.log",
    params:
        step="verdict",
        root=str(ROOT),
    conda:
        "../envs/tabletdem.yaml"
    script:
        "../scripts/discrepancy_step.py"


rule discrepancy:
    """Target: every case's verdict."""
    input:
        expand("results/discrepancy/{case}/verdict.json", case=DISC_CASES),
