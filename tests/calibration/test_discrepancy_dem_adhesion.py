"""Adhesion after plasticity on data from the DEM engine (marker ``slow``: 44 press runs of 250
primaries, 13 min 5 s on the 2-core machine beside a niced benchmark, 2026-12-25; run with
``pytest -m slow``).

``tests/data/discrepancy/tiny_plasticity_adhesion`` was made by ``tabletdem synthesize
--effect plasticity=0.8 --effect adhesion=1.6 --seed 6 --noise 1 --setup
config/discrepancy/tiny.yaml --set particles.primary_radius=2.2e-5`` (its ``metadata.yaml``),
with the tooling at zero surface energy (``calibration.effects.TOOLING_SURFACE_ENERGY``).
The model side (``config/discrepancy/tiny_adhesion.yaml``) runs here for real.  Adhesion acts
only on plastic contacts, so the first iteration can name only plasticity and the second
adhesion.  Measured 2026-12-25 (session 15) with this set-up and these data
(docs/measurements/discrepancy_adhesion_pinned_2026-12-25.md): both named, plasticity 0.50
[0.46, 0.51], adhesion 0.70 [0.56, 0.85] J/m2, held-out D 1.62 -> 0.58, DEM confirmation
0.88 -> 0.54.  Adhesion 0.6 (below its noise-aware MDE of 0.75) was not named.  The fitted
strengths are below the hidden ones and their fingerprints are barely resolved from their
probe scatter (snr 0.72 and 1.40: the noise-aware strengths are undetermined), so they are
not checked against the truth here, only the names, the order and the gap.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from calibration.pipeline import discrepancy_stage as stage

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
SETUP = ROOT / "config/discrepancy/tiny_adhesion.yaml"
DATA = ROOT / "tests/data/discrepancy/tiny_plasticity_adhesion"


def test_the_bundled_data_hide_plasticity_and_adhesion():
    meta = yaml.safe_load((DATA / "metadata.yaml").read_text())
    assert meta["synthetic"] is True and meta["replicates"] == 3
    assert meta["provenance"]["effects"] == {"plasticity": 0.8, "adhesion": 1.6}
    fields = meta["provenance"]["effect_fields"]
    assert fields["press.tooling.interactions.*.surface_energy"] == 0.0  # the punches keep none


def test_plasticity_then_adhesion_are_named_and_the_gap_closes(tmp_path):
    v = stage.run_all(SETUP, DATA, tmp_path / "case", root=ROOT, design_out=tmp_path, jobs=2)
    first = v["iterations"][0]
    assert first["candidates"]["adhesion"]["testable"] is False  # no signal without plasticity
    assert v["decision"] == "named", v["reason"]
    assert v["effects"] == ["plasticity", "adhesion"]
    assert v["iterations"][1]["candidates"]["adhesion"]["testable"] is True
    for e, upper, hidden in (("plasticity", 0.9, 0.8), ("adhesion", 2.0, 1.6)):
        s = v["strengths"][e]
        assert 0.0 < s["low"] < s["value"] < s["high"] < upper
        na = s["noise_aware"]  # counts the fingerprint's scatter: it must hold the truth
        assert na["low"] <= hidden <= na["high"], (e, na)
    before, after = v["gap_before"]["all"]["overall"]["D"], v["gap_after"]["all"]["overall"]["D"]
    assert after < 0.5 * before
    conf = v["confirmation"]
    assert conf["usable"] >= 2 and conf["confirmed"] is True
