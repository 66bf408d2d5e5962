"""Resuming a press run whose last stage was interrupted (or stopped): the progress file then
holds the rows of that unfinished stage; a resume drops them and redoes the stage, and a run
interrupted before its first stage finished starts afresh (it used to fail with IndexError)."""

from __future__ import annotations

import copy
import json

import pytest

from dem.config import build_simulation, config_from_dict
from dem.press.protocol import Protocol

from .test_protocol import TINY


def _protocol(work):
    cfg = config_from_dict(copy.deepcopy(TINY))
    sim = build_simulation(cfg)
    settings = cfg.press.settings_for(cfg.time_step)
    return sim, Protocol(sim, cfg.press.tooling, settings, cfg.species_names, work, cluster=cfg.bonds.cluster)


def _rows(n, stage, t0=0.0):
    return [{"time": t0 + 1e-4 * k, "stage": stage} for k in range(n)]


def test_interrupted_before_the_first_stage_starts_afresh(tmp_path):
    (tmp_path / "progress.json").write_text(
        json.dumps({"done": [], "results": {}, "branches": {}, "rows": _rows(5, 0), "warnings": []})
    )
    sim, proto = _protocol(tmp_path)
    assert proto.progress["done"] == [] and proto.progress["rows"] == []
    assert proto.run.sim.time == sim.time == 0.0


@pytest.mark.parametrize("rows_done", [3, None])
def test_rows_of_the_interrupted_stage_are_dropped(tmp_path, rows_done):
    sim, _ = _protocol(tmp_path / "first")
    sim.save_checkpoint(tmp_path / "stage_fill.nc")
    progress = {
        "done": ["fill"],
        "results": {},
        "branches": {},
        "warnings": [],
        "rows": _rows(3, 0) + _rows(4, 1, t0=1e-3),
    }
    if rows_done is not None:
        progress["rows_done"] = rows_done
    (tmp_path / "progress.json").write_text(json.dumps(progress))
    _, proto = _protocol(tmp_path)
    # Without rows_done (a progress file of an older run) every row is kept, as before.
    assert len(proto.run.recorder.rows) == (3 if rows_done is not None else 7)
