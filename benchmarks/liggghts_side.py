"""LIGGGHTS side of the benchmark: install, run the decks in ``benchmarks/liggghts/``, parse logs.

Timing is LIGGGHTS' own ``Loop time of ...`` line: the timed ``run`` loop only (excludes reading
input, setup and the first neighbour build).  1-rank runs are plain ``liggghts``; N-rank runs are
``mpirun --allow-run-as-root -np N --bind-to core liggghts`` (domain split in x slabs by the
decks' ``processors * 1 1``).  Always ``-screen /dev/null``: ``-screen none`` segfaults in
LIGGGHTS 3.8 as soon as an STL mesh is read.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

DECKS = Path(__file__).resolve().parent / "liggghts"
SKIN = 2.5e-4
FULL_STEPS = 20000  # the benchmark's settle length; the relaxed bed always continues from it


def ensure_installed(need_mpi: bool) -> tuple[bool, str]:
    """Install ``liggghts`` (and ``openmpi-bin``) with apt-get when missing.

    Returns (available, message).
    """
    missing = shutil.which("liggghts") is None or (need_mpi and shutil.which("mpirun") is None)
    if not missing:
        return True, f"liggghts: {shutil.which('liggghts')}"
    cmd = "apt-get update && apt-get install -y liggghts openmpi-bin"
    print(f"[liggghts] not on PATH; trying: {cmd}", flush=True)
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    try:
        p = subprocess.run(
            ["bash", "-c", cmd], env=env, capture_output=True, text=True, timeout=1800
        )
        tail = (p.stdout + p.stderr).strip().splitlines()[-5:]
        rc = p.returncode
    except (OSError, subprocess.TimeoutExpired) as e:
        tail, rc = [str(e)], -1
    if shutil.which("liggghts") is None:
        return False, (
            f"LIGGGHTS install failed (rc={rc}): " + " | ".join(tail)
            + " -- skipping all LIGGGHTS runs (install it with 'apt-get install liggghts "
            "openmpi-bin' or pass --skip-liggghts)"
        )
    if need_mpi and shutil.which("mpirun") is None:
        return True, "liggghts installed but mpirun missing: multi-rank runs will be skipped"
    return True, f"liggghts installed: {shutil.which('liggghts')}"


def version() -> str:
    try:
        p = subprocess.run(
            ["dpkg-query", "-W", "-f=${Version}", "liggghts"], capture_output=True, text=True
        )
        return p.stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def _command(ranks: int, deck: str, log: Path, variables: dict) -> list[str]:
    cmd = ["liggghts", "-in", str(DECKS / deck), "-log", str(log), "-screen", "/dev/null"]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "-np", str(ranks), "--bind-to", "core"] + cmd
    return cmd


def run_deck(ranks: int, deck: str, log: Path, variables: dict, timeout: float) -> dict:
    """Run one deck; returns the parsed log (see :func:`parse_log`) plus ``ok``/``error``."""
    log.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = _command(ranks, deck, log, variables)
    try:
        p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
        rc, out = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired:
        rc, out = -9, f"timed out after {timeout} s"
    res = parse_log(log) if log.exists() else {}
    res["command"] = " ".join(cmd)
    if rc != 0 or "loop_s" not in res:
        err = res.get("error") or " | ".join(out.strip().splitlines()[-3:]) or "no output"
        res.update(ok=False, error=f"rc={rc}: {err} (log {log})")
    else:
        res["ok"] = True
    return res


_LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms")
_THERMO = re.compile(r"^\s*\d+\s+\d+\s")


def parse_log(path: Path) -> dict:
    """Last ``Loop time`` of a log with the thermo row before it, neighbour and timing stats.

    Keys: ``loop_s``, ``procs``, ``steps``, ``atoms``, ``thermo`` (last thermo row, floats),
    ``thermo_names``, ``neighs_per_atom``, ``neighbour_builds``, ``dangerous_builds``,
    ``pair_s``, ``neigh_s``, ``comm_s``, ``other_s``, ``error`` (first ERROR line), ``punch_h0``,
    ``punch_speed``, ``relaxed`` (text of the RELAXED line).
    """
    res: dict = {}
    names: list[str] = []
    last = None
    for line in Path(path).read_text(errors="replace").splitlines():
        s = line.strip()
        if s.startswith("Step "):
            names = s.split()
        elif _THERMO.match(line):
            try:
                last = [float(x) for x in s.split()]
            except ValueError:
                pass
        elif m := _LOOP.match(s):
            res.update(
                loop_s=float(m[1]), procs=int(m[2]), steps=int(m[3]), atoms=int(m[4]),
                thermo=last, thermo_names=names,
            )  # fmt: skip
        elif s.startswith("Ave neighs/atom"):
            res["neighs_per_atom"] = float(s.split("=")[1])
        elif s.startswith("Neighbor list builds"):
            res["neighbour_builds"] = int(s.split("=")[1])
        elif s.startswith("Dangerous builds"):
            res["dangerous_builds"] = int(s.split("=")[1])
        elif m := re.match(r"^(Pair|Neigh|Comm|Other)\s+time \(%\) = (\S+)", s):
            res[m[1].lower() + "_s"] = float(m[2])
        elif s.startswith("ERROR") and "error" not in res:
            res["error"] = s
        elif s.startswith("PUNCH H0="):
            m = re.match(r"PUNCH H0=(\S+) VP=(\S+)", s)
            res["punch_h0"], res["punch_speed"] = float(m[1]), float(m[2])
        elif s.startswith("RELAXED"):
            res["relaxed"] = s
    if res.get("thermo") and res.get("thermo_names"):
        row = dict(zip(res["thermo_names"], res["thermo"], strict=False))
        res["z_end"] = row.get("Z")
        res["zmax"] = row.get("zmax")
        res["final_force"] = row.get("fz")
    return res


def read_dump(path: Path) -> dict[str, np.ndarray]:
    """Read a ``write_dump ... custom`` file, rows sorted by atom id."""
    lines = Path(path).read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    cols = lines[k].split()[2:]
    a = np.loadtxt(lines[k + 1 :], ndmin=2)
    a = a[np.argsort(a[:, cols.index("id")])]
    c = {name: a[:, i] for i, name in enumerate(cols)}
    return {
        "id": c["id"].astype(np.int64),
        "positions": np.column_stack([c["x"], c["y"], c["z"]]),
        "velocities": np.column_stack([c["vx"], c["vy"], c["vz"]]),
        "angular_velocities": np.column_stack([c["omegax"], c["omegay"], c["omegaz"]]),
        "radii": c["radius"],
        "timestep": np.int64(int(lines[lines.index("ITEM: TIMESTEP") + 1])),
    }


def read_punch_force(path: Path) -> np.ndarray:
    """``punch_force_N.txt`` of compress.lig -> columns (elapsed step, punch z [m], F_z [N]).

    Also reads the baseline deck's ``fix ave/time`` file (absolute step first).
    """
    a = np.loadtxt(path, comments="#", ndmin=2)
    return a[:, -3:]


def settle_vars(n: int, r_die: float, steps: int, data_dir: Path, out_dir: Path) -> dict:
    return {
        "DATADIR": data_dir, "OUTDIR": out_dir, "N": n, "RDIE": f"{r_die:.9e}",
        "STEPS": steps, "SKIN": SKIN, "THERMO": 5000,
    }  # fmt: skip


def prepare_bed(n: int, r_die: float, data_dir: Path, prep: Path, ranks: int, timeout: float):
    """Relaxed bed ``prep/bed_N.{restart,dump}`` for 'compress' (untimed; reused when present).

    It continues ``prep/settled_N.restart``, a full 20,000-step 'settle' (copied there by the
    timed 2-rank settle run, or run here untimed).  Returns (ok, message).
    """
    if (prep / f"bed_{n}.restart").exists() and (prep / f"bed_{n}.dump").exists():
        return True, f"reusing relaxed bed {prep / f'bed_{n}.dump'}"
    prep.mkdir(parents=True, exist_ok=True)
    if not (prep / f"settled_{n}.restart").exists():
        print(f"[liggghts] prep: settle N={n} {FULL_STEPS} steps on {ranks} rank(s)", flush=True)
        r = run_deck(ranks, "settle.lig", prep / f"settle_{n}.log",
                     settle_vars(n, r_die, FULL_STEPS, data_dir, prep), timeout)  # fmt: skip
        if not r["ok"]:
            return False, f"prep settle failed: {r['error']}"
    print(f"[liggghts] prep: relax N={n} on {ranks} rank(s)", flush=True)
    r = run_deck(ranks, "relax.lig", prep / f"relax_{n}.log",
                 {"INDIR": prep, "OUTDIR": prep, "N": n, "RDIE": f"{r_die:.9e}", "SKIN": SKIN},
                 timeout)  # fmt: skip
    if not (prep / f"bed_{n}.dump").exists():
        return False, f"relax failed: {r.get('error')}"
    return True, r.get("relaxed", "relaxed (no RELAXED line)")
