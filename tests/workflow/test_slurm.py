"""The tiny calibration workflow on a real (single-node) SLURM cluster, through
``snakemake --executor slurm`` and the project's profile (workflow/profiles/slurm).

Deselected by default (marker ``slurm``); run with ``pytest -m slurm``. It needs root, the
``slurm`` extra (snakemake-executor-plugin-slurm) and SLURM from workflow/cluster/slurm_local.sh:
a cluster that is up is used as it is, otherwise the test starts one and stops it afterwards.

One workflow run on SLURM, in two invocations:
1. a file in the way of one DEM run's work folder (as a broken file system would leave it)
   fails that job; the pipeline fails, and snakemake's output names the job's reason;
2. with the file gone, the rerun does that DEM job and the rest of the pipeline, and none of the
   finished DEM jobs again.
Then: every DEM run was its own SLURM job (the job ids the run files record, and sacct), and
results/dataset.nc equals that of a local run of the same config (--cores 2).

The config is tiny.yaml without its studies (the calibration DAG only: the studies' jobs are the
same rules on either executor, and tests/workflow/test_workflow.py runs them).
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import types
from pathlib import Path

import pytest
from test_workflow import (
    ROOT,
    SNAKEMAKE,
    _validate,
    config_of,
    job_counts,
    snakemake,
    write_calibration_config,
)

from calibration.pipeline.dem_stage import estimate_wall_time, run_config

SCRIPT = ROOT / "workflow" / "cluster" / "slurm_local.sh"
TEMPLATE = ROOT / "data" / "reference" / "templates" / "pgs.yaml"
BLOCKED = "train002"  # the design point whose first DEM job fails


def _plugin_installed() -> bool:
    try:
        import snakemake_executor_plugin_slurm  # noqa: F401
    except ImportError:
        return False
    return True


pytestmark = [
    pytest.mark.slurm,
    pytest.mark.skipif(
        SNAKEMAKE is None or not _plugin_installed(),
        reason="needs the 'slurm' extra: pip install -e '.[slurm]'",
    ),
]

# The profile, made to fit a 2-CPU node and to poll often: one thread and one CPU per DEM job,
# small memory, no retry (the failure must show at once), short file-system latency. All DEM
# jobs are queued at once (the profile's `jobs`), so SLURM starts the next when one ends,
# whenever the plugin's next status check comes (its interval grows while nothing ends).
SLURM_ARGS = (
    "--profile", str(ROOT / "workflow" / "profiles" / "slurm"),
    "--retries", "0",
    "--latency-wait", "5",
    "--slurm-init-seconds-before-status-checks", "2",
    "--set-threads", "run_dem=1", "run_verification=1",
    "--set-resources", "run_dem:cpus_per_task=1", "run_verification:cpus_per_task=1",
    "run_dem:mem_mb=1000", "run_verification:mem_mb=1000",
    "--default-resources", "slurm_partition=debug", "runtime=15", "mem_mb=1000", "cpus_per_task=1",
    "--show-failed-logs",
)  # fmt: skip
TIMEOUT = 600  # [s] one snakemake invocation on SLURM


def tiny_run_config() -> dict:
    cfg = _validate(config_of("tiny.yaml"))  # with the defaults filled in
    return run_config(TEMPLATE, cfg["materials"]["pgs"]["overrides"], {}, cfg["seeds"]["dem"])


def cluster_up() -> bool:
    proc = subprocess.run(["sinfo", "-h", "-o", "%t"], capture_output=True, text=True, timeout=30)
    return proc.returncode == 0 and "idle" in proc.stdout.split()


@pytest.fixture(scope="module")
def cluster():
    """The local cluster: the running one, or one started here (and stopped afterwards)."""
    if shutil.which("sinfo") and cluster_up():
        yield
        return
    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        pytest.fail(f"no SLURM cluster up, and starting one needs root on Debian: {SCRIPT} all")
    subprocess.run(["bash", str(SCRIPT), "install"], check=True, timeout=900)
    try:
        subprocess.run(["bash", str(SCRIPT), "start"], check=True, timeout=300)
        yield
    finally:
        subprocess.run(["bash", str(SCRIPT), "stop"], check=True, timeout=300)


@pytest.fixture(scope="module")
def calibration_config(tmp_path_factory) -> str:
    return write_calibration_config(tmp_path_factory.mktemp("config"))


def snakemake_slurm(work: Path, configfile: str) -> subprocess.CompletedProcess:
    """The tiny config on SLURM in ``work``, bounded: SIGINT first (the plugin can ignore
    SIGTERM while it waits for jobs it lost track of), then KILL."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    bound = ["timeout", "-s", "INT", "-k", "30", str(TIMEOUT)]
    args = ["--configfile", configfile, "--replace-workflow-config", "--directory", str(work)]
    cmd = [*bound, SNAKEMAKE, "-s", str(ROOT / "Snakefile"), *SLURM_ARGS, *args]
    proc = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=TIMEOUT + 60)
    assert proc.returncode != 124, f"snakemake on SLURM timed out after {TIMEOUT} s:\n{proc.stderr[-4000:]}"
    return proc


def run_attrs(path: Path) -> dict:
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        return {k: nc.getncattr(k) for k in ("workflow_slurm_job_id", "workflow_host", "workflow_status")}


def sacct_jobs(job_ids) -> dict:
    """``{job id: (state, time limit)}`` from SLURM's accounting."""
    cmd = ["sacct", "-X", "-n", "-P", "-o", "JobIDRaw,State,Timelimit", "-j", ",".join(job_ids)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=True)
    return {job: (state, limit) for job, state, limit in (line.split("|") for line in proc.stdout.split())}


@pytest.fixture(scope="module")
def local_run(calibration_config, tmp_path_factory):
    """A local run of the same config (--cores 2): the one the default suite made and kept under
    $TABLETDEM_LOCAL_REFERENCE (.ci/run sets it; tests/workflow/test_workflow.py), else one made here."""
    keep = os.environ.get("TABLETDEM_LOCAL_REFERENCE")
    if keep and (Path(keep) / "results" / "dataset.nc").is_file():
        return Path(keep)
    work = tmp_path_factory.mktemp("tiny_local")
    snakemake("--cores", "2", "--configfile", calibration_config, "--replace-workflow-config",
              "--directory", str(work), timeout=900)  # fmt: skip
    return work


@pytest.fixture(scope="module")
def slurm_run(cluster, calibration_config, tmp_path_factory):
    """Both invocations: ``work``, ``failed`` and ``rerun`` (the processes), and what the first
    one left: ``runs = {run file: (mtime_ns, attrs)}`` and ``dataset`` (whether it exists)."""
    work = tmp_path_factory.mktemp("tiny_slurm")
    blocker = work / "results" / "dem" / "pgs" / f"{BLOCKED}.work"
    blocker.parent.mkdir(parents=True)
    blocker.write_text("a file where the run's work folder belongs\n")
    failed = snakemake_slurm(work, calibration_config)
    runs = {p: (p.stat().st_mtime_ns, run_attrs(p)) for p in (work / "results" / "dem" / "pgs").glob("*.nc")}
    dataset = (work / "results" / "dataset.nc").exists()
    blocker.unlink()
    rerun = snakemake_slurm(work, calibration_config)
    return types.SimpleNamespace(work=work, failed=failed, rerun=rerun, runs=runs, dataset=dataset)


def test_failing_job_fails_the_pipeline_with_its_reason(slurm_run):
    failed = slurm_run.failed
    out = failed.stdout + failed.stderr
    assert failed.returncode == 1, out[-4000:]
    errors = out.split("Error in rule ")[1:]
    assert len(errors) >= 1 and errors[0].startswith("run_dem:"), out[-4000:]
    # the failed job: its SLURM job, its output and the reason, from the job's log (shown by
    # --show-failed-logs): the work folder could not be made
    assert "SLURM status is: 'FAILED'" in errors[0] and f"results/dem/pgs/{BLOCKED}.nc" in errors[0]
    assert f"FileExistsError: [Errno 17] File exists: 'results/dem/pgs/{BLOCKED}.work'" in errors[0]
    cfg = config_of("tiny.yaml")
    n_points = cfg["design"]["n_train"] + cfg["design"]["n_test"]
    assert len(slurm_run.runs) == n_points - 1 and not slurm_run.dataset


def test_rerun_resumes_without_redoing_finished_jobs(slurm_run):
    rerun = slurm_run.rerun
    out = rerun.stdout + rerun.stderr
    assert rerun.returncode == 0, out[-4000:]
    counts = job_counts(out)
    assert counts["run_dem"] == 1 and "sample_design" not in counts, counts
    for path, (mtime, attrs) in slurm_run.runs.items():
        assert path.stat().st_mtime_ns == mtime and run_attrs(path) == attrs, path.name


def test_every_dem_run_was_its_own_slurm_job(slurm_run):
    work = slurm_run.work
    files = sorted((work / "results" / "dem" / "pgs").glob("*.nc")) + [work / "results/verify/pgs/run.nc"]
    ids = [run_attrs(p)["workflow_slurm_job_id"] for p in files]
    assert all(i.isdigit() for i in ids) and len(set(ids)) == len(files), ids
    jobs = sacct_jobs(ids)
    assert set(jobs) == set(ids) and {state for state, _ in jobs.values()} == {"COMPLETED"}, jobs
    # the time limit is the rule's, from the cost estimate: 10 min + 3 x the estimate (1 thread)
    minutes = 10 + math.ceil(3 * estimate_wall_time(tiny_run_config(), base_dir=TEMPLATE.parent) / 60)
    assert {limit for _, limit in jobs.values()} == {f"00:{minutes:02d}:00"}, jobs


def test_local_run_records_no_slurm_job(local_run):
    attrs = run_attrs(local_run / "results" / "dem" / "pgs" / "train000.nc")
    assert attrs["workflow_slurm_job_id"] == "" and attrs["workflow_host"]


def test_dataset_equals_the_local_run(slurm_run, local_run):
    """Identical, attributes included: the dataset holds no time, host or job id (those stay in
    the run files: workflow_slurm_job_id, workflow_host), and its provenance (source,
    git_revision, config_sha256, seeds) is the same for two runs of one tree and config."""
    import xarray as xr

    work = slurm_run.work
    with (
        xr.open_dataset(local_run / "results" / "dataset.nc") as a,
        xr.open_dataset(work / "results" / "dataset.nc") as b,
    ):
        a, b = a.load(), b.load()
    assert len(a.data_vars) > 20 and "git_revision" in a.attrs
    xr.testing.assert_identical(a, b)
