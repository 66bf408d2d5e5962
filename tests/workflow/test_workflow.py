"""The Snakemake workflow: lint, dry runs of the default and paper configs (the expected jobs),
config validation, the SLURM profile, and the tiny config end to end (results/dataset.nc:
variables, units, dimensions; a second invocation has nothing to do; a lost run file is the
only DEM job a rerun does; the Snakemake report).

The tiny run is made in two invocations in one folder: the calibration DAG alone (tiny.yaml
with the studies off; its dataset is the local reference of tests/workflow/test_slurm.py, kept
under $TABLETDEM_LOCAL_REFERENCE when that is set), then tiny.yaml itself, which adds the studies
and must redo no calibration job."""

from __future__ import annotations

import collections
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
SNAKEMAKE = shutil.which("snakemake", path=str(Path(sys.executable).parent)) or shutil.which("snakemake")
pytestmark = pytest.mark.skipif(
    SNAKEMAKE is None, reason="snakemake is not installed (pip install -e '.[calibration]')"
)


def snakemake(*args, cwd=ROOT, timeout=600, check=True) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run(
        [SNAKEMAKE, "-s", str(ROOT / "Snakefile"), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if check and proc.returncode != 0:
        raise AssertionError(
            f"snakemake {' '.join(args)} exited {proc.returncode}:\n{proc.stdout[-4000:]}\n"
            f"{proc.stderr[-4000:]}"
        )
    return proc


def write_calibration_config(folder: Path) -> str:
    """tiny.yaml with the studies off (the calibration DAG alone) as ``folder/tiny_calibration.yaml``."""
    cfg = yaml.safe_load((ROOT / "config" / "tiny.yaml").read_text())
    cfg["studies"] = {**cfg.get("studies", {}), "enabled": False}
    path = Path(folder) / "tiny_calibration.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return str(path)


def keep_local_reference(work: Path, keep: Path) -> None:
    """The dataset and the DEM run files of a finished local run, copied into ``keep`` (same
    layout, each file under a temporary name first)."""
    for src in [work / "results" / "dataset.nc", *sorted((work / "results" / "dem").glob("*/*.nc"))]:
        dst = keep / src.relative_to(work)
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst.with_suffix(".part"))
        dst.with_suffix(".part").replace(dst)


def job_counts(text: str) -> dict:
    """``{rule: count}`` of the first 'Job stats' table of a snakemake output."""
    block = text.split("Job stats:", 1)[1].split("total", 1)[0]
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)\s*$", block, re.M)}


def config_of(name: str) -> dict:
    return yaml.safe_load((ROOT / "config" / name).read_text())


def expected_jobs(cfg: dict) -> dict:
    m = len(cfg["materials"])
    n = cfg["design"]["n_train"] + cfg["design"]["n_test"]
    studies = _validate(dict(cfg))["studies"]
    cases = 1 + len(studies["particles"]["order"]) + len(studies["clusters"]["shapes"])
    study_jobs = (
        {"run_study_case": cases * len(studies["seeds"]), "study_findings": 1} if studies["enabled"] else {}
    )
    disc = _validate(dict(cfg)).get("discrepancy") or {}
    disc_jobs = {}
    if disc.get("enabled") and disc.get("cases"):
        k = len(disc["cases"])
        model = yaml.safe_load((ROOT / disc["setup"]).read_text())["model"]
        refs = model.get("reference_seeds", 3)
        per_mean = model.get("probe_seeds") or refs
        effects = model.get("effects", ["wall_friction", "rolling_resistance", "adhesion", "plasticity",
                                        "bond_strength_scatter"])  # fmt: skip
        # adhesion (it needs plasticity) has probe runs only beside plasticity's; the strength
        # scatter gets every seed
        levels = {e: len(v) if isinstance(v, list) else 1 for e, v in (model.get("probe") or {}).items()}
        probes = refs + sum((refs if e == "bond_strength_scatter" else per_mean) * levels.get(e, 1)
                            for e in effects if e != "adhesion" or "plasticity" in effects)  # fmt: skip
        disc_jobs = {"disc_design_run": model.get("n_design", 8), "disc_baseline": k,
                     "disc_probe_run": k * probes, "disc_analyse": k, "disc_confirm_run": k * refs,
                     "disc_verdict": k}  # fmt: skip
    return study_jobs | disc_jobs | {
        "sample_design": m,
        "run_dem": m * n,
        "gather_responses": m,
        "fit_surrogate": m,
        "optimise_parameters": m,
        "run_verification": m,
        "compare_verification": m,
        "collect_dataset": 1,
        "plot_material": m,
        "write_summary": 1,
        "all": 1,
    }


def test_lint_passes():
    proc = snakemake("--lint", check=False)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]


@pytest.mark.parametrize("name", ["config.yaml", "paper.yaml", "tiny.yaml"])
def test_dry_run_lists_the_expected_jobs(name, tmp_path):
    proc = snakemake(
        "-n",
        "--configfile",
        str(ROOT / "config" / name),
        "--replace-workflow-config",
        "--directory",
        str(tmp_path),
    )
    assert job_counts(proc.stdout + proc.stderr) == expected_jobs(config_of(name))


def test_dry_run_lists_the_runs_of_every_probe_level(tmp_path):
    """A setup with two probe levels of rolling resistance adds its ``_L2_sK`` runs (the probe
    wildcard takes them)."""
    setup = yaml.safe_load((ROOT / "config/discrepancy/tiny.yaml").read_text())
    setup["model"]["probe"] = {**(setup["model"].get("probe") or {}), "rolling_resistance": [0.2, 0.5]}
    (tmp_path / "setup.yaml").write_text(yaml.safe_dump(setup))
    cfg = config_of("config.yaml")
    cfg["discrepancy"]["setup"] = str(tmp_path / "setup.yaml")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(cfg))
    work = tmp_path / "work"
    proc = snakemake("-n", "--configfile", str(tmp_path / "config.yaml"), "--replace-workflow-config",
                     "--directory", str(work))  # fmt: skip
    counts = job_counts(proc.stdout + proc.stderr)
    assert counts == expected_jobs(cfg)
    assert counts["disc_probe_run"] == expected_jobs(config_of("config.yaml"))["disc_probe_run"] + 3
    assert "rolling_resistance_L2_s3.nc" in proc.stdout + proc.stderr


def test_a_merged_configfile_is_refused():
    proc = snakemake("-n", "--configfile", str(ROOT / "config" / "tiny.yaml"), check=False)
    assert proc.returncode != 0 and "--replace-workflow-config" in proc.stdout + proc.stderr


def _validate(cfg: dict) -> dict:
    from snakemake.utils import validate

    validate(cfg, str(ROOT / "workflow" / "schemas" / "config.schema.yaml"), set_default=True)
    return cfg


def test_schema_documents_every_key_and_fills_defaults():
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())

    def walk(node, path):
        for key, sub in node.get("properties", {}).items():
            assert "description" in sub and "default" in sub, f"{path}.{key}"
            walk(sub, f"{path}.{key}")
        if isinstance(node.get("additionalProperties"), dict):
            walk(node["additionalProperties"], f"{path}.*")
        if isinstance(node.get("items"), dict):
            walk(node["items"], f"{path}[]")

    walk(schema, "config")
    cfg = _validate(
        {
            "materials": {
                "pgs": {
                    "parameters": [
                        {
                            "name": "shear_modulus",
                            "low": 1e6,
                            "high": 1e8,
                            "units": "Pa",
                            "target": "species.pgs.shear_modulus",
                        }
                    ]
                }
            }
        }
    )
    assert cfg["design"] == {"n_train": 12, "n_test": 4, "criterion": "maximin"}
    assert cfg["materials"]["pgs"]["parameters"][0]["scale"] == "linear"
    assert cfg["optimiser"]["identifiability"]["rel_tol"] == 0.1


@pytest.mark.parametrize(
    "edit",
    [
        lambda c: c.update(unknown_key=1),
        lambda c: c["design"].update(n_train=2),
        lambda c: c["materials"]["pgs"]["parameters"][0].update(scale="logarithmic"),
        lambda c: c["materials"]["pgs"]["parameters"][0].pop("target"),
    ],
)
def test_schema_rejects_bad_configs(edit):
    from snakemake.exceptions import WorkflowError

    cfg = config_of("tiny.yaml")
    edit(cfg)
    with pytest.raises(WorkflowError):
        _validate(cfg)


def test_configs_build_their_parameter_spaces():
    from calibration.pipeline.settings import parameter_space, pressure_grid

    for name in ("config.yaml", "tiny.yaml", "paper.yaml"):
        cfg = _validate(config_of(name))
        pressure_grid(cfg)
        for material in cfg["materials"].values():
            space = parameter_space(material)
            assert space.dim == len(material["parameters"])


def test_slurm_profile_names_real_options_and_rules():
    profile = yaml.safe_load((ROOT / "workflow" / "profiles" / "slurm" / "config.yaml").read_text())
    assert profile["executor"] == "slurm"
    rules = set(
        re.findall(
            r"^rule (\w+):", "".join(p.read_text() for p in (ROOT / "workflow" / "rules").glob("*.smk")), re.M
        )
    )
    for key in ("set-resources", "set-threads"):
        assert set(profile[key]) <= rules, key
    # the DEM jobs' time limit is the rules' own (get_dem_runtime, from the cost estimate)
    assert {"mem_mb", "cpus_per_task"} <= set(profile["set-resources"]["run_dem"])
    assert "runtime" not in profile["set-resources"]["run_dem"]
    assert {"slurm_partition", "runtime", "mem_mb"} <= set(profile["default-resources"])
    help_text = snakemake("--help").stdout
    plugin_keys = {"slurm-init-seconds-before-status-checks"}  # options of the slurm executor plugin
    for key in set(profile) - plugin_keys:
        assert f"--{key}" in help_text, key


# ----------------------------------------------------------------------------- end to end
@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    work = tmp_path_factory.mktemp("tiny_workflow")
    where = ("--replace-workflow-config", "--directory", str(work))
    calibration = write_calibration_config(tmp_path_factory.mktemp("config"))
    first = snakemake("--cores", "2", "--configfile", calibration, *where, timeout=900)
    if os.environ.get("TABLETDEM_LOCAL_REFERENCE"):
        keep_local_reference(work, Path(os.environ["TABLETDEM_LOCAL_REFERENCE"]))
    args = ("--configfile", str(ROOT / "config" / "tiny.yaml"), *where)
    proc = snakemake("--cores", "2", *args, timeout=900)
    return work, args, proc, first


@pytest.mark.workflow
def test_adding_the_studies_redoes_no_calibration_job(tiny_run):
    _, _, proc, first = tiny_run
    design = config_of("tiny.yaml")["design"]
    n_points = design["n_train"] + design["n_test"]
    before, after = job_counts(first.stdout + first.stderr), job_counts(proc.stdout + proc.stderr)
    assert "run_study_case" not in before and before["run_dem"] == n_points, before
    assert after["run_study_case"] == 9 and after["collect_dataset"] == 1, after
    calibration = {"sample_design", "run_dem", "gather_responses", "fit_surrogate", "optimise_parameters",
                   "run_verification", "compare_verification"}  # fmt: skip
    assert not calibration & set(after), after


@pytest.mark.workflow
def test_tiny_config_end_to_end_dataset(tiny_run):
    import xarray as xr

    work, *_ = tiny_run
    cfg = _validate(config_of("tiny.yaml"))
    n_points = cfg["design"]["n_train"] + cfg["design"]["n_test"]
    with xr.open_dataset(work / "results" / "dataset.nc") as ds:
        assert ds.attrs["Conventions"] == "CF-1.8"
        for key in (
            "source",
            "git_revision",
            "package_version",
            "config_sha256",
            "seed_design",
            "seed_dem",
            "seed_surrogate",
            "seed_optimiser",
            "compromise_rule",
        ):
            assert key in ds.attrs, key
        assert ds.sizes["material"] == 1 and ds.sizes["point"] == n_points
        assert ds.sizes["parameter"] == 2 and ds.sizes["pressure"] == len(cfg["pressure_grid"])
        expect = {  # variable: (dims, units)
            "design_unit": (("material", "point", "parameter"), "1"),
            "design_shear_modulus": (("material", "point"), "Pa"),
            "design_pull_off_force": (("material", "point"), "N"),
            "tensile_strength": (("material", "point", "pressure"), "Pa"),
            "volume_reduction": (("material", "point", "pressure"), "1"),
            "tablet_tensile_strength": (("material", "point", "tablet"), "Pa"),
            "tensile_strength_validation_prediction": (("material", "point", "pressure"), "Pa"),
            "tensile_strength_loo_r2": (("material",), "1"),
            "volume_reduction_loo_rmse": (("material",), "1"),
            "tensile_strength_holdout_rmse": (("material",), "Pa"),
            "volume_reduction_first_order_sensitivity": (("material", "parameter"), "1"),
            "pareto_unit": (("material", "pareto", "parameter"), "1"),
            "tabletability_misfit": (("material", "pareto"), "1"),
            "compressibility_misfit": (("material", "pareto"), "1"),
            "chosen_shear_modulus": (("material",), "Pa"),
            "chosen_pull_off_force": (("material",), "N"),
            "tensile_strength_predicted": (("material", "pressure"), "Pa"),
            "measured_tensile_strength": (("material", "pressure"), "Pa"),
            "verification_tensile_strength": (("material", "pressure"), "Pa"),
            "verification_volume_reduction": (("material", "pressure"), "1"),
            "verification_tabletability_misfit": (("material",), "1"),
        }
        for name, (dims, units) in expect.items():
            assert ds[name].dims == dims, name
            assert ds[name].attrs["units"] == units, name
        assert ds["pressure"].attrs["units"] == "Pa"
        # same config and seeds give the same dataset: no wall-clock figures in it
        assert not [n for n in ds.variables if "wall_time" in str(n)], list(ds.variables)
        for name, var in ds.variables.items():
            if var.dtype.kind in "fiu":
                assert "units" in var.attrs and "long_name" in var.attrs, name
        lo, hi = ds["bounds_shear_modulus"].values[0]
        assert lo <= float(ds["chosen_shear_modulus"][0]) <= hi
        assert int(ds["usable"].sum()) >= 3
        assert set(ds["role"].values) == {"train", "test"}
        # the literature check of the verification run: PGS has two REAL anchors (bulk and
        # tapped density); the bulk density is simulated, the tapped density is not
        assert ds["plaus_quantity"].dims == ("material", "anchor") and ds.sizes["anchor"] == 2
        verdicts = dict(zip(ds["plaus_quantity"].values[0], ds["plaus_verdict"].values[0], strict=True))
        assert verdicts["tapped_density"] == "not simulated"
        assert verdicts["bulk_density"] in {"consistent", "low", "high"}
        assert float(ds["plaus_modulus_factor"][0]) > 1  # the reference set runs at G / 100
    for figure in ("curves", "pareto", "surrogate_validation", "sensitivity"):
        assert (work / "results" / "report" / "pgs" / f"{figure}.png").stat().st_size > 1000
    summary = (work / "results" / "report" / "summary.md").read_text()
    assert "## pgs" in summary and "Plausibility against REAL literature figures" in summary


@pytest.mark.workflow
def test_tiny_config_end_to_end_studies(tiny_run):
    """The studies (issue #7) ran at the tiny scale: their variables and the findings table are
    in the dataset, the table and the figures in the report."""
    import xarray as xr

    work, *_ = tiny_run
    with xr.open_dataset(work / "results" / "dataset.nc") as ds:
        failed = json.loads(ds.attrs["study_failed_runs"])  # a stopped run is reported, not fatal
        assert ds.sizes["study_run"] + len(failed) == 9 and len(failed) <= 1, failed
        assert set(ds["study_name"].values) == {"mixture", "particles", "clusters"}
        assert ds["study_hardness"].attrs["units"] == "N"
        assert ds["study_compaction_coordination_number"].dims == ("study_run", "study_record")
        findings = set(ds["finding_finding"].values)
        assert {"F1", "F2", "F3", "F4", "F5", "F6"} <= findings, findings
        assert set(ds["finding_agrees"].values) <= {"yes", "no", "inconclusive"}
        # the characteristic points (Table 2 of the source study): compaction densifies the bed
        assert ds["study_point_solid_fraction"].dims == ("study_run", "study_point")
        assert list(ds["study_point"].values) == ["start", "rearranged", "broken", "peak"]
        mix = (ds["study_name"] == "mixture").values
        phi = ds["study_point_solid_fraction"].values[mix]
        ok = np.isfinite(phi[:, 0]) & np.isfinite(phi[:, 3])
        assert ok.any() and np.all(phi[ok, 3] > phi[ok, 0])
    table = (work / "results" / "report" / "studies" / "findings.md").read_text()
    assert table.count("| F") >= 6
    assert "## Mixture micromechanics at the characteristic points" in table
    assert "## Findings" in (work / "results" / "report" / "summary.md").read_text()
    figures = ("micromechanics", "hardness", "crack_paths", "enlarged_view", "particles_micromechanics")
    for figure in figures:
        assert (work / "results" / "report" / "studies" / f"{figure}.png").stat().st_size > 1000
    # the mid-plane sections of a mixture run: at compaction records, the last one at its end
    with xr.open_dataset(work / "results" / "studies" / "mixture" / "mixture" / "seed1.nc") as run:
        if run.attrs["status"] == "ok":
            rec = run["section_record"].values
            assert 2 <= rec.size <= 24 and np.all(np.diff(rec) > 0)
            np.testing.assert_array_equal(run["stage"].values[rec], 1)  # compaction
            np.testing.assert_allclose(run["section_time"].values, run["time"].values[rec])
            assert rec[-1] == np.flatnonzero(run["stage"].values == 1)[-1]
            assert int(run["section_particles"].sum()) == run.sizes["section_particle"]
            # the density maps keep the solid volume: every particle stays inside the die grid
            # while the bed is squeezed (voxel error and contact overlaps: ~1 % measured)
            ring, layer = run["section_ring_edge"].values, run["section_layer_edge"].values
            cell = np.pi * np.diff(ring**2)[:, None] * np.diff(layer)[None, :]
            solid = (run["section_density_map"].values * cell).sum(axis=(1, 2))
            np.testing.assert_allclose(solid, solid[0], rtol=0.03)


@pytest.mark.workflow
def test_tiny_config_second_invocation_has_nothing_to_do(tiny_run):
    work, args, *_ = tiny_run
    proc = snakemake("-n", *args)
    assert "Nothing to be done" in proc.stdout + proc.stderr


@pytest.mark.workflow
def test_tiny_config_rerun_redoes_only_the_missing_run(tiny_run, tmp_path):
    """As after an interruption: the dataset, the responses and one run file are missing. The
    dry run plans that one DEM job (and what depends on it), no other DEM job, no design."""
    work, args, *_ = tiny_run
    lost = [work / "results" / p for p in ("dataset.nc", "responses/pgs.nc", "dem/pgs/train001.nc")]
    for k, path in enumerate(lost):
        path.rename(tmp_path / str(k))
    try:
        counts = job_counts((p := snakemake("-n", *args)).stdout + p.stderr)
    finally:
        for k, path in enumerate(lost):
            (tmp_path / str(k)).rename(path)
    assert counts.get("run_dem") == 1 and "sample_design" not in counts
    assert counts.get("gather_responses") == 1 and counts.get("collect_dataset") == 1


@pytest.mark.workflow
def test_tiny_config_report(tiny_run):
    work, args, *_ = tiny_run
    snakemake("--report", str(work / "report.html"), *args)
    assert (work / "report.html").stat().st_size > 10_000


def test_workflow_scripts_are_thin():
    lengths = collections.Counter(
        {p.name: len(p.read_text().splitlines()) for p in (ROOT / "workflow" / "scripts").glob("*.py")}
    )
    assert lengths and max(lengths.values()) <= 45, lengths
