# Config validation, wildcard constraints and the get_* helpers of every rule.
import functools
import math
import re
import types
from pathlib import Path

from snakemake.utils import min_version, validate

min_version("8.0")


# A --configfile is merged key by key into config/config.yaml (the configfile directive) unless
# --replace-workflow-config is given; merged, a tiny config would keep the default's materials
# and overrides. Refuse that: every config in config/ is complete on its own.
_merged = len(workflow.configfiles) > len(workflow.overwrite_configfiles or [])
if workflow.overwrite_configfiles and _merged and not workflow.config_settings.replace_workflow_config:
    raise WorkflowError(
        "--configfile needs --replace-workflow-config (or the config would be merged into "
        "config/config.yaml); see README.md, 'Calibration workflow'"
    )

validate(config, schema="../schemas/config.schema.yaml", set_default=True)

ROOT = Path(workflow.basedir)
MATERIALS = list(config["materials"])
N_TRAIN = config["design"]["n_train"]
N_TEST = config["design"]["n_test"]
POINTS = [f"train{i:03d}" for i in range(N_TRAIN)] + [f"test{i:03d}" for i in range(N_TEST)]
FIGURES = ["curves", "pareto", "surrogate_validation", "sensitivity"]


wildcard_constraints:
    material="|".join(re.escape(m) for m in MATERIALS),
    point=r"(train|test)\d{3}",


def project_path(path):
    """A config path relative to the project root (the Snakefile's folder), or absolute."""
    p = Path(path)
    return str(p if p.is_absolute() else ROOT / p)


def get_material(wildcards):
    return config["materials"][wildcards.material]


def get_template(wildcards):
    template = get_material(wildcards)["template"]
    return project_path(template or f"data/reference/templates/{wildcards.material}.yaml")


# Time limit of a press run (rules run_dem, run_verification; the SLURM job's --time): a fixed
# allowance for start-up (imports, Numba compilation on a cold cache, the packing) plus a safety
# factor on the engine's upper-bound cost estimate, which assumes a fixed rate per thread.
DEM_RUNTIME_START = 10  # [min]
DEM_RUNTIME_FACTOR = 3


@functools.cache
def press_wall_time(material):
    """Upper-bound wall time [s] of one press run of ``material`` on one thread (the runs of a
    material differ only by parameter values, which leave the step count unchanged)."""
    from calibration.pipeline.dem_stage import estimate_wall_time, run_config

    template = get_template(types.SimpleNamespace(material=material))
    cfg = run_config(template, config["materials"][material]["overrides"], {}, config["seeds"]["dem"])
    try:
        return estimate_wall_time(cfg, base_dir=Path(template).parent)
    except Exception as err:
        raise WorkflowError(f"material '{material}': no cost estimate of its press runs: {err}") from None


def get_dem_runtime(wildcards, threads):
    """The time limit [min] of one press run of ``wildcards.material`` on ``threads`` threads."""
    seconds = press_wall_time(wildcards.material) / max(int(threads), 1)
    return DEM_RUNTIME_START + math.ceil(DEM_RUNTIME_FACTOR * seconds / 60)


def get_measured_name(material):
    return config["materials"][material]["measured"] or material


def get_measured_files(wildcards):
    folder = Path(project_path(config["measured_data"])) / get_measured_name(wildcards.material)
    return [str(folder / f) for f in ("metadata.yaml", "tabletability.csv", "compressibility.csv")]


def get_literature(wildcards):
    """The measured set's literature anchors (``literature.yaml``), when it has them."""
    path = Path(project_path(config["measured_data"])) / "literature.yaml"
    return [str(path)] if path.is_file() else []


def get_runs(wildcards):
    return expand("results/dem/{material}/{point}.nc", material=wildcards.material, point=POINTS)


def get_final_outputs():
    """The final targets: the dataset, the figures of every material, the summary, the studies."""
    return (
        ["results/dataset.nc", "results/report/summary.md"]
        + expand("results/report/{material}/{figure}.png", material=MATERIALS, figure=FIGURES)
        + get_disc_outputs()
        + get_study_outputs()
    )


# --- discrepancy workflow (workflow/rules/discrepancy.smk) -------------------------------------
DISC = config["discrepancy"]
DISC_CASES = list(DISC["cases"]) if DISC["enabled"] else []
DISC_SETUP = project_path(DISC["setup"])
DISC_FIGURES = ["discrepancy_map", "residuals", "candidates", "measured_vs_simulated", "confirmation"]
if DISC_CASES:
    from calibration.discrepancy_runs import probe_names as _probe_names
    from calibration.pipeline.discrepancy_stage import confirm_names as _confirm_names
    from calibration.pipeline.discrepancy_stage import load_setup as _load_disc_setup

    _disc_setup, _ = _load_disc_setup(DISC_SETUP, ROOT)
    DISC_POINTS = [f"p{i:02d}" for i in range(_disc_setup.n_design)]
    DISC_PROBES = _probe_names(_disc_setup)
    DISC_CONFIRM = _confirm_names(_disc_setup)
else:
    DISC_POINTS, DISC_PROBES, DISC_CONFIRM = [], [], []


wildcard_constraints:
    dcase="|".join(re.escape(c) for c in DISC_CASES) or "NO_CASE",
    dpoint=r"p\d\d",
    probe=r"[a-z_]+(_L\d+)?_s\d+",
    confirm=r"s\d+",


def get_disc_design_runs(wildcards):
    return expand("results/discrepancy/design/{dpoint}.nc", dpoint=DISC_POINTS)


def get_disc_measured_files(wildcards):
    folder = Path(project_path(DISC["cases"][wildcards.dcase]["measured"]))
    return [str(folder / f) for f in ("metadata.yaml", "tabletability.csv", "punch_curves.csv")]


def get_disc_probe_runs(wildcards):
    return expand("results/discrepancy/{dcase}/probe/{probe}.nc", dcase=wildcards.dcase, probe=DISC_PROBES)


def get_disc_confirm_runs(wildcards):
    return expand("results/discrepancy/{dcase}/confirm/{confirm}.nc", dcase=wildcards.dcase, confirm=DISC_CONFIRM)


def get_disc_outputs():
    return expand("results/discrepancy/{dcase}/verdict.json", dcase=DISC_CASES) + expand(
        "results/report/discrepancy/{dcase}/{figure}.png", dcase=DISC_CASES, figure=DISC_FIGURES
    )


if DISC_CASES and _disc_setup.probe_at != "fit":
    raise WorkflowError(f"{DISC_SETUP}: the workflow runs the probes at each case's fit (probe_at: fit)")
