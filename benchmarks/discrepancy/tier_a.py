"""Tier-A benchmark matrix of the discrepancy workflow (§5.2 of docs: shared/discrepancy.md).

Hidden effect in {none, the 5 library effects, solid_compressibility, machine_compliance (out of
library), rate (untestable: single-speed data)} x strength {1x, 3x the MDE at realistic noise}
x noise {0.5, 1, 2} x seeds.  The MDE of each effect (and an "MDE-equivalent" for out-of-library
and untestable effects, treating them as testable candidates) comes from a pilot null data set
at noise 1.  Defaults (3 seeds per effect cell, 20 per noise level for none, B = 200) run in
about 10 min on one core; ``--seeds`` / ``--none-seeds`` scale up.

    PYTHONPATH=. python benchmarks/discrepancy/tier_a.py [--seeds 3] [--none-seeds 20] [--B 200]

Writes ``benchmarks/out/discrepancy_tier_a.csv`` (one row per run) and ``..._summary.json``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
from scipy.stats import kstest

from calibration.discrepancy.model import Candidate
from calibration.discrepancy.toy_model import CANDIDATES, ToyCompaction, synthesize
from calibration.discrepancy.workflow import run_discrepancy

LIBRARY = ["wall_friction", "rolling_resistance", "adhesion", "plasticity", "bond_strength_scatter"]
OUT_OF_LIBRARY = ["solid_compressibility", "machine_compliance"]
UNTESTABLE = ["rate"]
NOISES = (0.5, 1.0, 2.0)
STRENGTHS = (1.0, 3.0)


def pilot_mde(B: int = 60) -> dict:
    """MDE (candidate units) of every hidden effect at noise 1 from a null data set (seed 0)."""
    extra = [Candidate(n, "1/Pa", 1e-9, 1e-11, (), "mean", "pilot only") for n in OUT_OF_LIBRARY]
    lib = [
        Candidate(c.name, c.units, c.upper, c.probe, (), c.kind) if c.name == "rate" else c
        for c in CANDIDATES
    ]
    v = run_discrepancy(
        ToyCompaction(candidates=lib + extra),
        synthesize({}, seed=0),
        {"bootstrap": {"B": B}, "decision": {"iota_min": 0.0}},
        0,
    )
    return {k: c["mde"] for k, c in v["candidates"].items()}


def outcome(v: dict) -> str:
    return f"named:{v['effect']}" if v["decision"] == "named" else v["decision"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds per effect cell (default 3)")
    ap.add_argument("--none-seeds", type=int, default=20, help="seeds per noise level for none (default 20)")
    ap.add_argument("--B", type=int, default=200, help="bootstrap draws (default 200)")
    ap.add_argument("--out", default="benchmarks/out", help="output folder")
    ap.add_argument("--adequacy-alpha", type=float, default=None,
                    help="decision.adequacy_alpha (rule f; 0 turns it off; default the workflow's)")
    ap.add_argument("--correlation", default=None, help="noise.correlation (default the workflow's)")
    a = ap.parse_args(argv)
    t0 = time.time()
    mde = pilot_mde()
    print("MDE at noise 1:", {k: f"{v:.3g}" for k, v in mde.items()}, flush=True)
    cfg = {"bootstrap": {"B": a.B}}
    if a.adequacy_alpha is not None:
        cfg["decision"] = {"adequacy_alpha": a.adequacy_alpha}
    if a.correlation is not None:
        cfg["noise"] = {"correlation": a.correlation}
    cells = [("none", 0.0, nz, s) for nz in NOISES for s in range(a.none_seeds)]
    cells += [
        (e, m, nz, s)
        for e in LIBRARY + OUT_OF_LIBRARY + UNTESTABLE
        for m in STRENGTHS
        for nz in NOISES
        for s in range(a.seeds)
    ]
    rows = []
    for i, (e, m, nz, s) in enumerate(cells):
        seed = (
            10_000 * (1 + NOISES.index(nz)) + 1000 * int(m) + s + (0 if e == "none" else 100 * (1 + len(e)))
        )
        phi = {} if e == "none" else {e: m * mde[e]}
        data = synthesize(phi, seed=seed, noise=nz)
        t = time.time()
        v = run_discrepancy(ToyCompaction(tablet_cv=0.07 * nz), data, cfg, seed=seed)
        cl = (v["gap_closure"].get("all") or {}).get("overall")
        cb = (v["gap_closure"].get("block") or {}).get("overall")
        cc = (v["gap_closure"].get("condition") or {}).get("overall")
        it = v["iterations"][0]
        rows.append(
            {
                "effect": e,
                "strength_x_mde": m,
                "phi": phi.get(e, 0.0),
                "noise": nz,
                "seed": seed,
                "decision": v["decision"],
                "named": v["effect"] or "",
                "outcome": outcome(v),
                "effects": "+".join(v["effects"]),
                "alternatives": "+".join(v["alternatives"]),
                "p_chi2": it["p_chi2"],
                "p_max_segment": it["p_max_segment"],
                "closure_all": cl,
                "closure_block": cb,
                "closure_condition": cc,
                "phi_hat": (v["strength"] or {}).get("value"),
                "seconds": time.time() - t,
            }
        )
        if (i + 1) % 20 == 0:
            print(f"{i + 1}/{len(cells)} runs, {time.time() - t0:.0f} s", flush=True)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "discrepancy_tier_a.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = summarise(rows, mde)
    summary.update(seconds=time.time() - t0, seeds=a.seeds, none_seeds=a.none_seeds, B=a.B)
    (out / "discrepancy_tier_a_summary.json").write_text(json.dumps(summary, indent=1))
    report(summary)
    return 0


def _rate(xs) -> float | None:
    xs = list(xs)
    return float(np.mean(xs)) if xs else None


def summarise(rows: list[dict], mde: dict) -> dict:
    by = defaultdict(list)
    for r in rows:
        by[(r["effect"], r["strength_x_mde"], r["noise"])].append(r)
    cells = {}
    for (e, m, nz), rs in sorted(by.items()):
        key = f"{e}|{m:g}x|noise{nz:g}"
        named = [r for r in rs if r["decision"] == "named"]
        c = {"n": len(rs), "outcomes": dict(Counter(r["outcome"] for r in rs))}
        if e == "none":
            c["FPR_name"] = _rate(r["decision"] == "named" for r in rs)
            c["FPR_detect"] = _rate(r["decision"] != "none" for r in rs)
            c["ks_p_chi2_uniform"] = float(kstest([r["p_chi2"] for r in rs], "uniform").pvalue)
        else:
            correct = [r for r in named if r["named"] == e]
            c["accuracy"] = _rate(r["named"] == e and r["decision"] == "named" for r in rs)
            c["wrong_confident_name"] = _rate(r["decision"] == "named" and r["named"] != e for r in rs)
            clo = [r["closure_all"] for r in correct if r["closure_all"] is not None]
            c["median_gap_closure_when_correct"] = float(np.median(clo)) if clo else None
            c["gap_grows"] = _rate(x < 0 for x in clo) if clo else None
            if e in UNTESTABLE:
                c["untestable_rate"] = _rate(r["decision"] == "untestable" for r in rs)
            if e in OUT_OF_LIBRARY:
                c["unexplained_or_ambiguous"] = _rate(
                    r["decision"] in ("unexplained", "ambiguous") for r in rs
                )
        cells[key] = c
    lib3 = [r for r in rows if r["effect"] in LIBRARY and r["strength_x_mde"] == 3.0]
    head = {}
    for nz in NOISES:
        rs = [r for r in lib3 if r["noise"] == nz]
        none = [r for r in rows if r["effect"] == "none" and r["noise"] == nz]
        clo = [
            r["closure_all"]
            for r in rows
            if r["effect"] in LIBRARY
            and r["noise"] == nz
            and r["decision"] == "named"
            and r["named"] == r["effect"]
            and r["closure_all"] is not None
        ]
        head[f"noise{nz:g}"] = {
            "accuracy_3x_library": _rate(r["named"] == r["effect"] for r in rs),
            "FPR_name_none": _rate(r["decision"] == "named" for r in none),
            "FPR_detect_none": _rate(r["decision"] != "none" for r in none),
            "wrong_confident_name_all_effect_cells": _rate(
                r["decision"] == "named" and r["named"] != r["effect"]
                for r in rows
                if r["effect"] != "none" and r["noise"] == nz
            ),
            "median_gap_closure_correct_named": float(np.median(clo)) if clo else None,
        }
    labels = sorted({r["outcome"] for r in rows})
    truths = ["none"] + LIBRARY + OUT_OF_LIBRARY + UNTESTABLE
    confusion = {
        t: {lab: sum(1 for r in rows if r["effect"] == t and r["outcome"] == lab) for lab in labels}
        for t in truths
    }
    return {"mde_noise1": mde, "headline": head, "cells": cells, "confusion": confusion, "labels": labels}


def report(s: dict) -> None:
    print("\nheadline per noise level")
    for k, h in s["headline"].items():
        print(f"  {k}: " + ", ".join(f"{a}={'-' if b is None else f'{b:.3f}'}" for a, b in h.items()))
    print("\ncells")
    for k, c in s["cells"].items():
        rest = {
            a: (round(b, 3) if isinstance(b, float) else b) for a, b in c.items() if a not in ("outcomes",)
        }
        print(f"  {k:45s} {rest}  {c['outcomes']}")
    print("\nconfusion (rows: hidden effect, columns: outcome; all strengths and noise levels)")
    labs = s["labels"]
    short = [lab.replace("named:", "")[:10] for lab in labs]
    print(" " * 24 + " ".join(f"{x:>10s}" for x in short))
    for t, row in s["confusion"].items():
        print(f"  {t:22s}" + " ".join(f"{row[lab]:10d}" for lab in labs))
    print(
        f"\n{s['seconds']:.0f} s, seeds {s['seeds']} per effect cell, {s['none_seeds']} per noise for none, "
        f"B {s['B']}"
    )
    sys.stdout.flush()


if __name__ == "__main__":
    raise SystemExit(main())
