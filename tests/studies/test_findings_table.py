"""The findings table (calibration.studies.findings.findings_table) on constructed per-run
metrics: the verdicts follow the data."""

from __future__ import annotations

import math

import yaml

from calibration.studies.findings import findings_table


def _settings():
    from pathlib import Path

    from snakemake.utils import validate

    root = Path(__file__).resolve().parents[2]
    cfg = yaml.safe_load((root / "config" / "config.yaml").read_text())
    validate(cfg, str(root / "workflow" / "schemas" / "config.schema.yaml"), set_default=True)
    return cfg["studies"]


def _run(hardness, **kw):
    base = {"hardness": hardness, "stage_b1": 0.2, "stage_b2": 0.7, "stages_ordered": 1.0,
            "t_broken_pgs": 1e-3, "t_broken_mcc": 2e-3, "p_broken_pgs": 1e3, "p_broken_mcc": 2e3,
            "fabric_start": 0.33, "fabric_peak": 0.5, "arch_symmetry": 0.95, "curvature_growth": 0.5,
            "crack_first_distance": 0.2, "crack_alignment": 0.6, "crack_from_bonds": 0.0}  # fmt: skip
    base.update(kw)
    return base


def _metrics(particles, clusters, mixture_kw=None, seeds=None):
    """Per-run metrics for seeds 1-3; ``seeds`` maps a case to the seeds it keeps (default all)."""
    m = {}
    keep = seeds or {}
    for seed in (1, 2, 3):
        m[("mixture", "mixture", seed)] = _run(1.0, **(mixture_kw or {}), stage_b1=0.2 + 0.01 * seed)
        for study, cases in (("particles", particles), ("clusters", clusters)):
            for case, h in cases.items():
                if seed in keep.get(case, (1, 2, 3)):
                    m[(study, case, seed)] = _run(h + 0.01 * seed)
    return m


def _table(particles, clusters, mixture_kw=None):
    m = _metrics(particles, clusters, mixture_kw)
    return {(r["finding"], r["statistic"][:12]): r for r in findings_table(m, _settings())}


def test_verdicts_follow_constructed_data():
    rows = _table({"quad": 4, "triple": 3, "dual": 2, "spheroid": 1},
                  {"sphere": 1, "cylinder": 1, "cube": 1, "rhombohedron": 1})  # fmt: skip
    verdict = {k[0]: r["agrees"] for k, r in rows.items()}
    assert all(r["agrees"] == "yes" for r in rows.values()), {k: r["agrees"] for k, r in rows.items()}
    assert set(verdict) == {"F1", "F2", "F3", "F4", "F5", "F6"}


def test_verdicts_disagree_where_the_data_do():
    worse = {"t_broken_pgs": 3e-3, "p_broken_pgs": 3e3, "fabric_peak": 0.2, "stages_ordered": 0.0}
    rows = _table({"quad": 1, "triple": 2, "dual": 3, "spheroid": 4},
                  {"sphere": 1, "cylinder": 2, "cube": 3, "rhombohedron": 4}, worse)  # fmt: skip
    by = {k[0]: r for k, r in rows.items()}
    assert by["F5"]["agrees"] == "no" and by["F5"]["value"] > 0.5
    assert by["F6"]["agrees"] in ("no", "inconclusive") and by["F6"]["value"] > 0.05
    assert by["F2"]["agrees"] == "no" and by["F3"]["agrees"] == "no" and by["F1"]["agrees"] == "no"
    assert not math.isnan(by["F2"]["value"])


def test_f5_without_a_trend_is_inconclusive_and_a_reversed_pair_is_no():
    """Equal hardness (no trend either way): inconclusive, not 'no'; the study's order but for
    one neighbour pair clearly the other way round (spheroid far above dual): 'no'."""
    clusters = {"sphere": 1, "cylinder": 1, "cube": 1, "rhombohedron": 1}
    flat = _table({"quad": 2, "triple": 2, "dual": 2, "spheroid": 2}, clusters)
    f5 = next(r for k, r in flat.items() if k[0] == "F5")
    assert f5["agrees"] == "inconclusive" and f5["value"] > 0.2
    swapped = _table({"quad": 4, "triple": 3, "dual": 2, "spheroid": 6}, clusters)
    f5 = next(r for k, r in swapped.items() if k[0] == "F5")
    assert f5["agrees"] == "no", f5["detail"]
    assert "spheroid > dual" in f5["detail"]


def test_a_shape_with_one_run_makes_f6_inconclusive_and_says_why():
    """Equal hardness for all shapes but only one usable cylinder run: the all-pairs TOST cannot
    be done (p NaN), so F6 is inconclusive, not 'yes', and the detail names the shape."""
    particles = {"quad": 4, "triple": 3, "dual": 2, "spheroid": 1}
    clusters = {"sphere": 1, "cylinder": 1, "cube": 1, "rhombohedron": 1}
    rows = _table(particles, clusters)
    m = _metrics(particles, clusters, seeds={"cylinder": (1,)})
    f6 = [r for r in findings_table(m, _settings()) if r["finding"] == "F6"][0]
    assert math.isnan(f6["value"]) and f6["agrees"] == "inconclusive"
    assert "too few runs (< 2) for cylinder" in f6["detail"]
    assert f6["n"] == 10
    # with every shape replicated the detail says nothing of the kind
    full = [r for k, r in rows.items() if k[0] == "F6"][0]
    assert "too few" not in full["detail"]



def test_unbroken_tablets_are_left_out_of_the_hardness_findings():
    """Equal hardness for every shape (F6 yes), but one sphere tablet never broke and its peak
    (a squeeze force) is ten times the others: with it counted F6 could not be equivalent; it is
    left out, the detail names it and n drops by one.  Likewise for a quad in F5."""
    particles = {"quad": 4, "triple": 3, "dual": 2, "spheroid": 1}
    clusters = {"sphere": 1, "cylinder": 1, "cube": 1, "rhombohedron": 1}
    m = _metrics(particles, clusters)
    m[("clusters", "sphere", 2)] = _run(10.0, broke=0.0)
    m[("particles", "quad", 1)] = _run(0.1, broke=0.0)
    rows = {r["finding"]: r for r in findings_table(m, _settings())}
    assert rows["F6"]["agrees"] == "yes" and rows["F6"]["n"] == 11, rows["F6"]["detail"]
    assert rows["F6"]["detail"].startswith("unbroken in the test, left out: sphere seed 2;")
    assert rows["F5"]["agrees"] == "yes" and rows["F5"]["n"] == 11
    assert "left out: quad seed 1" in rows["F5"]["detail"]
    counted = {**m, ("clusters", "sphere", 2): _run(10.0)}
    assert [r for r in findings_table(counted, _settings()) if r["finding"] == "F6"][0]["agrees"] != "yes"

def test_thin_bed_is_measured_in_primary_diameters_and_flagged():
    """_bed_layers: the thinnest compaction record over the primary diameter (here 150 um / 50 um
    = 3); thin_bed_note names a study whose median is below 3 primary diameters and not one above."""
    import json

    import numpy as np
    import pytest
    import xarray as xr

    from calibration.studies.findings import _bed_layers, thin_bed_note

    ds = xr.Dataset(attrs={"config": json.dumps({"particles": [{"primary_radius": "25 um"}]})})
    c = {"thickness": np.array([4e-4, 2e-4, 1.5e-4, np.nan, 1.6e-4])}
    assert _bed_layers(ds, c) == pytest.approx(3.0, rel=1e-12)
    assert np.isnan(_bed_layers(xr.Dataset(), c))
    runs = xr.Dataset({"study_name": ("study_run", ["mixture"] * 2 + ["particles"] * 3),
                       "study_bed_layers": ("study_run", [4.0, 3.5, 1.5, 1.8, np.nan])})  # fmt: skip
    note = thin_bed_note(runs)
    assert "particles 1.5-1.8" in note and "mixture" not in note
    assert thin_bed_note(runs.assign(study_bed_layers=runs["study_bed_layers"] * 3)) == ""


def test_few_surviving_bonds_are_flagged():
    """few_bonds_note speaks when every run keeps fewer than 5 % of its bonds, not otherwise."""
    import numpy as np
    import xarray as xr

    from calibration.studies.findings import few_bonds_note

    runs = xr.Dataset({"study_bonds_surviving": ("study_run", [0.013, 0.0, np.nan])})
    assert "at most 1.3% of the bonds survive" in few_bonds_note(runs)
    assert few_bonds_note(runs.assign(study_bonds_surviving=("study_run", [0.013, 0.2, 0.0]))) == ""
    assert few_bonds_note(xr.Dataset()) == ""


def test_scale_note_counts_the_runs_spheres_and_seeds():
    """The report's scale line states what was run, per study: sphere counts and seeds."""
    import numpy as np
    import xarray as xr

    from calibration.studies.pipeline import scale_note

    def run(n):
        return xr.Dataset({"radius": (("particle",), np.ones(n))})

    ok = {("mixture", "mixture", 1): run(2860), ("mixture", "mixture", 2): run(2900),
          ("clusters", "cube", 1): run(1430), ("clusters", "sphere", 1): run(1430)}  # fmt: skip
    note = scale_note(ok)
    assert "mixture 2,860-2,900 spheres, 2 seeds" in note
    assert "clusters 1,430-1,430 spheres, 1 seed;" in note
    assert note.index("clusters") < note.index("mixture")
