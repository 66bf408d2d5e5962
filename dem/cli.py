"""``tabletdem``: run one config, or inspect a run file.

::

    tabletdem simulate CONFIG -o RUN.nc [--threads N] [--checkpoint PATH --checkpoint-every STEPS]
                       [--resume PATH] [--quiet]
    tabletdem check CONFIG          # validate only and print the cost estimate
    tabletdem inspect RUN.nc        # a press run file (dem.press) gets the press summary
    tabletdem press CONFIG -o RUN.nc [--work DIR] [--threads N]   # the press protocol
    tabletdem figures RUN.nc -o DIR # PNG figures of a press run (dem.press.figures)
    tabletdem vtk RUN.nc -o DIR     # ParaView .vtu files of its snapshots (dem.press.vtk_export)

Exit codes: 0 success, 1 the simulation stopped (unstable), 2 a config or usage error (one line
on stderr, no traceback), 130 interrupted.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from pathlib import Path

import numpy as np

from . import cli_discrepancy, cli_press
from .config import ConfigError, RunConfig, build_simulation, load_config

__all__ = ["main"]


def _err(msg: str, code: int) -> int:
    print(f"tabletdem: error: {msg}", file=sys.stderr)
    return code


def describe(cfg: RunConfig) -> str:
    """Lines about the run's size, before the engine exists."""
    counts = np.bincount(cfg.species, minlength=len(cfg.materials))
    sp = ", ".join(f"{m.name}: {c}" for m, c in zip(cfg.materials, counts, strict=True))
    n_rec = cfg.n_steps // cfg.record_every + 1
    text = (
        f"{cfg.n_particles} particles ({sp}), {len(cfg.walls)} walls, contact "
        f"{cfg.normal_model}/{cfg.rolling_model}\n"
        f"{cfg.n_steps} steps of {cfg.time_step:.4g} s = {cfg.duration:.6g} s, a record every "
        f"{cfg.record_every} steps ({n_rec} records)"
    )
    if cfg.bonds is not None:
        text += (f"\n{cfg.bonds.n_clusters} bonded clusters, {cfg.bonds.n_bonds} bonds; bond "
                 f"critical time step {cfg.bond_time_step:.4g} s (time_step is "
                 f"{cfg.time_step / cfg.bond_time_step:.1%} of it)")  # fmt: skip
    return text


def estimate(sim, cfg: RunConfig) -> str:
    """Time step as fractions of the engine's critical time-step estimates."""
    try:
        est = sim.critical_time_steps()
    except Exception as err:  # an estimate must never stop a run
        return f"critical time steps unavailable: {err}"
    parts = [f"{k} {v:.3g} s ({cfg.time_step / v:.1%})" for k, v in est.items()
             if math.isfinite(v) and v > 0]  # fmt: skip
    return "time step vs critical: " + (", ".join(parts) or "no finite estimate")


def _save_checkpoint(sim, cfg: RunConfig, path: Path) -> None:
    """Engine checkpoint (state, history, records) tagged with the config hash."""
    sim.save_checkpoint(path, attrs={"config_sha256": cfg.sha256})


def _resume(path: Path, cfg: RunConfig, threads: int):
    from .simulation import Simulation, checkpoint_attrs

    if not path.is_file():
        raise ConfigError(f"--resume: checkpoint not found: {path}", "--resume")
    try:
        attrs = checkpoint_attrs(path)
    except OSError:
        raise ConfigError(f"--resume: {path} is not a readable checkpoint", "--resume") from None
    if attrs.get("config_sha256") != cfg.sha256:
        raise ConfigError(f"--resume: {path} was written by a different config (sha256 "
                          f"{str(attrs.get('config_sha256', '?'))[:12]} != {cfg.sha256[:12]})",
                          "--resume")
    import numba

    if threads > numba.config.NUMBA_NUM_THREADS:
        raise ConfigError(f"--threads {threads} must be in [1, {numba.config.NUMBA_NUM_THREADS}] "
                          "(threads available)", "--threads")
    sim = Simulation.load_checkpoint(path)
    sim.threads = threads
    return sim


def simulate(args) -> int:
    cfg = load_config(args.config)
    threads = args.threads or cfg.threads
    out = Path(args.output)
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))  # noqa: E731
    say(f"{args.config}: valid")
    say(describe(cfg))
    if args.resume:
        sim = _resume(Path(args.resume), cfg, threads)
        say(f"resumed from {args.resume} at step {sim.step} (t = {sim.time:.6g} s)")
    else:
        sim = build_simulation(cfg, threads=threads)
    say(estimate(sim, cfg))

    from tqdm import tqdm

    from .io import write_run
    from .simulation import SimulationError

    every = cfg.record_every
    ck_every = args.checkpoint_every
    ck_path = Path(args.checkpoint) if args.checkpoint else None
    bar = tqdm(total=cfg.n_steps, initial=sim.step, disable=args.quiet, unit="step",
               dynamic_ncols=True, mininterval=0.5, file=sys.stderr)  # fmt: skip
    try:
        while sim.step < cfg.n_steps:
            nxt = min(cfg.n_steps, (sim.step // every + 1) * every)
            if ck_path:
                nxt = min(nxt, (sim.step // ck_every + 1) * ck_every)
            before = sim.step
            sim.run(nxt - sim.step, record_every=every)
            bar.update(sim.step - before)
            if ck_path and sim.step % ck_every == 0 and sim.step < cfg.n_steps:
                _save_checkpoint(sim, cfg, ck_path)
    except SimulationError as err:
        bar.close()
        if ck_path:
            say(f"the last checkpoint is {ck_path}")
        return _err(f"simulation stopped: {err}", 1)
    bar.close()
    write_run(sim, cfg, out, history=" ".join(["tabletdem", *map(shlex.quote, args.argv)]))
    ke = sim.kinetic_energy()
    say(f"wrote {out}: t = {sim.time:.6g} s, {sim.step} steps, final KE {ke:.4g} J, "
        f"coordination number {sim.coordination_number():.3f}")
    return 0


def check(args) -> int:
    cfg = load_config(args.config)
    print(f"{args.config}: valid")
    print(describe(cfg))
    print(f"Rayleigh time step {cfg.rayleigh_time_step:.4g} s; time_step is "
          f"{cfg.time_step / cfg.rayleigh_time_step:.1%} of it")
    return 0


def inspect(args) -> int:
    from .io import read_run, summarize

    path = Path(args.run)
    if not path.is_file():
        return _err(f"run file not found: {path}", 2)
    try:
        ds = read_run(path)
        from .press.dataset import PRESS_TITLE, snapshot_info

        snapshots = snapshot_info(path) if ds.attrs.get("title") == PRESS_TITLE else None
        print(f"{path}\n{summarize(ds, snapshots)}")
    except (OSError, KeyError, ValueError) as err:
        return _err(f"{path} is not a TabletDEM run file ({type(err).__name__}: {err})", 2)
    return 0


def _press_export(args, what: str) -> int:
    """``figures`` or ``vtk`` of a press run file into ``args.output``."""
    path = Path(args.run)
    if not path.is_file():
        return _err(f"run file not found: {path}", 2)
    if what == "figures":
        from .press.figures import press_figures as export
    else:
        from .press.vtk_export import write_vtk as export
    try:
        written = export(path, args.output)
    except (OSError, KeyError, ValueError) as err:
        return _err(f"{path} is not a TabletDEM press run file ({type(err).__name__}: {err})", 2)
    for p in written:
        print(p)
    print(f"wrote {len(written)} files to {args.output}")
    return 0


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tabletdem", description="DEM simulation of tablet "
                                "compaction: run one config, inspect a run file, export figures and "
                                "VTK files of a press run.")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("simulate", help="validate a YAML config, run it, write one netCDF file")
    s.add_argument("config", help="YAML run config")
    s.add_argument("-o", "--output", required=True, metavar="RUN.nc", help="run file to write")
    s.add_argument("--threads", type=_positive_int, help="Numba threads (overrides the config)")
    s.add_argument("--checkpoint", metavar="PATH", help="checkpoint file, rewritten periodically")
    s.add_argument("--checkpoint-every", type=_positive_int, metavar="STEPS",
                   help="steps between checkpoints (with --checkpoint)")
    s.add_argument("--resume", metavar="PATH", help="continue from a checkpoint of this config")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar or messages")
    s.set_defaults(func=simulate)
    c = sub.add_parser("check", help="validate a config and print its size, without running")
    c.add_argument("config")
    c.set_defaults(func=check)
    i = sub.add_parser("inspect", help="print a summary of a run file")
    i.add_argument("run", metavar="RUN.nc")
    i.set_defaults(func=inspect)
    cli_press.add_parser(sub, _positive_int)
    cli_discrepancy.add_parsers(sub, _positive_int)
    for name, text in (("figures", "write the PNG figures of a press run file"),
                       ("vtk", "write ParaView .vtu files of a press run's snapshots")):  # fmt: skip
        e = sub.add_parser(name, help=text)
        e.add_argument("run", metavar="RUN.nc")
        e.add_argument("-o", "--output", required=True, metavar="DIR", help="folder to write into")
        e.set_defaults(func=lambda args, what=name: _press_export(args, what))
    return p


def main(argv=None) -> int:
    p = parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = p.parse_args(argv)
    args.argv = argv
    if getattr(args, "checkpoint", None) and not args.checkpoint_every:
        p.error("--checkpoint needs --checkpoint-every STEPS")
    if getattr(args, "checkpoint_every", None) and not args.checkpoint:
        p.error("--checkpoint-every needs --checkpoint PATH")
    try:
        return args.func(args)
    except ConfigError as err:
        return _err(str(err), 2)
    except KeyboardInterrupt:
        return _err("interrupted; no run file was written", 130)


if __name__ == "__main__":
    sys.exit(main())
