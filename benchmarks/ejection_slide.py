"""Ejection along a shortened bore (``press.ejection.slide``): what it saves and what it changes.

For each seed, one press config is run three ways, two processes at a time (side by side, so
the two timings share the machine alike):

- ``full``: as given (the tablet slides along the whole die);
- ``slide``: ``press.ejection.slide`` set (default 1 tablet thickness);
- ``speed``: the full ejection at a speed 0.1 % higher, a perturbation of no physical weight:
  the spread it gives is how much a DEM tablet's strength moves from any small change after
  compaction (DEM is chaotic), the yardstick for the ``slide`` differences.

Fill and compaction are the same in all three (same seed, bitwise), so every difference comes
from the ejection on.  Prints per tablet the tensile strength, ejection force and recoveries
relative to ``full``, and the wall times::

    python benchmarks/ejection_slide.py [--template data/reference/templates/pgs.yaml]
        [--seeds 11 12] [--slide 1.0] [--out benchmarks/out/ejection_slide]

The default is the default calibration's run (config/config.yaml's PGS overrides, without the
slide) at the template's parameters.  About 4 min a seed on two cores.
"""

from __future__ import annotations

import argparse
import copy
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from calibration.pipeline.dem_stage import run_config  # noqa: E402

KEYS = ("tensile_strength", "ejection_force", "out_of_die_elastic_recovery", "radial_elastic_recovery")


def configs(template: Path, seed: int, slide: float) -> dict:
    """The three variants of one seed as config dicts."""
    overrides = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["materials"]["pgs"]["overrides"]
    overrides = {k: v for k, v in overrides.items() if k != "press.ejection.slide"}
    base = run_config(template, overrides, {}, seed)
    speed = float(base["press"]["ejection"]["speed"].split()[0])
    out = {"full": base, "slide": copy.deepcopy(base), "speed": copy.deepcopy(base)}
    out["slide"]["press"]["ejection"]["slide"] = slide
    out["speed"]["press"]["ejection"]["speed"] = f"{speed * 1.001!r} m/s"
    return out


def run_pair(jobs: list[tuple[str, Path, Path]]) -> dict:
    """Run up to two press runs at once; returns {name: wall time [s]}."""
    procs, walls = [], {}
    for name, cfg, out in jobs:
        cmd = [sys.executable, "-m", "dem", "press", str(cfg), "-o", str(out), "-q", "--threads", "1"]
        procs.append((name, time.perf_counter(), subprocess.Popen(cmd, cwd=ROOT)))
    while len(walls) < len(procs):  # each run's own wall time, whichever ends first
        for name, t0, p in procs:
            if name not in walls and p.poll() is not None:
                if p.returncode not in (0, 3):
                    raise SystemExit(f"{name}: tabletdem press exited with {p.returncode}")
                walls[name] = time.perf_counter() - t0
        time.sleep(0.2)
    return walls


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--template", default=str(ROOT / "data" / "reference" / "templates" / "pgs.yaml"))
    ap.add_argument("--seeds", nargs="+", type=int, default=[11, 12])
    ap.add_argument("--slide", type=float, default=1.0)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out" / "ejection_slide"))
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rel = {"slide": [], "speed": []}
    walls = {"full": [], "slide": [], "speed": []}
    for seed in a.seeds:
        paths = {}
        for name, cfg in configs(Path(a.template), seed, a.slide).items():
            p = out / f"s{seed}_{name}.yaml"
            p.write_text(yaml.safe_dump(cfg, sort_keys=False))
            paths[name] = (p, out / f"s{seed}_{name}.nc")
        todo = [(n, c, o) for n, (c, o) in paths.items() if not o.exists()]
        got = {}
        for k in range(0, len(todo), 2):
            got.update(run_pair(todo[k:k + 2]))
        for name, w in got.items():
            walls[name].append(w)
        ds = {n: xr.open_dataset(o) for n, (_, o) in paths.items()}
        print(f"seed {seed}: wall " + ", ".join(f"{n} {w:.0f} s" for n, w in got.items()))
        for key in KEYS:
            ref = np.atleast_1d(ds["full"][key].values)
            line = []
            for n in ("slide", "speed"):
                d = (np.atleast_1d(ds[n][key].values) - ref) / np.abs(ref)
                if key == "tensile_strength":
                    rel[n].extend(d.tolist())
                line.append(f"{n} " + " ".join(f"{100 * x:+.1f}%" for x in d))
            print(f"  {key:28s} full " + " ".join(f"{x:.4g}" for x in ref) + " | " + " | ".join(line))
    for n, d in rel.items():
        d = np.asarray(d)
        print(f"tensile strength vs full, {n}: {d.size} tablets, mean {100 * d.mean():+.1f} %, "
              f"mean |d| {100 * np.abs(d).mean():.1f} %, "
              f"range {100 * d.min():+.1f} to {100 * d.max():+.1f} %")
    for n, w in walls.items():
        if w:
            print(f"wall time {n}: " + ", ".join(f"{x:.0f}" for x in w) + " s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
