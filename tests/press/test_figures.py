"""dem.press.figures on a small synthetic press run file (no engine runs)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from dem.press.dataset import load_press_run
from dem.press.figures import RUN_FIGURES, press_figures, volume_reduction

from .synthetic_run import SNAPSHOTS, write_synthetic_run

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    root = tmp_path_factory.mktemp("figures")
    write_synthetic_run(root / "run.nc", root / "work")
    return root / "run.nc"


def test_every_figure_is_a_png(run_file, tmp_path):
    paths = press_figures(run_file, tmp_path / "figs")
    expected = set(RUN_FIGURES) | {f"snapshot_{n}_{k}.png" for n in SNAPSHOTS for k in ("density", "chains")}
    assert {p.name for p in paths} == expected
    for p in paths:
        assert p.parent == tmp_path / "figs" and p.stat().st_size > 1000
        assert p.read_bytes()[:8] == PNG
    assert not [p for p in (tmp_path / "figs").iterdir() if p.name.startswith(".")]  # no temporaries left


def test_rerun_overwrites_and_drops_figures_without_data(run_file, tmp_path):
    out = tmp_path / "figs"
    out.mkdir()
    for name in ("punch_forces.png", "tabletability.png", "hardness.png", "snapshot_peak_chains.png"):
        (out / name).write_bytes(b"stale")  # as if from an earlier run
    ds, _ = load_press_run(run_file)
    one = ds.isel(tablet=[0])  # one tablet: no tabletability curve
    one["hardness_force"][:] = np.nan  # no hardness curve
    paths = {p.name for p in press_figures(one, out, snapshots={})}
    assert paths == {"punch_forces.png", "pressure_densification.png", "micromechanics.png"}
    assert (out / "punch_forces.png").read_bytes()[:8] == PNG
    assert not (out / "tabletability.png").exists() and not (out / "hardness.png").exists()
    assert (out / "snapshot_peak_chains.png").exists()  # snapshot figures are left alone


def test_volume_reduction_starts_at_the_first_loaded_compaction_record(run_file):
    ds, _ = load_press_run(run_file)
    rec, c = volume_reduction(ds)
    stage, force = ds["stage"].values, ds["upper_punch_force"].values
    first = int(np.flatnonzero((stage == 1) & (force > 0))[0])
    assert rec[0] == first and np.all(stage[rec] == 1)
    v = ds["tablet_volume"].values
    np.testing.assert_allclose(c, (v[first] - v[rec]) / v[first])
    assert c[0] == 0 and np.all(np.diff(c) >= 0)


def test_not_a_press_run(tmp_path):
    path = tmp_path / "other.nc"
    xr.Dataset({"a": ("x", [1.0])}, attrs={"title": "TabletDEM run of x.yaml"}).to_netcdf(path)
    with pytest.raises(ValueError, match="not a press run"):
        press_figures(path, tmp_path / "figs")
