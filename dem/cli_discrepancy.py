"""``tabletdem synthesize`` and ``tabletdem discrepancy`` (the discrepancy workflow, issue #6).

``synthesize`` makes a measured data set with the real DEM engine and chosen effects hidden
(:func:`calibration.synthesize.synthesize`); ``discrepancy`` runs the whole discrepancy
workflow on a measured data set (:func:`calibration.pipeline.discrepancy_stage.run_all`) and
writes ``OUT/verdict.json`` and its figures.  Both resume from what an interrupted call left.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SETUP = "config/discrepancy/pgs.yaml"


def _err(msg: str, code: int) -> int:
    print(f"tabletdem: {msg}", file=sys.stderr)
    return code


def _root_path(p) -> Path:
    p = Path(p)
    return p if p.is_absolute() or p.exists() else ROOT / p


def synthesize(args) -> int:
    import yaml

    from calibration.effects import parse_effects
    from calibration.synthesize import synthesize as make

    try:
        effects = parse_effects(args.effect)
        overrides = {}
        if args.setup:
            from calibration.pipeline.discrepancy_stage import load_setup

            setup, _ = load_setup(_root_path(args.setup), ROOT)
            overrides = dict(setup.overrides)
            template = setup.template
        else:
            template = _root_path(args.template)
        for item in args.set or []:
            key, sep, value = item.partition("=")
            if not sep:
                raise ValueError(f"--set {item!r}: expected PATH=VALUE")
            overrides[key] = yaml.safe_load(value)
        meta = make(template, args.output, effects, seed=args.seed, noise=args.noise,
                    replicates=args.replicates, overrides=overrides, threads=args.threads or 1,
                    log=None if args.quiet else sys.stdout)  # fmt: skip
    except ValueError as err:
        return _err(str(err), 2)
    if not args.quiet:
        print(f"wrote {args.output}: {meta['material']}, {meta['replicates']} replicates, "
              f"effects {meta['provenance']['effects'] or 'none'}")  # fmt: skip
    return 0


def discrepancy(args) -> int:
    from calibration.pipeline.discrepancy_stage import run_all

    out = Path(args.output)
    try:
        verdict = run_all(_root_path(args.setup), args.measured, out, root=ROOT,
                          log=None if args.quiet else sys.stdout, jobs=args.jobs)  # fmt: skip
    except ValueError as err:
        return _err(str(err), 2)
    try:
        from calibration.discrepancy_report import write_report

        write_report(verdict, out)
    except ImportError:
        pass
    s = verdict.get("strength") or {}
    confirmed = verdict["confirmation"].get("confirmed")
    print(json.dumps({"decision": verdict["decision"], "effect": verdict["effect"],
                      "strength": s.get("value"),
                      "confirmed": confirmed}))  # fmt: skip
    return 0


def add_parsers(sub, positive_int) -> None:
    s = sub.add_parser("synthesize", help="make a measured data set with the DEM engine and hidden effects")
    s.add_argument("--effect", action="append", metavar="NAME=VALUE",
                   help="switch on an effect (repeatable): wall_friction, rolling_resistance, adhesion, "
                        "plasticity, bond_strength_scatter")  # fmt: skip
    s.add_argument("--seed", type=int, default=1, help="packing and noise seed (default 1)")
    s.add_argument("--noise", type=float, default=1.0, help="measurement noise, x realistic (default 1)")
    s.add_argument("--replicates", type=positive_int, default=3, help="replicate runs (default 3)")
    s.add_argument("--template", default="data/reference/templates/pgs.yaml", help="run config template")
    s.add_argument("--setup", help="take template and scale from a discrepancy set-up (e.g. "
                                   f"{DEFAULT_SETUP}); --set entries are applied after it")  # fmt: skip
    s.add_argument("--set", action="append", metavar="PATH=VALUE", help="override a run-config field")
    s.add_argument("--threads", type=positive_int, help="Numba threads per run")
    s.add_argument("-o", "--output", required=True, metavar="DIR", help="data set folder to write")
    s.add_argument("-q", "--quiet", action="store_true")
    s.set_defaults(func=synthesize)
    d = sub.add_parser("discrepancy", help="find, name and close the gap between a calibrated model and data")
    d.add_argument("--measured", required=True, metavar="DIR", help="measured data set folder (data/ format)")
    d.add_argument("--setup", default=DEFAULT_SETUP,
                   help=f"discrepancy set-up YAML (default {DEFAULT_SETUP})")
    d.add_argument("-o", "--output", required=True, metavar="OUT", help="output folder (verdict.json, runs)")
    d.add_argument("-j", "--jobs", type=positive_int, default=1,
                   help="DEM runs at a time (default 1)")
    d.add_argument("-q", "--quiet", action="store_true")
    d.set_defaults(func=discrepancy)
