"""Does a candidate's fingerprint predict the effect in the data, and is it linear in the strength?

Two diagnostics of the linearised DEM model (calibration/dem_model.py) on a finished Tier-B work
folder (``tier_b.py --work``; the model runs of ``probe_at: centre``):

- **transfer**: for each hidden-effect cell, the data's effect (its mean layout vector minus the
  no-effect cell's of the same data seed, same packings) regressed on the model's prediction
  ``phi x fingerprint`` (``probe (phi/probe)^2 x fingerprint`` for a variance effect), weighted by
  the replicate variance of the two means: ``b = 1`` when the fingerprint is the data's effect;
  overall and per segment, with the predicted signal in standard errors;
- **linearity** (``--linearity NAME=VALUE ...``): probe runs of the model at ``VALUE`` (seeds
  ``1..--linearity-seeds``, into ``WORK/linearity``; they resume), and the same regression of their
  response on the fingerprint's extrapolation from the probe step.

    PYTHONPATH=. python benchmarks/discrepancy/fingerprint_transfer.py --work /tmp/tb/work \\
        --cells wall_friction=0.4 rolling_resistance=0.5 --linearity rolling_resistance=0.5

Prints one line per cell; SI units inside, b is dimensionless.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from calibration.dem_model import curveset  # noqa: E402
from calibration.discrepancy.observations import Layout, read_curveset  # noqa: E402
from calibration.discrepancy.workflow import resolve_config  # noqa: E402
from calibration.discrepancy_runs import load_curves  # noqa: E402
from calibration.effects import EFFECTS  # noqa: E402
from calibration.pipeline import discrepancy_stage as stage  # noqa: E402


def regression(d_obs: np.ndarray, d_pred: np.ndarray, var: np.ndarray, layout: Layout) -> tuple:
    """``(b, |pred|/se, {segment: b})``: weighted least squares of ``d_obs`` on ``d_pred`` over the
    layout's training entries (weights 1/var)."""
    ok = np.isfinite(d_obs) & np.isfinite(d_pred) & np.isfinite(var) & (var > 0) & layout.train
    w = np.where(ok, 1.0 / np.where(ok, var, 1.0), 0.0)

    def fit(m):
        den = float(np.sum(w[m] * d_pred[m] ** 2))
        return float(np.sum(w[m] * d_obs[m] * d_pred[m]) / den) if den > 0 else float("nan")

    per = {s: fit(ok & (layout.segment == s)) for s in dict.fromkeys(layout.segment.tolist())}
    return fit(ok), float(np.sqrt(np.sum(w[ok] * d_pred[ok] ** 2))), per


def _scale(effect: str, value: float, step: float) -> float:
    return value / step if EFFECTS[effect].kind == "mean" else (value / step) ** 2


def _line(label: str, b: float, snr: float, per: dict) -> str:
    segs = "; ".join(f"{s} {v:+.2f}" for s, v in per.items() if np.isfinite(v))
    return f"{label} | b {b:+.2f} (predicted signal {snr:.1f} se) | {segs}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--setup", default="config/discrepancy/tiny.yaml")
    ap.add_argument("--work", required=True, help="tier_b.py work folder (data/, model/)")
    ap.add_argument("--cells", nargs="+", default=[], help="NAME=VALUE data cells")
    ap.add_argument("--seeds", nargs="+", type=int, default=[11, 12, 13, 14])
    ap.add_argument("--noise", type=float, default=1.0)
    ap.add_argument("--reference-seeds", type=int, default=6)
    ap.add_argument("--linearity", nargs="+", default=[], help="NAME=VALUE model probe strengths")
    ap.add_argument("--linearity-seeds", type=int, default=3)
    args = ap.parse_args(argv)
    work = Path(args.work)
    setup, analysis = stage.load_setup(ROOT / args.setup, ROOT)
    setup = dataclasses.replace(setup, probe_at="centre", reference_seeds=args.reference_seeds)
    cfg = resolve_config(analysis["config"])
    model = stage._dem_model(setup, work / "model", work, None)
    tag = f"n{args.noise:g}"
    layouts = {}
    for cell in args.cells:
        name, _, value = cell.partition("=")
        phi = float(value)
        for s in args.seeds:
            none = read_curveset(work / "data" / f"none_{tag}_s{s}")
            eff = read_curveset(work / "data" / f"{name}_{value}_{tag}_s{s}")
            lay = layouts.setdefault(s, Layout.from_measured(none, cfg["layout"]))
            vn, ve = lay.vectors(none), lay.vectors(eff)
            var = vn.var(0, ddof=1) / len(vn) + ve.var(0, ddof=1) / len(ve)
            fixed = ~np.isnan(lay.fixed_variance)
            var[fixed] = 2.0 * lay.fixed_variance[fixed]
            step = model.probe_steps[name]
            pred = model._parts(lay)["prints"][name] * step * _scale(name, phi, step)
            b, snr, per = regression(ve.mean(0) - vn.mean(0), pred, var, lay)
            print(_line(f"transfer {name}={value} seed {s}", b, snr, per), flush=True)
    for item in args.linearity:
        name, _, value = item.partition("=")
        big = float(value)
        lin = dataclasses.replace(setup, probe={**setup.probe, name: big})
        seeds = range(1, args.linearity_seeds + 1)
        for k in seeds:
            stage.probe_point(lin, work / "linearity" / name, f"{name}_s{k}")
        ref = [load_curves(work / "model" / "probe" / f"ref_s{k}.nc") for k in seeds]
        lo = [load_curves(work / "model" / "probe" / f"{name}_s{k}.nc") for k in seeds]
        hi = [load_curves(work / "linearity" / name / "probe" / f"{name}_s{k}.nc") for k in seeds]
        none = read_curveset(work / "data" / f"none_{tag}_s{args.seeds[0]}")
        lay = layouts.get(args.seeds[0]) or Layout.from_measured(none, cfg["layout"])
        var = lay.vectors(none).var(0, ddof=1) / 3.0
        fixed = ~np.isnan(lay.fixed_variance)
        var[fixed] = lay.fixed_variance[fixed]
        vr, vl, vh = (lay.mean_vector(curveset(x)) for x in (ref, lo, hi))
        step = model.probe_steps[name]
        b, snr, per = regression(vh - vr, (vl - vr) * _scale(name, big, step), var, lay)
        print(_line(f"linearity {name}: {big:g} against the extrapolation from {step:g}", b, snr, per))
    return 0


if __name__ == "__main__":
    sys.exit(main())
