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
  response on the fingerprint's extrapolation from the probe step;
- **conditional power** (``--conditional LEVEL``): an effect that acts only with another one
  (adhesion with plasticity, ``calibration.discrepancy_runs.NEEDS``) is probed with the needed
  effect at its probe step l and again at ``LEVEL`` (seeds ``1..--linearity-seeds``, into
  ``WORK/conditional``), each differenced with the needed effect's run alone at the same level
  and seed.  The model scales the response as (LEVEL / l)^e (``needs_power``); b = 1 when it
  does, and the free fit's exponent is printed with a bootstrap interval over the seeds.

    PYTHONPATH=. python benchmarks/discrepancy/fingerprint_transfer.py --work /tmp/tb/work \\
        --cells wall_friction=0.4 rolling_resistance=0.5 --linearity rolling_resistance=0.5
    PYTHONPATH=. python benchmarks/discrepancy/fingerprint_transfer.py --work /tmp/adh \\
        --setup config/discrepancy/tiny_adhesion.yaml --reference-seeds 4 --linearity-seeds 4 \\
        --layout-data tests/data/discrepancy/tiny_plasticity_adhesion --conditional 0.85

(``--conditional`` alone needs no ``WORK/model``; its runs go to ``WORK/conditional``.)

Prints one line per cell; SI units inside, b is dimensionless.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from calibration.dem_model import curveset  # noqa: E402
from calibration.discrepancy.observations import Layout, read_curveset  # noqa: E402
from calibration.discrepancy.workflow import resolve_config  # noqa: E402
from calibration.discrepancy_runs import NEEDS, load_curves, needs_power  # noqa: E402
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
    ap.add_argument("--conditional", type=float, nargs="+", default=[],
                    help="levels of the needed effect for the conditional power law")
    ap.add_argument("--layout-data", help="data folder that sets the layout (default: the first "
                                          "seed's no-effect cell in WORK/data)")  # fmt: skip
    args = ap.parse_args(argv)
    work = Path(args.work)
    setup, analysis = stage.load_setup(ROOT / args.setup, ROOT)
    setup = dataclasses.replace(setup, probe_at="centre", reference_seeds=args.reference_seeds)
    cfg = resolve_config(analysis["config"])
    model = stage._dem_model(setup, work / "model", work, None) if args.cells or args.linearity else None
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
    for level in args.conditional:
        lay_data = Path(args.layout_data or work / "data" / f"none_{tag}_s{args.seeds[0]}")
        for effect, (need, _) in NEEDS.items():
            if effect not in setup.effects:
                continue
            with warnings.catch_warnings():  # nan statistics of entries no run gives
                warnings.simplefilter("ignore", RuntimeWarning)
                conditional_power(setup, work / "conditional", effect, need, level,
                                  range(1, args.linearity_seeds + 1), lay_data, cfg["layout"])  # fmt: skip
    return 0


def _pair_rows(setup, folder: Path, effect: str, need: str, level: float, seeds, lay) -> np.ndarray:
    """Per-seed layout vectors ``(n, n_obs)`` of the effect's probe run minus the needed effect's
    run alone, both with the needed effect at ``level`` (runs into ``folder``; they resume)."""
    at = dataclasses.replace(setup, probe={**setup.probe, need: level})
    rows = []
    for k in seeds:
        pair = []
        for name in (f"{effect}_s{k}", f"{need}_s{k}"):
            status = stage.probe_point(at, folder, name)
            ok = status.get("exit_code") == 0
            pair.append(load_curves(folder / "probe" / f"{name}.nc") if ok else None)
        if any(c is None for c in pair):
            print(f"conditional {effect} at {need} {level:g}, seed {k}: a run stopped; left out", flush=True)
            rows.append(np.full(lay.n_obs, np.nan))
            continue
        rows.append(lay.mean_vector(curveset([pair[0]])) - lay.mean_vector(curveset([pair[1]])))
    return np.array(rows)


def conditional_power(setup, work: Path, effect: str, need: str, level: float, seeds, lay_data: Path,
                      layout_cfg: dict, n_boot: int = 2000) -> dict:  # fmt: skip
    """b of the effect's response at ``level`` of the needed effect on its response at the probe
    step scaled by (level / step)^e, and the exponent of the free fit with a bootstrap interval
    over the seeds (module docstring)."""
    lay = Layout.from_measured(read_curveset(lay_data), layout_cfg)
    step, e = setup.probe_step(need), needs_power(setup, effect)
    lo = _pair_rows(setup, work / f"{need}_{step:g}", effect, need, step, seeds, lay)
    hi = _pair_rows(setup, work / f"{need}_{level:g}", effect, need, level, seeds, lay)
    keep = ~np.isnan(lo).all(1) & ~np.isnan(hi).all(1)  # the seeds that finished at both levels
    lo, hi = lo[keep], hi[keep]
    n = len(lo)
    if n < 2:
        print(f"conditional {effect}: fewer than two seeds finished at both levels", flush=True)
        return {}
    var = np.nanvar(hi, 0, ddof=1) / n + (level / step) ** (2 * e) * np.nanvar(lo, 0, ddof=1) / n
    scale = (level / step) ** e
    b, snr, per = regression(np.nanmean(hi, 0), np.nanmean(lo, 0) * scale, var, lay)
    print(_line(f"conditional {effect}: {need} {level:g} against {step:g} x ({level:g}/{step:g})^{e:.3g}",
                b, snr, per), flush=True)  # fmt: skip
    rng = np.random.default_rng(0)
    free = []
    for _ in range(n_boot):
        idx = rng.integers(0, n, n)
        bb, _, _ = regression(np.nanmean(hi[idx], 0), np.nanmean(lo[idx], 0), var, lay)
        if np.isfinite(bb) and bb > 0:
            free.append(np.log(bb) / np.log(level / step))
    b_free, _, _ = regression(np.nanmean(hi, 0), np.nanmean(lo, 0), var, lay)
    e_hat = np.log(b_free) / np.log(level / step) if b_free > 0 else float("nan")
    q = np.percentile(free, [2.5, 97.5]) if free else (float("nan"),) * 2
    print(f"conditional {effect}: free fit ratio {b_free:.3f} (the law: {scale:.3f}), exponent {e_hat:.3g} "
          f"[{q[0]:.3g}, {q[1]:.3g}] over {n} seeds (the law: {e:.3g})", flush=True)  # fmt: skip
    return {"b": b, "ratio": b_free, "exponent": e_hat, "interval": [float(q[0]), float(q[1])], "n": n}


if __name__ == "__main__":
    sys.exit(main())
