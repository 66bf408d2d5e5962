"""DEM stage: the press run config of one point and the ``tabletdem press`` job.

A point's config is the material's template (``data/reference/templates/<material>.yaml`` by
default) with the workflow's ``overrides`` (the calibration scale: fewer, larger particles, a
smaller die, the branch pressures) and then the point's parameter values, both set through
:func:`calibration.dem_config.point_config` (numbers, SI) or, for other values (lists, text with
units), verbatim at a plain mapping path such as ``press.compaction.branch_pressures``.

:func:`run_press` writes the config into the run's work folder and runs ``python -m dem press``
with ``--work`` there, so an interrupted job resumes after the last finished stage; the run
file appears under its final name only at the end (the engine writes it atomically into the
work folder; it gets the workflow's status attributes and is renamed).  A work folder left by a
different config, or by a run that stopped, is cleared first (the engine does not check).
"""

from __future__ import annotations

import copy
import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

from calibration.dem_config import point_config

__all__ = ["EXIT_STATUS", "apply_overrides", "estimate_wall_time", "run_config", "run_press"]

EXIT_STATUS = {0: "ok", 1: "unstable", 3: "protocol stopped"}  # tabletdem press exit codes


def _set_plain(cfg: dict, path: str, value) -> None:
    node = cfg
    keys = path.split(".")
    for k in keys[:-1]:
        if not isinstance(node.get(k), dict):
            raise ValueError(f"override '{path}': '{k}' is not a mapping in the template")
        node = node[k]
    node[keys[-1]] = copy.deepcopy(value)


def apply_overrides(template: dict, overrides: dict) -> dict:
    """A copy of ``template`` with ``overrides = {path: value}``: numbers through
    :func:`point_config` (SI), anything else set verbatim at a plain mapping path."""
    numbers = {k: v for k, v in overrides.items() if isinstance(v, int | float) and not isinstance(v, bool)}
    cfg = point_config(template, numbers)
    for path, value in overrides.items():
        if path not in numbers:
            _set_plain(cfg, path, value)
    return cfg


def run_config(template_path, overrides: dict, values: dict, seed: int | None) -> dict:
    """The run config dict of one point: template, ``overrides``, ``seed`` (None: the
    template's) and ``values = {target: SI value}``."""
    cfg = apply_overrides(yaml.safe_load(Path(template_path).read_text()), overrides)
    if seed is not None:
        cfg["seed"] = int(seed)
    return point_config(cfg, values)


def estimate_wall_time(cfg: dict, base_dir=None) -> float:
    """Upper-bound wall time [s] of the press run of the config dict ``cfg`` on one thread: the
    engine's cost estimate (what ``tabletdem press CONFIG --estimate-only`` prints). It builds
    the packing, about 1 s with a warm Numba cache; raises ``dem.config.ConfigError``."""
    from dem.config import build_simulation, config_from_dict
    from dem.press.protocol import estimate_cost

    run = config_from_dict(cfg, base_dir=base_dir)
    if run.press is None:
        raise ValueError("the run config has no 'press' block")
    sim = build_simulation(run, threads=1)
    return float(estimate_cost(sim, run.press.tooling, run.press.settings_for(run.time_step))["wall_time"])


# netCDF4 releases the GIL and HDF5 is not thread-safe: callers that run press runs from a
# thread pool (calibration.pipeline.discrepancy_stage) crashed with a segmentation fault when
# two runs ended together and both annotated their files at once (CI, 2026-12-20).
_NETCDF_LOCK = threading.Lock()


def _annotate(path: Path, attrs: dict) -> None:
    import netCDF4

    with _NETCDF_LOCK, netCDF4.Dataset(path, "a") as nc:
        for k, v in attrs.items():
            nc.setncattr(k, v)


def run_press(cfg: dict, out, work, threads: int = 1, keep_failed: bool = True, log=None) -> dict:
    """Run the press protocol of ``cfg`` into ``out`` with work folder ``work``.

    Returns ``{"exit_code", "status", "message", "wall_time"}``; the same go into the run
    file's attributes ``workflow_exit_code``, ``workflow_status``, ``workflow_message``, with
    ``workflow_slurm_job_id`` ($SLURM_JOB_ID, empty outside SLURM) and ``workflow_host``.  Exit
    codes 1 (unstable) and 3 (a stage could not reach its goal) still leave a run file with
    what was computed; with ``keep_failed`` it is kept as the point's (failed) result, otherwise
    RuntimeError.  Exit code 2 (config error) always raises."""
    out, work = Path(out), Path(work)
    text = "# written by calibration.pipeline.dem_stage\n" + yaml.safe_dump(cfg, sort_keys=False)
    cfg_path, status_path = work / "config.yaml", work / "status.json"
    stale = cfg_path.is_file() and cfg_path.read_text() != text
    failed_before = status_path.is_file() and json.loads(status_path.read_text())["exit_code"] != 0
    if stale or failed_before:
        shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    if not cfg_path.is_file():
        tmp = cfg_path.with_name(f".config.yaml.tmp{os.getpid()}")
        tmp.write_text(text)
        os.replace(tmp, cfg_path)
    raw = work / "run.nc"
    cmd = [
        sys.executable,
        "-m",
        "dem",
        "press",
        str(cfg_path),
        "-o",
        str(raw),
        "--work",
        str(work),
        "-q",
        "--threads",
        str(int(threads)),
    ]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if log is not None:
        print(" ".join(cmd), file=log)
        print(proc.stdout + proc.stderr, file=log, flush=True)
    message = "\n".join(line for line in proc.stderr.splitlines() if line.startswith("tabletdem:"))
    code = proc.returncode
    if code not in EXIT_STATUS or not raw.is_file():
        raise RuntimeError(f"tabletdem press exited with {code}: {message or proc.stderr[-2000:]}")
    status = {"exit_code": code, "status": EXIT_STATUS[code], "message": message, "wall_time": wall}
    status_path.write_text(json.dumps(status))
    if code != 0 and not keep_failed:
        raise RuntimeError(f"tabletdem press exited with {code} ({status['status']}): {message}")
    _annotate(
        raw,
        {
            "workflow_exit_code": code,
            "workflow_status": status["status"],
            "workflow_message": message,
            # where it ran: the SLURM job (empty outside SLURM) and the host
            "workflow_slurm_job_id": os.environ.get("SLURM_JOB_ID", ""),
            "workflow_host": socket.gethostname(),
        },
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    os.replace(raw, out)
    return status
