"""The literature plausibility check (calibration.plausibility) on hand-made run files whose
figures are known in closed form: an exact Heckel bed, tablets of set solid fractions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from calibration.measured import load_literature
from calibration.pipeline.figures import plausibility_lines
from calibration.plausibility import (
    heckel_yield_pressure,
    modulus_factor,
    plausibility_dataset,
    tablet_solid_fractions,
    verdict,
)

ROOT = Path(__file__).resolve().parents[2]
PY = 2.0e5  # Heckel yield pressure of the hand-made bed [Pa]
A = 0.3  # Heckel intercept: D0 = 1 - exp(-A) = 0.259
VS = 1.0e-10  # solid volume of the bed [m3]
DT = 8.5e-4  # tablet diameter [m]
SF = np.array([0.60, 0.70, 0.80])  # out-of-die solid fractions of the three tablets
TS = np.array([1.0e5, 2.0e5, 3.0e5])  # their tensile strengths [Pa]
CONFIG = "particles:\n- generator: clusters\n  outer_size: 1.2e-4 m\n  primary_radius: 2.5e-5 m\n"


def hand_run(density=1500.0, scaling=100.0, shear=1.0e7) -> xr.Dataset:
    """Fill (3 records), compaction to 0.125 MPa on the Heckel line, unloading (2 records)."""
    p = np.linspace(0.0, 1.25e5, 41)
    d = 1.0 - np.exp(-(p / PY + A))
    stage = np.r_[np.zeros(3, int), np.ones(p.size, int), np.full(2, 2)]
    pressure = np.r_[np.zeros(3), p, [5e4, 0.0]]
    phi = np.r_[np.full(3, 0.2), d, [0.5, 0.5]]
    thickness = VS / (0.25 * math.pi * DT**2 * SF)
    return xr.Dataset(
        {
            "stage": ("record", stage),
            "upper_punch_pressure": ("record", pressure),
            "solid_fraction": ("record", phi),
            "tablet_volume": ("record", VS / phi),
            "tablet_thickness": ("tablet", thickness),
            "tablet_band_thickness": ("tablet", thickness),
            "tablet_diameter": ("tablet", np.full(3, DT)),
            "tensile_strength": ("tablet", TS),
        },
        coords={"mass_scaling": ("run", [scaling]), "pgs_density": ("run", [density * scaling]),
                "pgs_shear_modulus": ("run", [shear])},  # fmt: skip
        attrs={"stages": "fill compaction unloading ejection rest hardness", "config": CONFIG},
    )


def anchor(quantity, value=None, rng=None, approximate=False, at=None):
    return {"material": "pgs", "quantity": quantity, "grade": "test", "value": value, "range": rng,
            "approximate": approximate, "at": at or {}}  # fmt: skip


def test_heckel_yield_pressure_of_an_exact_heckel_bed():
    """ln(1/(1-D)) = P/Py + A exactly: the fit over the upper half returns Py to round-off."""
    assert heckel_yield_pressure(hand_run()) == pytest.approx(PY, rel=1e-9)


def test_tablet_solid_fractions_from_the_bed_solid_volume():
    assert tablet_solid_fractions(hand_run()) == pytest.approx(SF, rel=1e-9)
    convex = hand_run()
    convex["tablet_band_thickness"] = convex["tablet_thickness"] * 0.8
    assert np.isnan(tablet_solid_fractions(convex)).all()
    lost = hand_run()  # a tablet without dimensions (its stage stopped): NaN for it alone
    lost["tablet_thickness"].values[1] = np.nan
    lost["tablet_band_thickness"].values[1] = np.nan
    sf = tablet_solid_fractions(lost)
    assert np.isnan(sf[1]) and sf[[0, 2]] == pytest.approx(SF[[0, 2]], rel=1e-9)


def test_figures_verdicts_and_rescaling():
    """Bulk density = D0 x true density (mass scaling removed); TS interpolated between tablets
    and compared after the modulus factor; 0.85 is beyond the tablets: not reached."""
    d0 = 1.0 - math.exp(-(1.25e5 / 40 / PY + A))  # the first loaded record
    anchors = [
        anchor("true_density", rng=(1400.0, 1600.0)),
        anchor("bulk_density", value=620.0),
        anchor("particle_size", value=1.0e-4, approximate=True),
        anchor("tensile_strength", value=2.5e7, at={"solid_fraction": 0.75}),
        anchor("tensile_strength", value=8.69e6, at={"solid_fraction": 0.85}),
        anchor("heckel_yield_pressure", value=8.0e7, approximate=True),
        anchor("tapped_density", value=730.0),
        {**anchor("bulk_density", value=300.0), "material": "mcc"},
    ]
    ds = plausibility_dataset(hand_run(), anchors, "pgs", modulus_factor=100.0)
    assert ds.sizes["anchor"] == 7  # the mcc anchor is left out
    model = ds["plaus_model"].values
    assert model[0] == pytest.approx(1500.0)
    assert model[1] == pytest.approx(d0 * 1500.0, rel=1e-12)
    assert model[2] == pytest.approx(2.4e-4)  # granule diameter, 2 x outer_size
    assert model[3] == pytest.approx(2.5e5, rel=1e-9)
    assert ds["plaus_model_rescaled"].values[3] == pytest.approx(2.5e7, rel=1e-9)
    assert ds["plaus_model_rescaled"].values[5] == pytest.approx(100 * PY, rel=1e-9)
    assert ds["plaus_model_rescaled"].values[0] == model[0]  # a density is not rescaled
    assert list(ds["plaus_verdict"].values) == ["consistent", "low", "high", "consistent", "not reached",
                                                "low", "not simulated"]  # fmt: skip
    assert "0.600-0.800" in ds["plaus_note"].values[4]
    text = "\n".join(plausibility_lines(ds))
    assert "x 100" in text and "| heckel_yield_pressure | test | 8e+07 |" in text


@pytest.mark.parametrize("value, kw, expected", [
    (1.19, {"value": 1.0}, "consistent"), (1.21, {"value": 1.0}, "high"), (0.79, {"value": 1.0}, "low"),
    (1.29, {"value": 1.0, "approximate": True}, "consistent"),
    (1.31, {"value": 1.0, "approximate": True}, "high"),
    (0.5, {"rng": (0.28, 0.33)}, "high"), (0.30, {"rng": (0.28, 0.33)}, "consistent"),
    (float("nan"), {"value": 1.0}, "not simulated"),
])  # fmt: skip
def test_verdict_tolerances(value, kw, expected):
    assert verdict(value, anchor("bulk_density", **kw)) == expected


def test_modulus_factor_from_the_reference_metadata():
    import yaml

    meta = yaml.safe_load((ROOT / "data/reference/pgs/metadata.yaml").read_text())
    assert modulus_factor(meta, hand_run(shear=1.0e7), "pgs") == pytest.approx(100.0)
    assert modulus_factor(meta, hand_run(shear=2.0e7), "pgs") == pytest.approx(50.0)
    assert modulus_factor({"material": "real data"}, hand_run(), "pgs") == 1.0


def test_bundled_literature_rows_per_material():
    """The bundled REAL anchors: 5 for MCC, 2 for PGS (bulk and tapped density)."""
    anchors = load_literature(ROOT / "data/reference/literature.yaml")
    pgs = plausibility_dataset(hand_run(), anchors, "pgs")
    assert sorted(pgs["plaus_quantity"].values) == ["bulk_density", "tapped_density"]
    assert list(pgs["plaus_verdict"].values)[1] == "not simulated"
    assert plausibility_dataset(hand_run(), anchors, "mcc").sizes["anchor"] == 5
    assert plausibility_dataset(hand_run(), anchors, "blend").sizes["anchor"] == 0
