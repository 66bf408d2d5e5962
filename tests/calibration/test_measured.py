"""calibration.measured: the bundled reference set, broken copies of it (one per error kind),
unit handling, the grid values and the instrument-export adapters."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from calibration.measured import (
    MeasuredDataError,
    from_breaking_force,
    from_simulator_export,
    load_literature,
    load_material,
    load_set,
    read_compressibility,
    read_tabletability,
    write_compressibility,
    write_tabletability,
)

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT / "data" / "reference"


@pytest.fixture(scope="module")
def reference():
    return load_set(REFERENCE)


def test_bundled_reference_set(reference):
    assert sorted(reference) == ["blend", "mcc", "pgs"]  # templates/ has no metadata.yaml: skipped
    for name, m in reference.items():
        assert m.name == name and m.synthetic and "SYNTHETIC" in m.metadata["source"]
        assert m.metadata["replicates"] == 3 and m.metadata["punch"] == {"shape": "flat", "cup_radius": None}
        assert m.metadata["die_diameter"] == pytest.approx(1.2e-3)
        assert m.metadata["punch_speed"] == pytest.approx(0.05)
        prov = m.metadata["provenance"]
        assert prov["noise_cv"]["tensile_strength"] == 0.05 and len(prov["template_sha256"]) == 64
        tab, comp = m.tabletability, m.compressibility
        assert len(tab.pressure) == 5 and list(tab.n_tablets) == [3] * 5  # 5 pressures x 3 replicates
        assert sorted(tab.replicates) == [1, 2, 3] and sorted(comp.replicates) == [1, 2, 3]
        assert np.all(np.diff(tab.pressure) > 0) and np.all(tab.strength_mean > 0)
        # the noise-free tablets are in the provenance; the level means scatter about them by ~5 %/sqrt(3)
        truth = np.array(prov["noise_free"]["tensile_strength_kPa"]) * 1e3
        np.testing.assert_allclose(tab.pressure, np.array(prov["noise_free"]["tablet_pressure_MPa"]) * 1e6,
                                   rtol=0.03)  # fmt: skip
        assert np.all(np.abs(tab.strength_mean / truth - 1) < 0.15)
        assert 30 <= len(comp.pressure) <= 40 and comp.c_mean[0] == 0 and 0.2 < comp.c_mean[-1] < 0.95
        assert np.all(np.isfinite(comp.c_std[1:]))


def test_bundled_literature_anchors():
    anchors = {(a["material"], a["quantity"]): a for a in load_literature(REFERENCE / "literature.yaml")}
    a = anchors["mcc", "tensile_strength"]
    assert a["value"] == pytest.approx(8.69e6) and a["at"] == {"solid_fraction": 0.85}
    assert anchors["mcc", "heckel_yield_pressure"]["value"] == pytest.approx(80e6)
    assert anchors["mcc", "bulk_density"]["range"] == pytest.approx((280.0, 330.0))  # g/mL -> kg/m3
    assert anchors["pgs", "bulk_density"]["value"] == pytest.approx(620.0)


def test_on_grid_interpolates_and_is_nan_outside(reference):
    m = reference["pgs"]
    p = m.tabletability.pressure
    grid = np.array([0.5 * p[0], p[0], 0.5 * (p[1] + p[2]), p[-1], 2 * p[-1]])
    g = m.on_grid(grid)
    s = g["tensile_strength_mean"]
    assert np.isnan(s[0]) and np.isnan(s[-1])
    assert s[1] == pytest.approx(m.tabletability.strength_mean[0])
    assert s[2] == pytest.approx(0.5 * (m.tabletability.strength_mean[1] + m.tabletability.strength_mean[2]))
    c = g["volume_reduction_mean"]
    assert np.isnan(c[-1]) and np.all(np.isfinite(c[1:4]))
    assert np.isfinite(g["volume_reduction_std"][2]) and np.isfinite(g["tensile_strength_std"][2])


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_units_are_converted_and_spelling_is_free(tmp_path):
    a = _write(tmp_path / "a.csv", "compaction_pressure [MPa],tensile_strength [MPa],replicate\n"
                                   "10,1.0,1\n20,2.0,1\n10.5,1.2,2\n21,2.2,2\n")  # fmt: skip
    b = _write(tmp_path / "b.csv", "Compaction Pressure [kPa];Tensile-Strength [N/mm2];Replicate\n"
                                   "10000;1.0;1\n20000;2.0;1\n10500;1.2;2\n21000;2.2;2\n")  # fmt: skip
    ta, tb = read_tabletability(a), read_tabletability(b)
    np.testing.assert_allclose(ta.points_pressure, tb.points_pressure)
    np.testing.assert_allclose(tb.points_strength, [1e6, 2e6, 1.2e6, 2.2e6])
    np.testing.assert_allclose(ta.pressure, [10.25e6, 20.5e6])  # two levels of two tablets
    np.testing.assert_allclose(ta.strength_std, [np.std([1e6, 1.2e6], ddof=1), np.std([2e6, 2.2e6], ddof=1)])
    text = "# comment line\npressure [MPa],volume_reduction [%]\n0,0\n10,20\n20,30\n"
    c = read_compressibility(_write(tmp_path / "c.csv", text))
    np.testing.assert_allclose(c.c_mean, [0, 0.2, 0.3])
    assert sorted(c.replicates) == [1]


def test_write_read_roundtrip(tmp_path):
    write_tabletability(tmp_path / "t.csv", [1e6, 2e6], [1e5, 3e5], [1, 1], strength_unit="kPa",
                        extra={"solid_fraction": (np.array([0.7, 0.8]), "1")},
                        comment="synthetic\nsecond")  # fmt: skip
    t = read_tabletability(tmp_path / "t.csv")
    np.testing.assert_allclose(t.points_strength, [1e5, 3e5])
    np.testing.assert_allclose(t.extra["solid_fraction"], [0.7, 0.8])
    write_compressibility(tmp_path / "c.csv", [([0, 1e6, 2e6], [0, 0.1, 0.15]), ([0, 1.1e6], [0, 0.11])])
    c = read_compressibility(tmp_path / "c.csv")
    np.testing.assert_allclose(c.on_grid([5e5, 1.5e6])[0], [0.05, 0.125])  # 1.5e6: replicate 1 only
    assert np.isnan(c.on_grid([1.5e6])[1][0])  # std needs two replicates


# --------------------------------------------------------------------------- broken copies
def _copy(tmp_path: Path, material: str = "pgs") -> Path:
    dst = tmp_path / material
    shutil.copytree(REFERENCE / material, dst)
    return dst


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _header_row(path: Path) -> int:
    """1-based row of the header (after the ``#`` comment lines)."""
    return next(i for i, ln in enumerate(_lines(path), start=1) if not ln.startswith("#"))


def _edit_cell(path: Path, row: int, col: int, value: str) -> None:
    lines = _lines(path)
    cells = lines[row - 1].split(",")
    cells[col] = value
    lines[row - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


def _raises(folder: Path, *parts: str):
    with pytest.raises(MeasuredDataError) as err:
        load_material(folder)
    msg = str(err.value)
    for part in parts:
        assert part in msg, msg
    return err.value


def test_error_non_numeric_cell(tmp_path):
    d = _copy(tmp_path)
    f = d / "tabletability.csv"
    row = _header_row(f) + 3
    _edit_cell(f, row, 1, "abc")
    e = _raises(d, "tabletability.csv", f"row {row}", "column B 'tensile_strength [kPa]'",
                "'abc' is not a finite number")
    assert e.row == row and e.column == "tensile_strength [kPa]"


def test_error_empty_cell_and_bad_replicate(tmp_path):
    d = _copy(tmp_path)
    f = d / "compressibility.csv"
    row = _header_row(f) + 2
    _edit_cell(f, row, 2, "1.5")
    _raises(d, "compressibility.csv", f"row {row}", "column C 'replicate'", "is not an integer")
    _edit_cell(f, row, 2, "")
    _raises(d, f"row {row}", "empty cell")


def test_error_missing_column(tmp_path):
    d = _copy(tmp_path)
    f = d / "tabletability.csv"
    h = _header_row(f)
    lines = _lines(f)
    lines[h - 1] = lines[h - 1].replace("tensile_strength", "tensil_strength")
    f.write_text("\n".join(lines) + "\n")
    _raises(d, "tabletability.csv", f"row {h}", "missing column 'tensile_strength [MPa]'",
            "did you mean 'tensil_strength'")  # fmt: skip


def test_error_unit_of_wrong_dimension_missing_or_unknown(tmp_path):
    d = _copy(tmp_path)
    f = d / "tabletability.csv"
    h = _header_row(f)
    original = f.read_text()
    for bad, why in (("[mm]", "unit [mm] has dimension m, expected pressure"),
                     ("", "needs a unit in brackets"), ("[MPaa]", "cannot read unit [MPaa]")):  # fmt: skip
        f.write_text(original.replace("compaction_pressure [MPa]", f"compaction_pressure {bad}"))
        _raises(d, "tabletability.csv", f"row {h}", "column A 'compaction_pressure", why)


def test_error_negative_pressure(tmp_path):
    d = _copy(tmp_path)
    f = d / "compressibility.csv"
    row = _header_row(f) + 1
    _edit_cell(f, row, 0, "-0.01")
    _raises(d, "compressibility.csv", f"row {row}", "column A 'pressure [MPa]'", "must be >= 0")
    d2 = _copy(tmp_path, "mcc")
    f2 = d2 / "tabletability.csv"
    _edit_cell(f2, _header_row(f2) + 1, 0, "0")  # a tablet needs a pressure
    _raises(d2, f"row {_header_row(f2) + 1}", "column A", "must be > 0")


def test_error_pressure_not_increasing_within_a_replicate(tmp_path):
    d = _copy(tmp_path)
    f = d / "compressibility.csv"
    h = _header_row(f)
    lines = _lines(f)
    lines[h + 4], lines[h + 5] = lines[h + 5], lines[h + 4]  # swap rows h+5 and h+6
    f.write_text("\n".join(lines) + "\n")
    _raises(d, "compressibility.csv", f"row {h + 6}", "column A 'pressure [MPa]'",
            "not increasing within replicate 1", f"at row {h + 5}")  # fmt: skip


def test_error_volume_reduction_out_of_range_and_too_many_replicates(tmp_path):
    d = _copy(tmp_path)
    f = d / "compressibility.csv"
    row = _header_row(f) + 4
    _edit_cell(f, row, 1, "1.2")
    _raises(d, f"row {row}", "column B 'volume_reduction [1]'", "must lie in [-0.05, 1)")
    d2 = _copy(tmp_path, "mcc")
    meta = yaml.safe_load((d2 / "metadata.yaml").read_text())
    meta["replicates"] = 2
    (d2 / "metadata.yaml").write_text(yaml.safe_dump(meta))
    _raises(d2, "tabletability.csv", "column C 'replicate'",
            "3 replicates but metadata.yaml says replicates: 2")


@pytest.mark.parametrize("edit, parts", [
    (lambda m: m.pop("source"), ("metadata.yaml", "missing key 'source'")),
    (lambda m: m.update(die_diameter="1.2 MPa"), ("field 'die_diameter'", "has dimension")),
    (lambda m: m.update(punch={"shape": "concave"}), ("field 'punch'", "needs cup_radius")),
    (lambda m: m.update(punch={"shape": "concave", "cup_radius": "0.1 mm"}),
     ("punch.cup_radius", ">= die_diameter / 2")),
    (lambda m: m.update(punch={"shape": "round"}), ("field 'punch.shape'",)),
    (lambda m: m.update(synthetic="yes"), ("field 'synthetic'", "true or false")),
    (lambda m: m.update(die_diamter="1 mm"), ("unknown key; did you mean 'die_diameter'?",)),
    (lambda m: m.update(composition={"pgs": 0.5, "mcc": 0.4}), ("field 'composition'", "sum to 1")),
])  # fmt: skip
def test_error_metadata(tmp_path, edit, parts):
    d = _copy(tmp_path)
    meta = yaml.safe_load((d / "metadata.yaml").read_text())
    edit(meta)
    (d / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    _raises(d, *parts)


def test_concave_punch_metadata(tmp_path):
    d = _copy(tmp_path)
    meta = yaml.safe_load((d / "metadata.yaml").read_text())
    meta["punch"] = {"shape": "concave", "cup_radius": "2.6 mm"}
    (d / "metadata.yaml").write_text(yaml.safe_dump(meta))
    assert load_material(d).metadata["punch"] == {"shape": "concave", "cup_radius": pytest.approx(2.6e-3)}


def test_error_missing_file_and_empty_set(tmp_path):
    d = _copy(tmp_path)
    (d / "compressibility.csv").unlink()
    _raises(d, "compressibility.csv", "file not found")
    (tmp_path / "empty").mkdir()
    with pytest.raises(MeasuredDataError, match="no material folders"):
        load_set(tmp_path / "empty")


# --------------------------------------------------------------------------- adapters
D = 10e-3  # die [m]
A = math.pi * D**2 / 4


def _export(tmp_path: Path, h0=8e-3, with_gap=False) -> tuple[Path, np.ndarray, np.ndarray]:
    """A simulator export: the upper punch travels 4 mm down, touches the powder after 0.5 mm,
    force F = 20 kN (C / 0.4375)^3 with C from the touch; the lower punch moves 0.2 mm up."""
    t = np.linspace(0, 0.1, 201)
    du = 4e-3 * np.minimum(t / 0.08, 1.0) - 1e-4 * np.maximum(t - 0.08, 0) / 0.02  # [m], down; dwell-release
    dl = 2e-4 * np.minimum(t / 0.08, 1.0)  # [m], up
    gap = h0 - du - dl
    h_touch = h0 - 0.5e-3
    c = np.clip((h_touch - gap) / h_touch, 0, None)
    f = 2e4 * (c / c.max()) ** 3
    rows = ["time [s],upper punch force [kN],lower punch force [kN],upper punch displacement [mm],"
            "lower punch displacement [mm]" + (",thickness [mm]" if with_gap else "")]  # fmt: skip
    for k in range(len(t)):
        rows.append(f"{t[k]:.6g},{f[k] / 1e3:.9g},{0.9 * f[k] / 1e3:.9g},{du[k] * 1e3:.9g},{dl[k] * 1e3:.9g}"
                    + (f",{gap[k] * 1e3:.9g}" if with_gap else ""))  # fmt: skip
    path = _write(tmp_path / "export.csv", "\n".join(rows) + "\n")
    return path, f, gap


def test_simulator_export_to_compressibility(tmp_path):
    path, f, gap = _export(tmp_path)
    cur = from_simulator_export(path, "10 mm", fill_height=8e-3, contact_force=1.0)
    assert np.all(np.diff(cur.pressure) > 0) and cur.pressure[-1] == pytest.approx(2e4 / A)
    first = int(np.flatnonzero(f > 1.0)[0])
    assert cur.v0 == pytest.approx(A * gap[first])  # V0 where the punch first carries load
    np.testing.assert_allclose(cur.volume_reduction, (gap[first] - gap[cur.rows - 2]) / gap[first], rtol=1e-6)
    assert np.isnan(cur.solid_fraction).all() and cur.lower_pressure[-1] == pytest.approx(0.9 * f[-1] / A)
    # the same curve from a thickness column, and from the fill mass at bulk density
    gap_path, *_ = _export(tmp_path, with_gap=True)
    cur2 = from_simulator_export(gap_path, 0.01, contact_force="1 N")
    np.testing.assert_allclose(cur2.volume_reduction, cur.volume_reduction, atol=1e-9)
    m, rho_b, rho_t = 0.3e-3, 0.3e-3 / (A * 8e-3), 1500.0
    cur3 = from_simulator_export(path, D, fill_mass=m, bulk_density=rho_b, true_density=rho_t,
                                 contact_force=1.0)
    np.testing.assert_allclose(cur3.volume_reduction, cur.volume_reduction, atol=1e-9)
    np.testing.assert_allclose(cur3.solid_fraction, m / (rho_t * A * gap[cur.rows - 2]), rtol=1e-6)
    # concave punches: the two cups add to the in-die volume
    cur4 = from_simulator_export(path, D, fill_height=8e-3, contact_force=1.0, cup_radius="12 mm")
    h = 12e-3 - math.sqrt(12e-3**2 - (D / 2) ** 2)
    assert cur4.v0 == pytest.approx(A * gap[first] + 2 * math.pi * h * (3 * (D / 2) ** 2 + h**2) / 6)
    # written in the format, it reads back
    write_compressibility(tmp_path / "compressibility.csv", [cur.curve()])
    back = read_compressibility(tmp_path / "compressibility.csv")
    np.testing.assert_allclose(back.c_mean, cur.volume_reduction, atol=1e-6)


def test_simulator_export_errors(tmp_path):
    path, *_ = _export(tmp_path)
    with pytest.raises(ValueError, match="give fill_height"):
        from_simulator_export(path, D)
    msg = r"row \d+, column D 'upper punch displacement \[mm\]': in-die gap"
    with pytest.raises(MeasuredDataError, match=msg):
        from_simulator_export(path, D, fill_height=3e-3)  # the punches would meet
    lines = _lines(path)
    lines[5], lines[6] = lines[6], lines[5]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(MeasuredDataError, match="row 7, column A 'time \\[s\\]': time does not increase"):
        from_simulator_export(path, D, fill_height=8e-3)


def test_breaking_force_to_tensile_strength(tmp_path):
    f = _write(tmp_path / "bf.csv", "force [N],diameter [mm],thickness [mm],compaction_pressure [MPa],"
                                    "replicate\n100,10,3,100,1\n150,10,2.8,150,1\n")  # fmt: skip
    bf = from_breaking_force(f)
    expected = 2 * np.array([100, 150]) / (np.pi * 0.01 * np.array([3e-3, 2.8e-3]))  # Fell-Newton
    np.testing.assert_allclose(bf.tensile_strength, expected)
    np.testing.assert_allclose(bf.compaction_pressure, [1e8, 1.5e8])
    g = _write(tmp_path / "bg.csv", "breaking force [kN],tablet diameter [mm],tablet thickness [mm],"
                                    "band thickness [mm]\n0.1,10,4,3\n")  # fmt: skip
    from dem.analysis.tablet_strength import pitt_tensile_strength

    bg = from_breaking_force(g, compaction_pressure=2e8)
    assert bg.tensile_strength[0] == pytest.approx(pitt_tensile_strength(100.0, 0.01, 4e-3, 3e-3))
    with pytest.raises(MeasuredDataError, match="no 'compaction_pressure"):
        from_breaking_force(g)
    _write(g, "force [N],diameter [mm],thickness [mm]\n100,10,-3\n")
    with pytest.raises(MeasuredDataError, match="row 2, column C 'thickness \\[mm\\]'.*must be > 0"):
        from_breaking_force(g, compaction_pressure=1e8)
