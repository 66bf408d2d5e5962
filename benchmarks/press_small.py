"""The bundled 'small' press case end to end: cold start (empty Numba cache) and warm.

Runs ``tabletdem press dem/examples/press_small.yaml`` twice in fresh work folders, the first
with an empty compile cache (``XDG_CACHE_HOME`` pointed at a new folder), and prints the wall
time of each run, of each protocol stage (from ``progress.json``) and the particle count::

    python benchmarks/press_small.py [--config dem/examples/press_small.yaml] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(config: Path, out: Path, cache: Path, threads: int) -> tuple[float, dict]:
    env = dict(os.environ, XDG_CACHE_HOME=str(cache), NUMBA_NUM_THREADS=str(max(threads, 1)))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "dem", "press", str(config), "-o", str(out), "--threads",
                    str(threads), "-q"], check=True, env=env, cwd=ROOT)  # fmt: skip
    wall = time.perf_counter() - t0
    progress = json.loads((out.with_name(out.name + ".work") / "progress.json").read_text())
    return wall, progress


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "dem" / "examples" / "press_small.yaml"))
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cache = tmp / "cache"
        for label in ("cold", "warm"):
            wall, prog = run(Path(a.config), tmp / f"{label}.nc", cache, a.threads)
            stages = ", ".join(f"{k} {v:.1f} s" for k, v in prog.get("wall_time", {}).items())
            res = prog["results"]
            sigma = res.get("tensile_strength", float("nan"))
            print(f"{label}: {wall:.1f} s wall ({stages}); peak {res['max_pressure'] / 1e6:.3g} MPa, "
                  f"tensile strength {sigma:.4g} Pa", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
