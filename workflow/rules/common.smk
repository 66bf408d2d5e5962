# Config validation, wildcard constraints and the get_* helpers of every rule.
import re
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


def get_measured_name(material):
    return config["materials"][material]["measured"] or material


def get_measured_files(wildcards):
    folder = Path(project_path(config["measured_data"])) / get_measured_name(wildcards.material)
    return [str(folder / f) for f in ("metadata.yaml", "tabletability.csv", "compressibility.csv")]


def get_runs(wildcards):
    return expand("results/dem/{material}/{point}.nc", material=wildcards.material, point=POINTS)


def get_final_outputs():
    """The final targets: the dataset, the figures of every material, the summary, the studies."""
    return (
        ["results/dataset.nc", "results/report/summary.md"]
        + expand("results/report/{material}/{figure}.png", material=MATERIALS, figure=FIGURES)
        + get_study_outputs()
    )
