"""Stages of the workflow that need no DEM run: run-config overrides, atomic writes, the
sensitivity estimator (analytic), the work-folder guard of the DEM stage, the design stage, the
press cost estimate behind the DEM jobs' time limit."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from calibration.parameters import ParameterSpace
from calibration.pipeline.dem_stage import apply_overrides, estimate_wall_time, run_config, run_press
from calibration.pipeline.design_stage import design_dataset, point_values
from calibration.pipeline.io import atomic_path, write_text
from calibration.pipeline.surrogate_stage import sensitivities

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "data" / "reference" / "templates" / "pgs.yaml"


def test_overrides_set_numbers_with_units_and_other_values_verbatim():
    raw = yaml.safe_load(TEMPLATE.read_text())
    cfg = apply_overrides(
        raw,
        {
            "particles.random.count": 5,
            "press.tooling.diameter": 6e-4,
            "press.compaction.branch_pressures": ["0.05 MPa"],
        },
    )
    assert cfg["particles"][0]["random"]["count"] == 5
    assert cfg["press"]["tooling"]["diameter"] == "6e-4 m"
    assert cfg["press"]["compaction"]["branch_pressures"] == ["0.05 MPa"]
    assert raw["particles"][0]["random"]["count"] != 5  # the template is not modified
    with pytest.raises(ValueError, match="press.nowhere"):
        apply_overrides(raw, {"press.nowhere.x": [1]})


def test_run_config_sets_seed_then_the_point_values():
    cfg = run_config(TEMPLATE, {"particles.random.count": 5}, {"species.pgs.shear_modulus": 2e7}, seed=42)
    assert cfg["seed"] == 42 and cfg["species"][0]["shear_modulus"] == "2e7 Pa"


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert not target.exists() and list(tmp_path.iterdir()) == []
    write_text("whole", target)
    assert target.read_text() == "whole"


def test_sensitivities_of_an_additive_function():
    """f = 3 u0 + u1 (u2 inert), curves of two grid points: first-order = total = 9/10, 1/10, 0."""

    def predict(U):
        f = 3 * U[:, 0] + U[:, 1]
        return np.column_stack([f, 2 * f])

    first, total = sensitivities(predict, 3, n=4096, seed=1)
    np.testing.assert_allclose(first, [0.9, 0.1, 0.0], atol=0.05)
    np.testing.assert_allclose(total, [0.9, 0.1, 0.0], atol=0.02)


def test_design_has_train_and_held_out_points_in_bounds():
    space = ParameterSpace.from_dict(
        [
            {
                "name": "g",
                "low": 1e6,
                "high": 1e8,
                "units": "Pa",
                "scale": "log",
                "target": "species.pgs.shear_modulus",
            },
            {
                "name": "f",
                "low": -1e-4,
                "high": -1e-5,
                "units": "N",
                "scale": "linear",
                "target": "species.pgs.interaction.pull_off_force",
            },
        ]
    )
    ds = design_dataset(space, 6, 3, seed=5, material="pgs")
    assert list(ds["role"].values) == ["train"] * 6 + ["test"] * 3
    assert ds["g"].attrs["units"] == "Pa" and ds["unit"].dims == ("point", "parameter")
    assert (ds["g"] >= 1e6).all() and (ds["g"] <= 1e8).all()
    np.testing.assert_array_equal(ds["unit"].values, design_dataset(space, 6, 3, seed=5)["unit"].values)
    values = point_values(ds, "test001", space)
    assert set(values) == {"species.pgs.shear_modulus", "species.pgs.interaction.pull_off_force"}


def test_run_press_clears_a_work_folder_of_another_config_and_raises_on_config_errors(tmp_path):
    work = tmp_path / "p.work"
    work.mkdir()
    (work / "config.yaml").write_text("# another config\n")
    (work / "stage_fill.nc").write_text("stale checkpoint")
    with pytest.raises(RuntimeError, match="exited with 2"):
        run_press({"seed": 1}, tmp_path / "p.nc", work)
    assert not (work / "stage_fill.nc").exists() and not (tmp_path / "p.nc").exists()


def test_wall_time_estimate_is_the_one_tabletdem_press_prints(tmp_path):
    """The workflow's time limit of a DEM job starts from the estimate that
    ``tabletdem press CONFIG --estimate-only`` prints (minutes to 0.1, on one thread)."""
    tiny = yaml.safe_load((ROOT / "config" / "tiny.yaml").read_text())
    cfg = run_config(TEMPLATE, tiny["materials"]["pgs"]["overrides"], {}, 11)
    path = tmp_path / "run.yaml"
    path.write_text(yaml.safe_dump(cfg))
    cmd = [sys.executable, "-m", "dem", "press", str(path), "-o", str(tmp_path / "x.nc"), "--estimate-only",
           "--threads", "1"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, check=True, cwd=TEMPLATE.parent).stdout
    minutes = float(re.search(r"about ([0-9.]+) min on 1 thread", out).group(1))
    seconds = estimate_wall_time(cfg, base_dir=TEMPLATE.parent)
    assert seconds > 10 and round(seconds / 60, 1) == pytest.approx(minutes)
    assert not (tmp_path / "x.nc").exists()
    with pytest.raises(Exception, match="die_height|tooling"):
        estimate_wall_time(apply_overrides(cfg, {"press.tooling.die_height": -1.0}))


def test_run_files_can_be_annotated_from_many_threads(tmp_path):
    """The discrepancy stage runs press runs from a thread pool and each annotates its run file
    (netCDF4, not thread-safe): without the lock in dem_stage._annotate two runs ending at once
    crashed CI with a segmentation fault. Eight threads x 25 annotations of their own files."""
    from concurrent.futures import ThreadPoolExecutor

    import xarray as xr

    from calibration.pipeline.dem_stage import _annotate

    paths = []
    for k in range(8):
        path = tmp_path / f"run{k}.nc"
        xr.Dataset({"x": ("record", np.arange(1000.0), {"units": "1", "long_name": "x"})}).to_netcdf(path)
        paths.append(path)

    def annotate(path):
        for n in range(25):
            _annotate(path, {"workflow_status": f"ok {n}", "workflow_exit_code": n})

    with ThreadPoolExecutor(max_workers=8) as pool:
        list(pool.map(annotate, paths))
    for path in paths:
        with xr.open_dataset(path) as ds:
            assert ds.attrs["workflow_status"] == "ok 24" and int(ds.attrs["workflow_exit_code"]) == 24
