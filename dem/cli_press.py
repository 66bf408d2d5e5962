"""``tabletdem press CONFIG -o RUN.nc``: the full press protocol of a config with a ``press``
block (fill, compaction with tabletability branches, unloading, ejection, rest, hardness).

The work folder (default ``RUN.nc.work/`` beside the output) keeps a checkpoint after every
stage, the branch states, the snapshots and ``progress.json``; rerunning the same command
resumes from the last finished stage.  A stage that cannot reach its goal still writes the run
file with everything computed so far (exit code 3); an unstable simulation exits with 1.
"""

from __future__ import annotations

import json
import math
import shlex
import sys
from pathlib import Path

import numpy as np

from .config import ConfigError, RunConfig, build_simulation, load_config

INTERACTION_PARAMETERS = ("restitution", "static_friction", "rolling_friction", "pull_off_force",
                          "surface_energy", "plasticity_ratio")  # fmt: skip
UNITS = {"pull_off_force": "N", "surface_energy": "J m-2"}


def run_parameters(cfg: RunConfig) -> dict:
    """Model parameters ``{name: (value, units)}`` for the run dimension of the dataset."""
    out = {"time_step": (cfg.time_step, "s"), "mass_scaling": (cfg.press.mass_scaling, "1"),
           "compaction_speed": (cfg.press.settings.compaction_speed, "m s-1")}  # fmt: skip
    for m in cfg.materials:
        out[f"{m.name}_density"] = (m.density, "kg m-3")
        out[f"{m.name}_shear_modulus"] = (m.shear_modulus, "Pa")
        out[f"{m.name}_poisson_ratio"] = (m.poisson_ratio, "1")
        for key in INTERACTION_PARAMETERS:
            out[f"{m.name}_{key}"] = (float(getattr(m.interaction, key)), UNITS.get(key, "1"))
    if cfg.bonds is not None and cfg.bonds.n_bonds:
        b = cfg.bonds
        for key, units in (("normal_stiffness", "N m-3"), ("shear_stiffness", "N m-3"),
                           ("sigma_c", "Pa"), ("tau_c", "Pa"), ("damping_ratio", "1")):  # fmt: skip
            out[f"bond_{key}"] = (float(np.mean(getattr(b, key))), units)
    return out


def press(args) -> int:
    """The ``press`` subcommand (see the module docstring)."""
    from .press.dataset import press_dataset, write_press_run
    from .press.protocol import Protocol, estimate_cost
    from .press.stages import ProtocolError
    from .simulation import SimulationError

    cfg = load_config(args.config)
    if cfg.press is None:
        raise ConfigError("this config has no 'press' block; use 'tabletdem simulate' for a plain run",
                          "press", str(args.config))  # fmt: skip
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))  # noqa: E731
    out = Path(args.output)
    work = Path(args.work) if args.work else out.with_name(out.name + ".work")
    settings = cfg.press.settings_for(cfg.time_step)
    try:
        settings.validate(cfg.press.tooling)
    except ValueError as err:
        raise ConfigError(str(err), "press", str(args.config)) from None
    sim = build_simulation(cfg, threads=args.threads)
    cost = estimate_cost(sim, cfg.press.tooling, settings)
    say(f"{args.config}: valid; {sim.n} particles, {sim.bonds.n_bonds} bonds, time step "
        f"{cfg.time_step:.3g} s (mass scaling {cfg.press.mass_scaling:g})")
    say(f"cost estimate (upper bound): {cost['total_steps']:,} steps, {cost['branches']} tablets, about "
        f"{cost['wall_time'] / 60:.1f} min on {sim.threads} thread(s)")  # fmt: skip
    if args.estimate_only:
        return 0
    cluster = cfg.bonds.cluster if cfg.bonds is not None else None
    proto = Protocol(sim, cfg.press.tooling, settings, cfg.species_names, work, cluster=cluster)
    if proto.progress["done"]:
        say(f"resuming after stage '{proto.progress['done'][-1]}' from {work}")
    code = 0
    try:
        progress = proto.execute()
    except ProtocolError as err:
        print(f"tabletdem: protocol stopped: {err}", file=sys.stderr)
        progress, code = proto.progress, 3
    except SimulationError as err:
        print(f"tabletdem: simulation stopped: {err}", file=sys.stderr)
        progress, code = proto.progress, 1
    attrs = {"config": cfg.text, "config_sha256": cfg.sha256, "seed": cfg.seed,
             "history": " ".join(["tabletdem", *map(shlex.quote, args.argv)]),
             "cost_estimate": json.dumps(cost)}  # fmt: skip
    ds = press_dataset(progress, run_parameters(cfg), attrs)
    write_press_run(out, ds, work)
    res = progress["results"]
    strength = res.get("tensile_strength", math.nan)
    say(f"wrote {out}: peak {res.get('max_pressure', math.nan) / 1e6:.4g} MPa, hardness "
        f"{res.get('hardness', math.nan):.4g} N, tensile strength {strength / 1e6:.4g} MPa, "
        f"{len(progress['branches'])} branch tablets")  # fmt: skip
    for w in json.loads(ds.attrs["warnings"]):
        say(f"warning: {w}")
    return code


def add_parser(sub, positive_int) -> None:
    p = sub.add_parser("press", help="run the press protocol of a config with a 'press' block")
    p.add_argument("config", help="YAML run config with a press block")
    p.add_argument("-o", "--output", required=True, metavar="RUN.nc", help="run file to write")
    p.add_argument("--work", metavar="DIR", help="work folder (checkpoints, resume); default RUN.nc.work")
    p.add_argument("--threads", type=positive_int, help="Numba threads (overrides the config)")
    p.add_argument("--estimate-only", action="store_true", help="print the cost estimate and stop")
    p.add_argument("-q", "--quiet", action="store_true", help="no messages")
    p.set_defaults(func=press)
