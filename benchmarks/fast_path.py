"""Plain-sphere fast path: is a run without rigid bodies or bonds as fast as on a reference tree?

Times the 'settle' workload of ``engine_vs_liggghts.py`` (glass spheres falling into a die,
Hertz-Mindlin, ``bed.py`` packing) in this checkout and in a reference checkout (e.g. a git
worktree of an older commit), alternating fresh processes so machine noise hits both alike::

    git worktree add --detach /tmp/tabletdem-ref <commit>
    python benchmarks/fast_path.py --reference /tmp/tabletdem-ref [--n 5000] [--steps 2000]

Prints the median particle-steps per second of each tree and their ratio (compile excluded:
each process warms up on 20 steps first).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
sys.path.insert(0, sys.argv[2])
import numpy as np
from bed import make_bed
import tabletdem_side as side
n, steps = int(sys.argv[3]), int(sys.argv[4])
bed = make_bed(n)
def fresh():
    return side.make_sim(bed.positions, bed.radii, bed.die_radius, 1)
fresh().run(20)
sim = fresh()
t0 = time.perf_counter()
sim.run(steps)
dt = time.perf_counter() - t0
print("RESULT", json.dumps({"rate": n * steps / dt, "dem": __import__("dem").__file__}))
"""


def run_once(root: Path, n: int, steps: int) -> float:
    # each tree imports its own dem and benchmark helpers (tabletdem_side puts its parent first)
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    cmd = [sys.executable, "-c", CHILD, str(root), str(root / "benchmarks"), str(n), str(steps)]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True, cwd=root)
    line = [s for s in out.stdout.splitlines() if s.startswith("RESULT")][-1]
    res = json.loads(line.split(" ", 1)[1])
    assert res["dem"].startswith(str(root)), res["dem"]
    return res["rate"]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", required=True, help="checkout to compare with")
    ap.add_argument("--n", type=int, default=5000)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args(argv)
    trees = {"this": HERE.parent, "reference": Path(a.reference).resolve()}
    rates: dict[str, list[float]] = {k: [] for k in trees}
    for _ in range(a.reps):
        for name, root in trees.items():
            rates[name].append(run_once(root, a.n, a.steps))
            print(f"{name:9s} {rates[name][-1]:.3e} particle-steps/s", flush=True)
    med = {k: statistics.median(v) for k, v in rates.items()}
    print(f"median: this {med['this']:.3e}, reference {med['reference']:.3e}, "
          f"ratio {med['this'] / med['reference']:.3f} (N = {a.n}, {a.steps} steps, 1 thread)")  # fmt: skip


if __name__ == "__main__":
    main()
