"""``tabletdem inspect`` (dem.io.summarize_press), ``tabletdem figures`` and ``tabletdem vtk`` on
a press run file (no engine runs)."""

from __future__ import annotations

import re

import pytest

from dem.cli import main

from .synthetic_run import RESULTS, SNAPSHOTS, WARNING, write_synthetic_run


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    write_synthetic_run(root / "run.nc", root / "work")
    return root / "run.nc"


def _table_row(text: str, tablet: str) -> list[str]:
    line = next(ln for ln in text.splitlines() if ln.strip().startswith(tablet + " ") and "  " in ln)
    return line.strip()[len(tablet):].split()


def test_inspect_press_summary(run_file, capsys):
    assert main(["inspect", str(run_file)]) == 0
    out = capsys.readouterr().out
    assert "TabletDEM press run" in out and "seed 7" in out
    assert "shear_modulus = 1e+07 Pa" in out and "compaction_speed = 0.05 m s-1" in out
    gaps = {"main": 4e-4, "branch 500000 Pa": 5e-4, "branch 1e+06 Pa": 4.5e-4}
    for tablet, (p, hardness, strength, _) in RESULTS.items():
        row = _table_row(out, tablet)
        phi = 0.3 * 8e-4 / gaps[tablet]  # solid volume 0.3 x A x 0.8 mm over the cavity at min_thickness
        assert row == [f"{p / 1e6:.4g}", f"{phi:.4g}", "0.05", "10", "15", "1", f"{hardness:.4g}",
                       f"{strength / 1e6:.4g}"], row  # fmt: skip
    spans = {"fill": (0.1, 0.6, 5), "compaction": (0.6, 2.6, 20), "unloading": (2.6, 3, 4),
             "ejection": (3, 3.8, 8), "rest": (3.8, 4, 3)}  # [ms], records
    for stage, (t0, t1, n) in spans.items():
        assert re.search(rf"\s{stage}\s+{t0:g} -\s+{t1:g} ms\s+\({n} records\)", out), stage
    assert "warnings       1" in out and WARNING in out
    for name in SNAPSHOTS:
        assert f"{name:<9} t = " in out
    assert "peak      t = 2 ms, step 2000: 39 particles, 74 contacts, 0 bonds" in out


def test_figures_and_vtk_commands(run_file, tmp_path, capsys):
    assert main(["figures", str(run_file), "-o", str(tmp_path / "figs")]) == 0
    assert "wrote 11 files" in capsys.readouterr().out
    assert (tmp_path / "figs" / "tabletability.png").stat().st_size > 0
    assert main(["vtk", str(run_file), "-o", str(tmp_path / "vtk")]) == 0
    assert "wrote 8 files" in capsys.readouterr().out
    assert (tmp_path / "vtk" / "snapshot_broken_particles.vtu").is_file()


def test_commands_on_missing_or_foreign_files(tmp_path, capsys):
    assert main(["figures", str(tmp_path / "none.nc"), "-o", str(tmp_path)]) == 2
    import xarray as xr

    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("x", [1.0])}, attrs={"title": "something else"}).to_netcdf(other)
    assert main(["vtk", str(other), "-o", str(tmp_path / "vtk")]) == 2
    assert "not a TabletDEM press run" in capsys.readouterr().err


