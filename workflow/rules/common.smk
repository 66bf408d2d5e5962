# Config validation, wildcard constraints and the get_* helpers of every rule.
import re
from pathlib import Path

from snakemake.utils import min_version, validate

min_version("8.0")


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
    """Everything rule all asks for: the dataset, the figures of every material, the summary."""
    return (
        ["results/dataset.nc", "results/report/summary.md"]
        + expand("results/report/{material}/{figure}.png", material=MATERIALS, figure=FIGURES)
    )
