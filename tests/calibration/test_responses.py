"""calibration.responses on a small synthetic press run with known curves (written with
dem.press.dataset.press_dataset / write_press_run, the layout of a real run)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from calibration.responses import responses_from_run
from dem.press.dataset import press_dataset, write_press_run
from dem.press.records import STAGES

AREA = math.pi * (1.2e-3) ** 2 / 4  # [m2]
H0 = 1.0e-3  # [m] bed height when the punch first touches
P_MAX = 2.0e5  # [Pa]
TABLETS = {"main": (2.0e5, 1500.0), "branch 50000": (5.0e4, 300.0), "branch 100000": (1.0e5, 700.0),
           "branch 150000": (1.5e5, 1100.0)}  # fmt: skip


def c_of_p(p):
    """The known compressibility: C = 0.4 sqrt(p / P_MAX)."""
    return 0.4 * np.sqrt(np.asarray(p) / P_MAX)


def _rows():
    rows = []
    n_fill, n_comp = 4, 41
    t = 0.0
    for _ in range(n_fill):  # fill: the punch far above, no load
        t += 1e-4
        rows.append({"time": t, "stage": STAGES.index("fill"), "upper_punch_force": 0.0,
                     "upper_punch_pressure": 0.0, "tablet_volume": AREA * 3 * H0, "thickness": 3 * H0,
                     "solid_fraction": 0.1, "intact_bonds": 100})  # fmt: skip
    for k in range(n_comp):
        t += 1e-4
        if k < 2:  # approach: not yet touching
            p, vol = 0.0, AREA * H0 * (1.2 - 0.1 * k)
        else:
            p = P_MAX * ((k - 1) / (n_comp - 2)) ** 2
            if k == 10:  # a rearrangement drop: the envelope skips it
                p *= 0.5
            vol = AREA * H0 * (1 - float(c_of_p(p if k != 10 else P_MAX * (9 / 39) ** 2)))
        rows.append({"time": t, "stage": STAGES.index("compaction"), "upper_punch_force": p * AREA,
                     "upper_punch_pressure": p, "tablet_volume": vol, "thickness": vol / AREA,
                     "solid_fraction": 0.3 * AREA * H0 / vol, "intact_bonds": 100 - k})  # fmt: skip
    for k in range(3):
        t += 1e-4
        p = P_MAX * (1 - (k + 1) / 3)
        rows.append({"time": t, "stage": STAGES.index("unloading"), "upper_punch_force": p * AREA,
                     "upper_punch_pressure": p, "tablet_volume": AREA * H0 * 0.62, "thickness": H0 * 0.62,
                     "solid_fraction": 0.48, "intact_bonds": 50})  # fmt: skip
    return rows


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    root = tmp_path_factory.mktemp("run")
    res = {name: {"max_pressure": p, "tensile_strength": s, "hardness": s * 1e-6,
                  "min_thickness": H0 * (1 - float(c_of_p(p)))}
           for name, (p, s) in TABLETS.items()}  # fmt: skip
    # a hardness test the engine saw no break in: a crack at 10 um (force 2 mN -> 0.8 mN), then the
    # plates re-load the pieces; the first break comes from the stored curve
    x = np.arange(1, 61) * 1e-6
    f = np.where(x <= 10e-6, 2e-3 * x / 10e-6, np.where(x <= 14e-6, 0.8e-3, 0.8e-3 + 300.0 * (x - 14e-6)))
    res["branch 100000"].update(tensile_strength=math.nan, hardness=math.nan, tablet_diameter=1.2e-3,
                                tablet_thickness=4e-4, hardness_curve={"displacement": x.tolist(),
                                                                      "force": f.tolist(),
                                                                      "intact_bonds": [0] * 60})  # fmt: skip
    progress = {"rows": _rows(), "results": res.pop("main"), "warnings": [],
                "branches": {k.split()[1]: v for k, v in res.items()}}  # fmt: skip
    ds = press_dataset(progress, {"shear_modulus": (1e7, "Pa")}, {"seed": 1})
    path = root / "run.nc"
    (root / "work").mkdir()
    write_press_run(path, ds, root / "work")
    return path


def test_first_break_from_the_curve(run_file):
    r = responses_from_run(run_file, [])
    k = r["tablet"].index("branch 100000 Pa")
    assert r["strength_source"] == ["engine", "first_break", "engine", "engine"]
    assert r["hardness"][k] == pytest.approx(2e-3)  # the peak before the drop, not the later re-load
    assert r["tensile_strength"][k] == pytest.approx(2 * 2e-3 / (math.pi * 1.2e-3 * 4e-4))  # Fell-Newton


def test_tabletability_points_sorted_and_gridded(run_file):
    grid = np.array([2e4, 5e4, 7.5e4, 1.75e5, 2e5, 2.5e5])
    r = responses_from_run(run_file, grid, first_breaks=False)
    assert r["tablet"] == ["branch 50000 Pa", "branch 150000 Pa", "main"]  # sorted, NaN strength dropped
    np.testing.assert_allclose(r["tablet_pressure"], [5e4, 1.5e5, 2e5])
    np.testing.assert_allclose(r["tensile_strength"], [300.0, 1100.0, 1500.0])
    np.testing.assert_allclose(r["hardness"], [3e-4, 1.1e-3, 1.5e-3])
    s = r["tensile_strength_on_grid"]
    assert np.isnan(s[0]) and np.isnan(s[-1])  # outside the sampled pressures: no extrapolation
    np.testing.assert_allclose(s[1:5], [300.0, 300 + 800 * 0.25, 1300.0, 1500.0])


def test_compressibility_envelope_and_grid(run_file):
    grid = np.linspace(0, 2.2e5, 23)
    r = responses_from_run(run_file, grid, with_tablets=False)
    p, c = r["compaction_pressure"], r["volume_reduction"]
    assert np.all(np.diff(p) > 0)  # the envelope: strictly increasing pressure, the drop skipped
    assert len(p) == 38  # 39 loaded records, one below the running maximum
    # V0 at the first record with force > 0 (dem.press.figures.volume_reduction): C(p1) = 0
    assert c[0] == 0.0
    c1 = c_of_p(p[0])
    np.testing.assert_allclose(c, (c_of_p(p) - c1) / (1 - c1), atol=1e-12)
    g = r["volume_reduction_on_grid"]
    inside = (grid >= p[0]) & (grid <= p[-1])
    assert np.all(np.isnan(g[~inside])) and np.all(np.isfinite(g[inside]))
    truth = (c_of_p(grid[inside]) - c1) / (1 - c1)
    np.testing.assert_allclose(g[inside], truth, atol=2e-3)  # linear interpolation of a sqrt curve


def test_compressibility_gains_the_tablets_peak_states(run_file):
    """Each tablet's (max_pressure, volume at min_thickness) is a state of the same loading: the
    curve gets its peak (records every record_interval usually miss it)."""
    r = responses_from_run(run_file, [2.0e5])
    p, c = r["compaction_pressure"], r["volume_reduction"]
    assert len(p) == 38 + 3  # 3 tablets between records; the main one at a record's pressure: merged
    assert p[-1] == P_MAX and np.all(np.diff(p) > 0)
    c1 = c_of_p(p[0])
    np.testing.assert_allclose(c, (c_of_p(p) - c1) / (1 - c1), atol=1e-12)
    np.testing.assert_allclose(r["volume_reduction_on_grid"], [(c_of_p(P_MAX) - c1) / (1 - c1)])


def test_not_a_press_run(tmp_path):
    import xarray as xr

    xr.Dataset({"a": ("x", [1.0])}, attrs={"title": "something else"}).to_netcdf(tmp_path / "x.nc")
    with pytest.raises(ValueError, match="not a press run"):
        responses_from_run(tmp_path / "x.nc", [1.0])
