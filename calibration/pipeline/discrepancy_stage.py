"""Discrepancy stage: DEM runs, baseline fit, probes, verdict and its DEM confirmation.

The steps (each a workflow rule, and in that order :func:`run_all` for ``tabletdem
discrepancy``), under ``out`` (``results/discrepancy/<case>`` in the workflow):

1. ``design/pNN.nc``: the base model over theta (:mod:`calibration.discrepancy_runs`);
2. ``baseline.json``: theta0, the base model fitted to the measured data's training entries
   (the Kriging model of the design runs, whitened least squares, multi-start);
3. ``probe/<name>.nc``: reference and probe runs at theta0 (:func:`probe_names`);
4. ``analysis.json``: :func:`calibration.discrepancy.workflow.run_discrepancy` on the
   :class:`calibration.dem_model.DEMModel` of those runs;
5. ``confirm/sK.nc``: the final model (theta, the named effects at their strengths; the base
   model at theta0 when nothing is named) run by the real DEM at the reference seeds;
6. ``verdict.json``: the analysis plus ``confirmation``: the held-out gap of the DEM runs
   themselves, before (reference runs at theta0) and after (confirmation runs; the seeds where
   both finished, at least two), with the
   measured data's Sigma; ``confirmed`` says whether the real DEM closes the gap too.

Every file is written atomically and a step whose file exists is not redone, so an interrupted
run resumes.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import yaml

from calibration.discrepancy_runs import (
    NEEDS,
    DiscrepancySetup,
    load_curves,
    needs_power,
    parse_probe_level,
    probe_effects,
    probe_names,
    run_point,
    unprobed,
)
from calibration.effects import EFFECTS

__all__ = ["analyse", "baseline", "confirm_names", "confirm_point", "load_setup", "run_all", "verdict"]


def _write_json(path: Path, data: dict) -> Path:
    from calibration.discrepancy.workflow import _json_default

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1, default=_json_default))
    os.replace(tmp, path)
    return path


def load_setup(path, root: Path | None = None) -> tuple[DiscrepancySetup, dict]:
    """``(model setup, analysis config)`` from a discrepancy setup YAML (keys ``model`` and
    ``analysis``; ``config/discrepancy.yaml``); errors name the file and the key."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ValueError(f"{path}: cannot read ({err})") from None
    if not isinstance(raw, dict) or "model" not in raw:
        raise ValueError(f"{path}: needs a 'model' mapping (and optionally 'analysis', 'seed')")
    bad = set(raw) - {"model", "analysis", "seed"}
    if bad:
        raise ValueError(f"{path}: unknown key(s) {sorted(bad)} (known: model, analysis, seed)")
    setup = DiscrepancySetup.from_dict(raw["model"], where=f"{path}: model", root=root)
    from calibration.discrepancy.workflow import resolve_config

    try:
        analysis = resolve_config(raw.get("analysis"))
    except ValueError as err:
        raise ValueError(f"{path}: analysis: {err}") from None
    seed = raw.get("seed", 0)
    if not isinstance(seed, int) or seed < 0:
        raise ValueError(f"{path}: seed must be an integer >= 0, got {seed!r}")
    analysis = {"config": analysis, "seed": seed}
    return setup, analysis


def design_point(setup: DiscrepancySetup, out: Path, i: int, log=None) -> dict:
    """Base-model run ``i`` of the design into ``out/design/pNN.nc``."""
    u = setup.design_unit()[i]
    return run_point(setup, Path(out) / "design" / f"p{i:02d}.nc", u, {}, setup.seed, log=log)


def _design_curves(setup, out: Path) -> tuple[np.ndarray, list]:
    U = setup.design_unit()
    runs = [load_curves(Path(out) / "design" / f"p{i:02d}.nc") for i in range(setup.n_design)]
    return U, runs


def _measured(measured_dir):
    from calibration.discrepancy.observations import read_curveset

    return read_curveset(measured_dir)


def _base_model(setup, design_out: Path, reference=None, probes=None, theta_ref=None, punch_speed=None,
                unprobed=None, levels=None, conditional=None, conditional_levels=None):  # fmt: skip
    from calibration.dem_model import DEMModel

    U, runs = _design_curves(setup, design_out)
    ok = [r for r in runs if r is not None]
    reference = reference if reference is not None else ok
    steps = {k: setup.probe_step(k) for k in (probes or {})}
    theta_ref = np.full(setup.space.dim, 0.5) if theta_ref is None else theta_ref
    return DEMModel(setup.space, U, runs, reference, probes or {}, steps, theta_ref, punch_speed,
                    unprobed=unprobed, levels=levels, conditional=conditional,
                    conditional_levels=conditional_levels)  # fmt: skip


def baseline(setup: DiscrepancySetup, design_out: Path, measured_dir, analysis: dict, out: Path) -> dict:
    """Fit theta0 of the base model (module docstring, step 2) into ``out/baseline.json``."""
    from calibration.discrepancy.fit import Problem, fit
    from calibration.discrepancy.model import Packing
    from calibration.discrepancy.noise import Whitener, measurement_covariance, total_covariance
    from calibration.discrepancy.observations import Layout
    from calibration.discrepancy.workflow import scatter_sets

    path = Path(out) / "baseline.json"
    if path.is_file():
        return json.loads(path.read_text())
    cfg = analysis["config"]
    measured = _measured(measured_dir)
    layout = Layout.from_measured(measured, cfg["layout"])
    rows = layout.vectors(measured)
    y = rows.mean(axis=0)
    model = _base_model(setup, design_out, punch_speed=measured.punch_speed)
    sigma_meas = measurement_covariance(rows, layout, cfg["noise"], scatter_sets(model, layout))
    theta = np.full(setup.space.dim, 0.5)
    for _ in range(2):  # Sigma_model at the centre, then at the first fit
        sm = model.model_covariance(theta, layout)
        sigma = total_covariance(sigma_meas, sm, y, layout, cfg["noise"], len(rows))
        problem = Problem(Packing(model, ()), layout, y, Whitener(sigma, np.flatnonzero(layout.train)))
        res = fit(problem, np.random.default_rng(analysis["seed"]), cfg["fit"]["n_starts"], warm=theta,
                  max_nfev=cfg["fit"]["max_nfev"])  # fmt: skip
        theta = res.u[: setup.space.dim]
    data = {"theta_unit": theta.tolist(), "theta": model.physical(theta), "chi2": res.chi2,
            "n_train": int(layout.train.sum()), "n_design_usable": len(model.design_runs)}  # fmt: skip
    _write_json(path, data)
    return data


#: finished probe runs (seeds) an effect needs at a level, else that level (the step: the
#: effect) is left out
MIN_PROBE_SEEDS = 2


def probe_theta(setup: DiscrepancySetup, out: Path) -> np.ndarray:
    """Where the reference and probe runs are: theta0 of ``out/baseline.json``, or the design
    centre (``probe_at: centre``)."""
    if setup.probe_at == "centre":
        return np.full(setup.space.dim, 0.5)
    return np.asarray(json.loads((Path(out) / "baseline.json").read_text())["theta_unit"])


def probe_point(setup: DiscrepancySetup, out: Path, name: str, log=None) -> dict:
    """Reference or probe run ``name`` at :func:`probe_theta` into ``out/probe/``."""
    theta = probe_theta(setup, out)
    _, _, k = parse_probe_level(name)
    effects = probe_effects(setup, name)
    return run_point(setup, Path(out) / "probe" / f"{name}.nc", theta, effects, setup.seed + k, log=log)


def probe_dir(setup: DiscrepancySetup, design_out: Path, out: Path) -> Path:
    """The folder holding ``probe/``: the case's, or with ``probe_at: centre`` the design's."""
    return Path(design_out) if setup.probe_at == "centre" else Path(out)


def _dem_model(setup, design_out: Path, out: Path, punch_speed):
    theta = probe_theta(setup, out)
    pdir = probe_dir(setup, design_out, out)
    curves = {n: load_curves(pdir / "probe" / f"{n}.nc") for n in probe_names(setup)}
    k_ref = range(1, setup.reference_seeds + 1)
    reference = [curves[f"ref_s{k}"] for k in k_ref]
    if any(r is None for r in reference):
        raise RuntimeError(f"{out}: a reference run at theta0 stopped early; see probe/ref_s*.json")
    probes, levels = {}, {}
    n_mean = setup.probe_seeds or setup.reference_seeds
    skip = unprobed(setup)
    for e in setup.effects:
        if e in skip:
            continue
        ks = k_ref if EFFECTS[e].kind == "variance" else range(1, n_mean + 1)
        runs = [curves[f"{e}_s{k}"] for k in ks]
        # a seed whose probe run stopped early (a tablet held by the punch) is left out of the
        # effect's differences; the effect needs two finished seeds (its fingerprint's scatter)
        if sum(r is not None for r in runs) >= MIN_PROBE_SEEDS:
            probes[e] = runs
            more = [(lv, [curves[f"{e}_L{j}_s{k}"] for k in ks])
                    for j, lv in enumerate(setup.probe_levels(e)[1:], start=2)]  # fmt: skip
            # a level with fewer finished seeds is left out (its knot is dropped, the curve stays)
            levels[e] = [(lv, rs) for lv, rs in more if sum(r is not None for r in rs) >= MIN_PROBE_SEEDS]
    # an effect that needs another is measured against that one's probe runs: without them, none
    conditional = {e: (NEEDS[e][0], setup.probe_step(NEEDS[e][0]), needs_power(setup, e))
                   for e in probes if e in NEEDS}  # fmt: skip
    for e, (need, _, _) in list(conditional.items()):
        if need not in probes:
            del probes[e], conditional[e]
            levels.pop(e, None)
            skip[e] = (need, f"{NEEDS[e][1]}; the probe runs of {need} stopped early")
    # its probe runs at the needed effect's higher levels, against that one's runs at each level
    conditional_levels = {}
    for e, (need, _, _) in conditional.items():
        ks = range(1, n_mean + 1)
        found = dict(levels.get(need, ()))
        rows = []
        for j, lv in enumerate(setup.probe_levels(need)[1:], start=2):
            runs, base = [curves[f"{e}_N{j}_s{k}"] for k in ks], [curves[f"{need}_L{j}_s{k}"] for k in ks]
            pairs = sum(r is not None and b is not None for r, b in zip(runs, base, strict=True))
            if lv in found and pairs >= MIN_PROBE_SEEDS:
                rows.append((lv, runs, base))
        if rows:
            conditional_levels[e] = rows
    return _base_model(setup, design_out, reference, probes, theta, punch_speed, skip, levels, conditional,
                       conditional_levels)  # fmt: skip


def analyse(setup: DiscrepancySetup, design_out: Path, measured_dir, analysis: dict, out: Path) -> dict:
    """Step 4: the verdict of the linearised DEM model into ``out/analysis.json``."""
    from calibration.discrepancy.workflow import run_discrepancy

    path = Path(out) / "analysis.json"
    if path.is_file():
        return json.loads(path.read_text())
    measured = _measured(measured_dir)
    model = _dem_model(setup, design_out, out, measured.punch_speed)
    verdict = run_discrepancy(model, measured, analysis["config"], analysis["seed"])
    names = list(model.theta_names)
    for key in ("theta_before", "theta_after"):
        th = verdict.get(key) or {}
        u = [th.get(n) for n in names]
        if all(v is not None for v in u):
            verdict[key + "_physical"] = model.physical(np.asarray(u, float))
    verdict["skipped_effects"] = [e for e in setup.effects if e not in model.probes]
    metas = {n: probe_dir(setup, design_out, out) / "probe" / f"{n}.json" for n in probe_names(setup)}
    verdict["probe_runs_stopped"] = {n: json.loads(m.read_text()).get("message", "")
                                     for n, m in metas.items() if _stopped(m)}  # fmt: skip
    _write_json(path, verdict)
    return verdict


def _stopped(meta: Path) -> bool:
    return meta.is_file() and json.loads(meta.read_text()).get("status") != "ok"


def confirm_names(setup: DiscrepancySetup) -> list[str]:
    return [f"s{k}" for k in range(1, setup.reference_seeds + 1)]


def _final_model(verdict: dict, setup: DiscrepancySetup) -> tuple[np.ndarray, dict]:
    names = [f"{p.name} (unit)" for p in setup.space]
    th = verdict["theta_after"] if verdict.get("effects") else verdict["theta_before"]
    theta = np.array([th[n] for n in names], float)
    effects = {e: float(np.clip(th[e], 0.0, EFFECTS[e].upper)) for e in verdict.get("effects") or []}
    return theta, effects


def confirm_point(setup: DiscrepancySetup, out: Path, name: str, log=None) -> dict:
    """Step 5: confirmation run ``name`` (``sK``) of the final model into ``out/confirm/``."""
    verdict = json.loads((Path(out) / "analysis.json").read_text())
    theta, effects = _final_model(verdict, setup)
    k = int(name[1:])
    return run_point(setup, Path(out) / "confirm" / f"{name}.nc", theta, effects, setup.seed + k, log=log)


def verdict(setup: DiscrepancySetup, measured_dir, analysis: dict, out: Path, design_out=None) -> dict:
    """Step 6: the analysis with the DEM confirmation into ``out/verdict.json``."""
    from calibration.dem_model import curveset
    from calibration.discrepancy.gap import closure, heldout_gap
    from calibration.discrepancy.observations import Layout

    out = Path(out)
    design_out = out if design_out is None else Path(design_out)
    path = out / "verdict.json"
    if path.is_file():
        return json.loads(path.read_text())
    res = json.loads((out / "analysis.json").read_text())
    measured = _measured(measured_dir)
    layout = Layout.from_measured(measured, res["config"]["layout"])
    y = np.asarray(res["vectors"]["y"], float)
    sd = np.asarray(res["vectors"]["sd"], float)
    # the analysis Sigma (correlated: a shift of the whole curve counts once); older files: its diagonal
    sigma = np.asarray(res["vectors"]["sigma"], float) if "sigma" in res["vectors"] else np.diag(sd**2)
    pdir = probe_dir(setup, design_out, out)
    ref = [load_curves(pdir / "probe" / f"ref_s{k[1:]}.nc") for k in confirm_names(setup)]
    conf = [load_curves(out / "confirm" / f"{k}.nc") for k in confirm_names(setup)]
    # the seeds where both the confirmation run and the reference run finished (common random
    # numbers: before and after on the same packings); two at least
    keep = [i for i, (r, c) in enumerate(zip(ref, conf, strict=True)) if r is not None and c is not None]
    block = {"runs": confirm_names(setup), "usable": len(keep),
             "compared": [confirm_names(setup)[i] for i in keep]}  # fmt: skip
    if len(keep) >= MIN_PROBE_SEEDS:
        ref, conf = [ref[i] for i in keep], [conf[i] for i in keep]
        m_before = layout.mean_vector(curveset(ref, measured.punch_speed))
        m_after = layout.mean_vector(curveset(conf, measured.punch_speed))
        before, after = heldout_gap(y, m_before, sigma, layout), heldout_gap(y, m_after, sigma, layout)
        gc = closure(before, after)
        block.update({"gap_before": before, "gap_after": after, "gap_closure": gc,
                      "m_before": m_before.tolist(), "m_after": m_after.tolist(),
                      "sigma": "the analysis Sigma, before and after"})  # fmt: skip
        theta, effects = _final_model(res, setup)
        x = setup.space.from_unit(theta)
        block["theta"] = {p.name: float(v) for p, v in zip(setup.space, x, strict=True)}
        block["effects"] = effects
        if res["decision"] == "named":
            block["confirmed"] = bool(_overall(after) <= _overall(before))
        else:
            block["confirmed"] = None
    res["confirmation"] = block
    _write_json(path, res)
    return res


def _overall(gap: dict) -> float:
    """The excess discrepancy D over every held-out entry of a :func:`heldout_gap` result."""
    return float(gap["all"]["overall"]["D"])


def _each(fn, setup: DiscrepancySetup, folder: Path, keys: list, log, jobs: int) -> None:
    """``fn(setup, folder, key, log)`` for every key, ``jobs`` at a time (each DEM run is its own
    ``python -m dem press`` process, so threads suffice here)."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=max(1, min(jobs, len(keys)))) as pool:
        list(pool.map(lambda key: fn(setup, folder, key, log), keys))


def run_all(setup_path, measured_dir, out, root: Path | None = None, design_out=None, log=None,
            jobs: int = 1) -> dict:  # fmt: skip
    """Every step in order (``tabletdem discrepancy``); resumes from the files in ``out``.
    ``design_out``: where the base-model design runs are (default ``out``; data sets analysed
    with one set-up can share them); ``jobs``: DEM runs at a time."""
    setup, analysis = load_setup(setup_path, root)
    out = Path(out)
    design_out = out if design_out is None else Path(design_out)
    _measured(measured_dir)  # a bad data set fails before any DEM run
    _each(design_point, setup, design_out, list(range(setup.n_design)), log, jobs)
    baseline(setup, design_out, measured_dir, analysis, out)
    _each(probe_point, setup, probe_dir(setup, design_out, out), probe_names(setup), log, jobs)
    analyse(setup, design_out, measured_dir, analysis, out)
    _each(confirm_point, setup, out, confirm_names(setup), log, jobs)
    return verdict(setup, measured_dir, analysis, out, design_out)


def _num(x) -> float:
    return float("nan") if x is None else float(x)


def _table(verdicts: dict, cases: list, section: str, rows: list, key: str) -> list:
    """``[[verdict[section][row][key] for row] for case]`` as floats (NaN where missing)."""
    return [[_num((verdicts[c].get(section, {}).get(r) or {}).get(key)) for r in rows] for c in cases]


def _gap_d(v: dict, when: str, dem: bool) -> float:
    g = (v.get("confirmation") or {}).get(f"gap_{when}") if dem else v.get(f"gap_{when}")
    return _num(((g or {}).get("all") or {}).get("overall", {}).get("D"))


def verdict_dataset(verdicts: dict):
    """The ``disc_*`` variables of the collected dataset (an ``xarray.Dataset``) from ``{case:
    verdict.json dict}``: per case the decision, effect, strength with its interval, the
    held-out excess discrepancy before and after (linearised model and DEM confirmation); per
    case and candidate the screening table; per case and segment the discrepancy map."""
    import xarray as xr

    cases = list(verdicts)
    cands = list(dict.fromkeys(k for v in verdicts.values() for k in v.get("candidates", {})))
    segs = list(dict.fromkeys(s for v in verdicts.values() for s in v.get("discrepancy_map", {})))
    ds = xr.Dataset(coords={"dcase": cases, "candidate": cands, "dsegment": segs})
    ds["dcase"].attrs["long_name"] = "discrepancy case (a measured data set)"
    ds["candidate"].attrs["long_name"] = "candidate missing effect"
    ds["dsegment"].attrs["long_name"] = ("curve segment (S1-S3 loading, S4 unloading, S5 strength, "
                                         "S5v strength scatter, S6 transmission ratio)")  # fmt: skip
    one = [verdicts[c] for c in cases]
    ds["disc_decision"] = ("dcase", [v["decision"] for v in one], {"long_name": "discrepancy decision"})
    ds["disc_effect"] = ("dcase", [v.get("effect") or "" for v in one], {"long_name": "named effect"})
    ds["disc_effects"] = ("dcase", [" + ".join(v.get("effects") or []) for v in one],
                          {"long_name": "every added effect in the order named (adhesion only after "
                                        "plasticity)"})  # fmt: skip
    for key in ("value", "low", "high"):
        name = "disc_strength" + ("" if key == "value" else f"_{key}")
        ds[name] = ("dcase", [_num((v.get("strength") or {}).get(key)) for v in one],
                    {"units": "1", "long_name": f"named effect's strength ({key}; in the effect's units, "
                                                "calibration/effects.py)"})  # fmt: skip
    for key in ("value", "low", "high"):  # screening.attenuation_corrected
        ds[f"disc_strength_noise_aware{'' if key == 'value' else f'_{key}'}"] = (
            "dcase", [_num(((v.get("strength") or {}).get("noise_aware") or {}).get(key)) for v in one],
            {"units": "1", "long_name": f"named effect's strength corrected for its fingerprint's noise "
                                        f"({key}; NaN: undetermined, or nothing named; in the effect's "
                                        "units)"})  # fmt: skip
    for dem, label in ((False, "linearised DEM model"), (True, "DEM runs")):
        for when in ("before", "after"):
            ds[f"disc_{'dem_' if dem else ''}gap_{when}"] = (
                "dcase", [_gap_d(v, when, dem) for v in one],
                {"units": "1", "long_name": f"held-out excess discrepancy D, {when} ({label})"})  # fmt: skip
    conf = [{True: 1, False: 0}.get((v.get("confirmation") or {}).get("confirmed"), -1) for v in one]
    ds["disc_confirmed"] = ("dcase", conf, {"units": "1", "long_name": "DEM runs confirm the closed gap "
                                            "(1 yes, 0 no, -1 nothing named)"})  # fmt: skip
    for key, long in (("score", "score t_k"), ("identifiability", "identifiability iota_k"),
                      ("LR", "likelihood ratio of the extended fit"), ("p_value", "p-value of the LR"),
                      ("mde", "minimum detectable strength (in the effect's units)"),
                      ("mde_noise_aware", "minimum detectable strength net of the fingerprint noise "
                                          "(in the effect's units)"),
                      ("mde_bootstrap", "strength at which D0's score term fires with the set power under "
                                        "the bootstrap null (in the effect's units)"),
                      ("fingerprint_snr", "fingerprint signal/noise |F|^2 / nu")):  # fmt: skip
        data = _table(verdicts, cases, "candidates", cands, key)
        attrs = {"units": "1", "long_name": long}
        ds[f"disc_candidate_{key.lower()}"] = (("dcase", "candidate"), data, attrs)
    for j, side in enumerate(("low", "high")):
        data = [[_num(((v["candidates"].get(k) or {}).get("detectable_range") or [None, None])[j])
                 for k in cands] for v in one]  # fmt: skip
        ds[f"disc_candidate_detectable_{side}"] = (
            ("dcase", "candidate"), data,
            {"units": "1", "long_name": f"{side} end of the strengths in range whose expected score reaches "
                                        "the plain MDE's (in the effect's units)"})  # fmt: skip
    testable = [[int(bool((v["candidates"].get(k) or {}).get("testable"))) for k in cands] for v in one]
    ds["disc_candidate_testable"] = (("dcase", "candidate"), testable,
                                     {"units": "1", "long_name": "testable (1/0)"})  # fmt: skip
    for key, long in (("chi2_per_n", "whitened chi2 / n of the base fit"), ("p", "bootstrap p-value")):
        data = _table(verdicts, cases, "discrepancy_map", segs, key)
        ds[f"disc_segment_{key}"] = (("dcase", "dsegment"), data, {"units": "1", "long_name": long})
    return ds
