"""The discrepancy workflow end to end on data from the DEM engine (marker ``workflow``; 20 press
runs of ~150 primaries, about 8-9 minutes on one core; the runs go two at a time, ``JOBS``).

The measured data sets in ``tests/data/discrepancy/`` were made by ``tabletdem synthesize``
(their ``metadata.yaml`` holds the command's effects, seeds and noise) with finer primaries
(23 um) and other packing seeds than the model runs: ``micro_wall_friction`` hides die-wall
friction 0.4, ``micro_none`` nothing, ``micro_out_of_library`` a particle sliding friction of
0.6 instead of the base 0.165 (an effect outside the candidate library).  The model side runs
here for real: the base-model design, the reference and probe runs (shared by the three data
sets: ``probe_at: centre`` in config/discrepancy/micro.yaml) and, for the named effect, the
confirmation runs.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from calibration.pipeline import discrepancy_stage as stage

pytestmark = pytest.mark.workflow

ROOT = Path(__file__).resolve().parents[2]
SETUP = ROOT / "config/discrepancy/micro.yaml"
DATA = ROOT / "tests/data/discrepancy"
JOBS = 2  # DEM runs at a time (processes): the CI machine has two cores


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("discrepancy_model")


def _analyse(name: str, model_dir: Path, out: Path) -> dict:
    setup, analysis = stage.load_setup(SETUP, ROOT)
    stage._each(stage.design_point, setup, model_dir, list(range(setup.n_design)), None, JOBS)
    stage._each(stage.probe_point, setup, model_dir, stage.probe_names(setup), None, JOBS)
    stage.baseline(setup, model_dir, DATA / name, analysis, out)
    return stage.analyse(setup, model_dir, DATA / name, analysis, out)


def test_the_bundled_data_are_what_their_metadata_say():
    for name, effects in (("micro_wall_friction", {"wall_friction": 0.4}), ("micro_none", {}),
                          ("micro_out_of_library", {})):  # fmt: skip
        meta = yaml.safe_load((DATA / name / "metadata.yaml").read_text())
        assert meta["synthetic"] is True
        assert meta["provenance"]["effects"] == effects
        assert meta["replicates"] == 3
    ool = yaml.safe_load((DATA / "micro_out_of_library/metadata.yaml").read_text())
    assert ool["provenance"]["overrides"]["species.pgs.interaction.static_friction"] == 0.6


def test_hidden_wall_friction_is_named_added_and_confirmed(model_dir, tmp_path):
    data = DATA / "micro_wall_friction"
    v = stage.run_all(SETUP, data, tmp_path, root=ROOT, design_out=model_dir, jobs=JOBS)
    assert v["decision"] == "named" and v["effect"] == "wall_friction", v["reason"]
    s = v["strength"]
    assert 0.0 < s["low"] < s["value"] < s["high"] <= 0.8
    before, after = v["gap_before"]["all"]["overall"]["D"], v["gap_after"]["all"]["overall"]["D"]
    assert after < 0.5 * before  # the held-out gap shrinks by half or more
    conf = v["confirmation"]
    # the confirmation runs take the final model's strength (the last refit), the verdict reports
    # the naming iteration's estimate: the same up to the fits' tolerance
    assert conf["usable"] == 3 and conf["effects"]["wall_friction"] == pytest.approx(s["value"], rel=0.01)
    # the real DEM runs with the named effect close the transmission-ratio gap (S6)
    b, a = conf["gap_before"]["all"]["segments"]["S6"]["D"], conf["gap_after"]["all"]["segments"]["S6"]["D"]
    assert a < b
    assert (tmp_path / "verdict.json").is_file()
    assert json.loads((tmp_path / "verdict.json").read_text())["decision"] == "named"


def test_nothing_hidden_gives_none(model_dir, tmp_path):
    v = _analyse("micro_none", model_dir, tmp_path)
    assert v["decision"] == "none", v["reason"]
    assert v["effect"] is None


def test_an_effect_outside_the_library_gets_no_confident_wrong_name(model_dir, tmp_path):
    v = _analyse("micro_out_of_library", model_dir, tmp_path)
    assert v["decision"] in ("none", "unexplained", "ambiguous"), (v["decision"], v["effect"], v["reason"])
