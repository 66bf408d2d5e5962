"""Tier-B discrepancy benchmark: the workflow on data from the real DEM engine.

For every cell (hidden effect and strength, noise level, seed) it makes a measured data set with
``calibration.synthesize.synthesize`` (finer primaries and other packing seeds than the model
runs) and runs the discrepancy workflow of a set-up on it (``calibration.pipeline
.discrepancy_stage``: base-model design, reference and probe runs, analysis; the confirmation
runs only with ``--confirm``).  Cells share the base-model design runs; with ``probe_at:
centre`` they share the probes too.  Prints the confusion table, the false-name rate on
no-effect data and the held-out gap closure, and writes ``benchmarks/out/discrepancy_tier_b.json``.

    PYTHONPATH=. python benchmarks/discrepancy/tier_b.py --setup config/discrepancy/micro.yaml \\
        --cells none wall_friction=0.4 plasticity=0.5 --seeds 11 12 --finer 2.3e-5

A cell may hide two effects (``plasticity=0.8,adhesion=0.6``: adhesion acts only on plastic
contacts, so it can be named only after plasticity); ``exact_set_in_library`` counts the cells
where the named effects are exactly the hidden ones.

Every DEM run stays in ``--work`` (default ``benchmarks/out/tier_b``), so a rerun resumes.
Cost: one cell is ``replicates`` data runs plus the analysis; at the micro scale about 25 s
per run on one core, at the tiny scale about 45 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from calibration.effects import EFFECTS, parse_effects  # noqa: E402
from calibration.pipeline import discrepancy_stage as stage  # noqa: E402
from calibration.synthesize import synthesize  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setup", default="config/discrepancy/micro.yaml")
    ap.add_argument("--cells", nargs="+", default=["none", "wall_friction=0.4"],
                    help="hidden effects: 'none' or NAME=VALUE[,NAME=VALUE]")  # fmt: skip
    ap.add_argument("--seeds", nargs="+", type=int, default=[11])
    ap.add_argument("--noise", nargs="+", type=float, default=[1.0])
    ap.add_argument("--replicates", type=int, default=3)
    ap.add_argument("--finer", type=float, default=2.3e-5, help="primary radius of the data runs [m]")
    ap.add_argument("--confirm", action="store_true", help="also run the confirmation DEM runs")
    ap.add_argument("--work", default="benchmarks/out/tier_b")
    ap.add_argument("--out", default="benchmarks/out/discrepancy_tier_b.json", help="summary JSON")
    ap.add_argument("--probe-at", choices=("fit", "centre"), default=None,
                    help="override the setup's probe_at ('centre': probes shared by every cell)")
    ap.add_argument("--reference-seeds", type=int, default=None,
                    help="override the setup's reference_seeds (probe seeds of mean effects follow)")
    args = ap.parse_args(argv)
    if (args.probe_at or args.reference_seeds) and args.confirm:
        ap.error("--probe-at / --reference-seeds apply to the analysis runs only; with --confirm set "
                 "them in --setup")
    setup, analysis = stage.load_setup(ROOT / args.setup, ROOT)
    if args.probe_at:
        setup = dataclasses.replace(setup, probe_at=args.probe_at)
    if args.reference_seeds:
        setup = dataclasses.replace(setup, reference_seeds=args.reference_seeds)
    work = ROOT / args.work
    model = work / "model"
    rows = []
    for cell in args.cells:
        effects = {} if cell == "none" else parse_effects(cell.split(","))
        for noise in args.noise:
            for seed in args.seeds:
                name = f"{cell.replace('=', '_').replace(',', '+')}_n{noise:g}_s{seed}"
                data, out = work / "data" / name, work / "cases" / name
                t0 = time.perf_counter()
                try:
                    finer = {**setup.overrides, "particles.primary_radius": args.finer}
                    synthesize(setup.template, data, effects, seed=seed, noise=noise,
                               replicates=args.replicates, overrides=finer)  # fmt: skip
                except RuntimeError as e:  # a data run that stopped (e.g. overlap guard): no cell
                    rows.append({"cell": cell, "hidden": sorted(effects) or ["none"], "noise": noise,
                                 "seed": seed, "decision": "data_failed", "effect": None, "strength": None,
                                 "gap_closure": None, "wall_s": time.perf_counter() - t0,
                                 "message": str(e)})  # fmt: skip
                    print(f"{name}: data run failed: {e}", flush=True)
                    continue
                if args.confirm:
                    v = stage.run_all(ROOT / args.setup, data, out, root=ROOT, design_out=model)
                else:
                    for i in range(setup.n_design):
                        stage.design_point(setup, model, i)
                    stage.baseline(setup, model, data, analysis, out)
                    for probe in stage.probe_names(setup):
                        stage.probe_point(setup, stage.probe_dir(setup, model, out), probe)
                    v = stage.analyse(setup, model, data, analysis, out)
                gc = ((v.get("gap_closure") or {}).get("all") or {}).get("overall")
                rows.append({"cell": cell, "hidden": sorted(effects) or ["none"], "noise": noise,
                             "seed": seed, "decision": v["decision"], "effect": v["effect"],
                             "effects": list(v.get("effects") or []),
                             "strength": (v.get("strength") or {}).get("value"), "gap_closure": gc,
                             "wall_s": time.perf_counter() - t0, **_hidden_mde(v, effects)})  # fmt: skip
                print(f"{name}: {v['decision']} {v['effect'] or ''} closure {gc}", flush=True)
    failed = [r for r in rows if r["decision"] == "data_failed"]
    done = [r for r in rows if r["decision"] != "data_failed"]
    library = set(setup.effects)
    none = [r for r in done if r["cell"] == "none"]
    inlib = [r for r in done if r["cell"] != "none" and set(r["hidden"]) <= library]
    outlib = [r for r in done if r["cell"] != "none" and not set(r["hidden"]) <= library]
    right = [r for r in inlib if r["effect"] in r["hidden"]]
    # "well above the minimum detectable strength" (the target): hidden >= 2 x the MDE
    # the analysis estimated for it, plain and net of the fingerprint noise
    above = [r for r in inlib if _above(r, "mde")]
    above_na = [r for r in inlib if _above(r, "mde_noise_aware")]
    above_bs = [r for r in inlib if _above(r, "mde_bootstrap")]
    above_bs1 = [r for r in inlib if _above(r, "mde_bootstrap", 1.0)]
    wrong = [r for r in done if r["effect"] is not None and r["effect"] not in r["hidden"]]
    closures = [r["gap_closure"] for r in right if r["gap_closure"] is not None]

    def rate(part, hit):
        return sum(map(hit, part)) / len(part) if part else None

    summary = {
        "cells": len(rows),
        "data_runs_failed": len(failed),
        "library": sorted(library),
        "false_name_rate_none": rate(none, lambda r: r["effect"] is not None),
        "alarm_rate_none": rate(none, lambda r: r["decision"] != "none"),
        "accuracy_in_library": rate(inlib, lambda r: r["effect"] in r["hidden"]),
        # every hidden effect named and nothing else (cells that hide two, e.g. plasticity and
        # adhesion, which can only be named after plasticity)
        "exact_set_in_library": rate(inlib, lambda r: sorted(r.get("effects") or []) == r["hidden"]),
        "cells_above_2x_mde": len(above),
        "accuracy_above_2x_mde": rate(above, lambda r: r["effect"] in r["hidden"]),
        "cells_above_2x_noise_aware_mde": len(above_na),
        "accuracy_above_2x_noise_aware_mde": rate(above_na, lambda r: r["effect"] in r["hidden"]),
        "cells_above_1x_bootstrap_mde": len(above_bs1),
        "detected_above_1x_bootstrap_mde": rate(above_bs1, lambda r: r["decision"] != "none"),
        "cells_above_2x_bootstrap_mde": len(above_bs),
        "accuracy_above_2x_bootstrap_mde": rate(above_bs, lambda r: r["effect"] in r["hidden"]),
        "wrong_name_rate_outside_library": rate(outlib, lambda r: r["effect"] is not None),
        "wrong_names": len(wrong),
        "median_gap_closure_named": statistics.median(closures) if closures else None,
        "confusion": {
            c: {d: sum(1 for r in done if r["cell"] == c and (r["effect"] or r["decision"]) == d)
                for d in sorted({(r["effect"] or r["decision"]) for r in done if r["cell"] == c})}
            for c in dict.fromkeys(r["cell"] for r in done)
        },  # fmt: skip
    }
    print("\n| cell | noise | seed | decision | effect | strength | closure | MDE | noise-aware MDE | "
          "bootstrap MDE | snr |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        keys = ("strength", "mde", "mde_noise_aware", "mde_bootstrap", "snr")
        st, md, mn, mb, sn = (None if r.get(k) is None else round(r[k], 3) for k in keys)
        print(f"| {r['cell']} | {r['noise']:g} | {r['seed']} | {r['decision']} | {r['effect'] or ''} | "
              f"{st} | {r['gap_closure']} | {md} | {mn} | {mb} | {sn} |")  # fmt: skip
    print(json.dumps(summary, indent=1))
    out = ROOT / args.out
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "summary": summary}, indent=1))
    return 0


def _hidden_mde(verdict: dict, effects: dict) -> dict:
    """The analysis's MDEs (plain, noise-aware, bootstrap) and fingerprint snr of the one hidden
    effect, with its kind, the response g at the hidden strength and the g each MDE needs."""
    if len(effects) != 1:
        return {}
    (name, value), = effects.items()
    c = (verdict.get("candidates") or {}).get(name) or {}
    curve = c.get("response_curve")
    g = float(np.interp(value, curve["phi"], curve["g"])) if curve and value <= curve["phi"][-1] else None
    return {"hidden_strength": value, "mde": c.get("mde"), "mde_noise_aware": c.get("mde_noise_aware"),
            "mde_bootstrap": c.get("mde_bootstrap"), "g_hidden": g, "targets": c.get("signal_targets") or {},
            "kind": EFFECTS[name].kind, "detectable_range": c.get("detectable_range"),
            "snr": c.get("fingerprint_snr"), "testable": c.get("testable")}  # fmt: skip


def _above(row: dict, key: str, factor: float = 2.0) -> bool:
    """"Well above the MDE": the expected signal at the hidden strength is what the kind's law
    (linear; quadratic for a variance effect) gives at ``factor`` x the MDE: ``g(hidden) >=
    factor (or factor^2) x`` the MDE's target g.  The same as ``hidden >= factor x MDE`` for a
    response that follows the law; for one that rises and falls back (rolling resistance at the
    tiny scale) a strength past the peak is not counted as above.  Without a curve: strengths."""
    m, h = row.get(key), row.get("hidden_strength")
    if m is None or h is None:
        return False
    target = (row.get("targets") or {}).get(key)
    if row.get("g_hidden") is not None and target is not None:
        return row["g_hidden"] >= (factor if row.get("kind") == "mean" else factor**2) * target
    return h >= factor * m


if __name__ == "__main__":
    sys.exit(main())
