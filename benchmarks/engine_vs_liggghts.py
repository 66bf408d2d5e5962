"""Speed and cross-check benchmark: TabletDEM against LIGGGHTS 3.8 on 'settle' and 'compress'.

Workloads (exact definitions in ``benchmarks/README.md``): N glass spheres d = 1 mm from the
jittered lattice of ``benchmarks/bed.py`` in a die of radius R_die = r (N/1.8)^(1/3), Hertz-Mindlin
with tangential history, dt = 2e-6 s.

- 'settle': 20,000 steps from the lattice (free fall and collapse, few contacts);
- 'compress': from the bed relaxed to rest (LIGGGHTS' ``relax.lig``, untimed), a flat punch at
  H0 = max(z) + r moves down at v = 0.2 H0 / (20,000 dt); 20,000 steps (dense contacts).

Each configuration (engine, N, MPI ranks or Numba threads, repeat) runs in a fresh process.
LIGGGHTS time = its ``Loop time of``; TabletDEM time = ``Simulation.run`` wall time after a
warm-up simulation (compile and first call reported separately as cold_s / compile_est_s).
TabletDEM's 'compress' starts from the LIGGGHTS relaxed bed dump (positions, velocities, spins;
contact history cannot be transferred) or, without one, from its own relax stage.

    python benchmarks/engine_vs_liggghts.py                     # full benchmark
    python benchmarks/engine_vs_liggghts.py --sizes 5000 --compress-sizes 5000 --steps 2000
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import bed as bedmod  # noqa: E402
import liggghts_side as lig  # noqa: E402
from liggghts.make_punch_stl import write_punch_stl  # noqa: E402

BUSY_CORES = 0.2  # flag runs during which other processes used more than this many cores
FULL_STEPS = 20000  # stroke length defining the punch speed, and the prep settle length
DT = 2e-6
CONTACT_NOTE = (
    "TabletDEM 'compress' starts from the LIGGGHTS relaxed bed (positions, velocities, spins); "
    "the tangential contact history (spring displacements) cannot be transferred, so TabletDEM "
    "starts every contact's tangential spring at zero."
)


def _ints(s: str) -> list[int]:
    return [int(x) for x in s.replace(" ", "").split(",") if x and x.lower() != "none"]


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="5000,20000", help="N list for 'settle' (comma separated)")
    ap.add_argument("--compress-sizes", default="20000", help="N list for 'compress' ('' = none)")
    ap.add_argument("--steps", type=int, default=FULL_STEPS, help="timed steps per run")
    ap.add_argument("--reps", type=int, default=1, help="repeats per configuration (median)")
    ap.add_argument("--ranks", default="1,2", help="LIGGGHTS MPI rank counts")
    ap.add_argument("--threads", default="1,2", help="TabletDEM thread counts")
    ap.add_argument("--skip-liggghts", action="store_true")
    ap.add_argument("--skip-tabletdem", action="store_true")
    ap.add_argument("--keep-numba-cache", action="store_true",
                    help="do not clear OUT/numba_cache first (cold_s then is a cache load)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per run")
    ap.add_argument("--out", default=str(HERE / "out"))
    return ap.parse_args(argv)


def machine_info() -> dict:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    return {
        "cpu": model, "cores": os.cpu_count(), "python": platform.python_version(),
        "numpy": np.__version__, "numba": numba.__version__, "platform": platform.platform(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }  # fmt: skip


def _cpu_seconds() -> tuple[float, float]:
    """(busy CPU seconds of the whole machine incl. steal, CPU seconds of this process tree)."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:9]]
        busy = (sum(v) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")  # all but idle and iowait
    except (OSError, ValueError, IndexError):
        busy = float("nan")
    ours = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        ru = resource.getrusage(who)
        ours += ru.ru_utime + ru.ru_stime
    return busy, ours


def watched(fn, *args, **kw) -> dict:
    """Call ``fn`` (returning a dict) and add ``others_cores``: the average number of cores
    used meanwhile by processes that are not ours (or stolen by the hypervisor)."""
    b0, o0, t0 = *_cpu_seconds(), time.perf_counter()
    res = fn(*args, **kw)
    b1, o1, wall = *_cpu_seconds(), time.perf_counter() - t0
    res["others_cores"] = max(0.0, ((b1 - b0) - (o1 - o0)) / wall) if wall > 0 else None
    return res


def record(runs: list, res: dict, **base) -> dict:
    """Append one run (``res`` from the engine side, ``base`` its configuration)."""
    kw = {**res, **base, "load1": os.getloadavg()[0]}
    runs.append(kw)
    ok = "ok" if kw.get("ok") else f"FAILED: {kw.get('error')}"
    t = kw.get("loop_s")
    ts = f"loop {t:.2f} s" if isinstance(t, float) else ""
    busy = kw.get("others_cores")
    bs = f" (machine busy: others used {busy:.2f} cores)" if busy and busy > BUSY_CORES else ""
    print(f"[{kw['engine']}] {kw['bench']} N={kw['n']} cores={kw['cores']} rep={kw['rep']}: "
          f"{ts} {ok}{bs}", flush=True)  # fmt: skip
    return kw


# ----------------------------------------------------------------------------------- LIGGGHTS


def run_liggghts(a, beds, wl: Path, prep: Path, runs: list, notes: list) -> dict:
    """All LIGGGHTS runs; returns {N: {(ranks, rep): curve array}}."""
    ranks = _ints(a.ranks)
    ok, msg = lig.ensure_installed(need_mpi=max(ranks, default=1) > 1)
    print(f"[liggghts] {msg}", flush=True)
    if not ok:
        notes.append(msg)
        return {}
    if shutil.which("mpirun") is None:
        ranks = [r for r in ranks if r == 1]
    prep_ranks = 2 if shutil.which("mpirun") else 1
    wl.mkdir(parents=True, exist_ok=True)
    for n in _ints(a.sizes):
        b = beds[n]
        for r in ranks:
            for rep in range(1, a.reps + 1):
                log = wl / f"settle_{n}_np{r}_r{rep}.log"
                res = watched(lig.run_deck, r, "settle.lig", log,
                              lig.settle_vars(n, b.die_radius, a.steps, Path(a.out), wl),
                              a.timeout)  # fmt: skip
                record(runs, res, engine="LIGGGHTS", bench="settle", n=n, cores=r, rep=rep,
                       steps=a.steps, log=str(log))  # fmt: skip
                restart = wl / f"settled_{n}.restart"
                if res["ok"] and r == 2 and a.steps == FULL_STEPS and restart.exists():
                    prep.mkdir(parents=True, exist_ok=True)
                    shutil.copy(restart, prep / restart.name)  # the relax input (last 2-rank run)
    curves: dict = {}
    for n in _ints(a.compress_sizes):
        b = beds[n]
        ok, msg = lig.prepare_bed(n, b.die_radius, Path(a.out), prep, prep_ranks, a.timeout)
        print(f"[liggghts] bed N={n}: {msg}", flush=True)
        if not ok:
            notes.append(f"LIGGGHTS compress N={n} skipped: {msg}")
            continue
        stl = write_punch_stl(b.die_radius + 1e-3, wl / f"punch_{n}.stl")
        curves[n] = {}
        for r in ranks:
            for rep in range(1, a.reps + 1):
                log = wl / f"compress_{n}_np{r}_r{rep}.log"
                var = {"INDIR": prep, "OUTDIR": wl, "STL": stl, "N": n,
                       "RDIE": f"{b.die_radius:.9e}", "STEPS": a.steps, "STROKE": FULL_STEPS,
                       "SKIN": lig.SKIN, "THERMO": 5000}  # fmt: skip
                res = watched(lig.run_deck, r, "compress.lig", log, var, a.timeout)
                src = wl / f"punch_force_{n}.txt"
                if res["ok"] and src.exists():
                    dst = wl / f"punch_force_{n}_np{r}_r{rep}.txt"
                    shutil.move(src, dst)
                    curves[n][(r, rep)] = lig.read_punch_force(dst)
                    res["curve"] = str(dst)
                record(runs, res, engine="LIGGGHTS", bench="compress", n=n, cores=r, rep=rep,
                       steps=a.steps, log=str(log))  # fmt: skip
    return curves


# ----------------------------------------------------------------------------------- TabletDEM


def _worker(spec: dict, wt: Path, name: str, a) -> dict:
    """Run one TabletDEM configuration in a fresh process with NUMBA_NUM_THREADS set."""
    spec_path = wt / f"{name}.json"
    spec_path.write_text(json.dumps(spec, default=str))
    env = dict(os.environ, NUMBA_NUM_THREADS=str(spec["threads"]), OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               NUMBA_CACHE_DIR=str(Path(a.out) / "numba_cache"))  # fmt: skip
    log = wt / f"{name}.log"
    t0 = time.perf_counter()
    try:
        with open(log, "w") as err:
            p = subprocess.run([sys.executable, str(HERE / "tabletdem_side.py"), str(spec_path)],
                               cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=err, text=True,
                               timeout=a.timeout)  # fmt: skip
        rc, out = p.returncode, p.stdout
    except subprocess.TimeoutExpired:
        rc, out = -9, ""
    res = {"process_s": time.perf_counter() - t0, "log": str(log)}
    line = next((ln for ln in reversed(out.splitlines()) if ln.startswith("RESULT ")), None)
    if rc == 0 and line:
        res.update(json.loads(line[7:]), ok=True)
    else:
        tail = log.read_text(errors="replace").strip().splitlines()[-1:] if log.exists() else []
        res.update(ok=False, error=f"rc={rc}: {' | '.join(tail) or 'no output'} (log {log})")
    return res


def tabletdem_available() -> tuple[bool, str]:
    p = subprocess.run([sys.executable, "-c", "import dem.simulation"], cwd=ROOT,
                       capture_output=True, text=True)  # fmt: skip
    if p.returncode == 0:
        return True, "dem.simulation importable"
    return False, "cannot import dem.simulation: " + (p.stderr.strip().splitlines() or ["?"])[-1]


def tabletdem_bed(n: int, b, prep: Path, wt: Path, a, notes: list) -> Path | None:
    """The relaxed bed for TabletDEM 'compress' (.npz); LIGGGHTS' when it exists."""
    dump = prep / f"bed_{n}.dump"
    if dump.exists():
        d = lig.read_dump(dump)
        path = Path(a.out) / f"bed_{n}_liggghts.npz"
        np.savez(path, **d)
        notes.append(f"compress N={n}: TabletDEM starts from the LIGGGHTS relaxed bed {dump} "
                     f"(LIGGGHTS step {int(d['timestep'])}). " + CONTACT_NOTE)  # fmt: skip
        return path
    path = Path(a.out) / f"bed_{n}_tabletdem.npz"
    if not path.exists():
        threads = max(_ints(a.threads))
        print(f"[tabletdem] no LIGGGHTS bed for N={n}: relaxing in TabletDEM "
              f"({threads} threads, untimed)", flush=True)  # fmt: skip
        spec = {"task": "relax", "n": n, "threads": threads, "die_radius": b.die_radius,
                "init_csv": Path(a.out) / f"init_{n}.csv", "settle_steps": FULL_STEPS,
                "bed_out": path}  # fmt: skip
        res = _worker(spec, wt, f"relax_{n}", a)
        if not res["ok"]:
            notes.append(f"TabletDEM relax N={n} failed: {res['error']}")
            return None
        print(f"[tabletdem] relaxed N={n} at step {res['step']} vrms {res['vrms']:.3g} m/s "
              f"Z {res['z_end']:.2f} ({res['wall_s']:.0f} s)", flush=True)  # fmt: skip
    notes.append(f"compress N={n}: no LIGGGHTS bed; TabletDEM starts from its own relaxed bed "
                 f"{path} (so the force curves of the two engines are not from the same bed)")
    return path


def run_tabletdem(a, beds, wt: Path, prep: Path, runs: list, notes: list) -> dict:
    ok, msg = tabletdem_available()
    print(f"[tabletdem] {msg}", flush=True)
    if not ok:
        notes.append(f"TabletDEM skipped: {msg}")
        return {}
    wt.mkdir(parents=True, exist_ok=True)
    cache = Path(a.out) / "numba_cache"
    if not a.keep_numba_cache and cache.exists():
        shutil.rmtree(cache)  # so the first configuration's cold_s is a real compile
    threads = _ints(a.threads)
    for n in _ints(a.sizes):
        for t in threads:
            for rep in range(1, a.reps + 1):
                spec = {"task": "settle", "n": n, "threads": t, "steps": a.steps,
                        "die_radius": beds[n].die_radius,
                        "init_csv": Path(a.out) / f"init_{n}.csv"}  # fmt: skip
                res = watched(_worker, spec, wt, f"settle_{n}_t{t}_r{rep}", a)
                record(runs, res, engine="TabletDEM", bench="settle", n=n, cores=t, rep=rep,
                       steps=a.steps)  # fmt: skip
    curves: dict = {}
    for n in _ints(a.compress_sizes):
        path = tabletdem_bed(n, beds[n], prep, wt, a, notes)
        if path is None:
            continue
        curves[n] = {}
        for t in threads:
            for rep in range(1, a.reps + 1):
                name = f"compress_{n}_t{t}_r{rep}"
                spec = {"task": "compress", "n": n, "threads": t, "steps": a.steps,
                        "stroke_steps": FULL_STEPS, "die_radius": beds[n].die_radius,
                        "bed": path, "record_every": 100, "curve_out": wt / f"{name}_force.txt",
                        "bed_source": path.name}  # fmt: skip
                res = watched(_worker, spec, wt, name, a)
                if res["ok"]:
                    c = np.loadtxt(res["curve"], ndmin=2)
                    curves[n][(t, rep)] = c[:, [0, 2, 3]]  # step, punch z, F_z
                record(runs, res, engine="TabletDEM", bench="compress", n=n, cores=t, rep=rep,
                       steps=a.steps, bed=path.name)  # fmt: skip
    return curves


# ------------------------------------------------------------------------------------- summary


def summarize(runs: list) -> list[dict]:
    groups: dict = {}
    for r in runs:
        if r.get("ok"):
            groups.setdefault((r["bench"], r["n"], r["engine"], r["cores"]), []).append(r)
    rows = []
    for (bench, n, eng, cores), rs in groups.items():
        loop = statistics.median(r["loop_s"] for r in rs)
        steps = rs[0]["steps"]
        z = [r.get("z_end") for r in rs if r.get("z_end") is not None]
        cold = [r["cold_s"] for r in rs if "cold_s" in r]
        busy = [r["others_cores"] for r in rs if r.get("others_cores") is not None]
        rows.append({
            "bench": bench, "n": n, "engine": eng, "cores": cores, "steps": steps,
            "loop_s": loop, "particle_steps_per_s": n * steps / loop,
            "z_end": statistics.median(z) if z else None,
            "cold_s": max(cold) if cold else None,
            "runs_s": [r["loop_s"] for r in rs],
            "others_cores_max": max(busy) if busy else None,
        })  # fmt: skip
    by = {(r["bench"], r["n"], r["engine"], r["cores"]): r for r in rows}
    for r in rows:
        ref = by.get((r["bench"], r["n"], "LIGGGHTS", r["cores"]))
        r["ratio_vs_liggghts"] = (ref["loop_s"] / r["loop_s"]
                                  if ref and r["engine"] == "TabletDEM" else None)  # fmt: skip
        one = by.get((r["bench"], r["n"], r["engine"], 1))
        r["parallel_efficiency"] = (one["loop_s"] / (r["cores"] * r["loop_s"])
                                    if one and r["cores"] > 1 else None)  # fmt: skip
    order = {"LIGGGHTS": 0, "TabletDEM": 1}
    rows.sort(key=lambda r: (r["bench"] != "settle", r["n"], order[r["engine"]], r["cores"]))
    return rows


def markdown_table(rows: list[dict]) -> str:
    def f(x, fmt):
        return "" if x is None else format(x, fmt)

    out = [
        "| bench | N | engine | ranks/threads | loop s (median) | particle-steps/s | "
        "TabletDEM/LIGGGHTS speed | 2-core par. eff. | Z_end | cold start s | runs (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        unit = "ranks" if r["engine"] == "LIGGGHTS" else "threads"
        mark = " *" if (r["others_cores_max"] or 0) > BUSY_CORES else ""
        out.append(
            f"| {r['bench']} | {r['n']:,} | {r['engine']} | {r['cores']} {unit} | "
            f"{r['loop_s']:.2f}{mark} | {r['particle_steps_per_s']:.3e} | "
            f"{f(r['ratio_vs_liggghts'], '.2f')} | {f(r['parallel_efficiency'], '.2f')} | "
            f"{f(r['z_end'], '.2f')} | {f(r['cold_s'], '.1f')} | "
            + ", ".join(f"{t:.2f}" for t in r["runs_s"]) + " |"
        )
    return "\n".join(out)


def _last_half_reldiff(ref: np.ndarray, other: np.ndarray, steps: int):
    """Max |F_o - F_ref| / |F_ref| over elapsed >= steps / 2 (F_o interpolated in step)."""
    sel = (ref[:, 0] >= steps / 2) & (ref[:, 0] >= other[:, 0].min()) & (
        ref[:, 0] <= other[:, 0].max())
    if not sel.any():
        return None, None
    f_o = np.interp(ref[sel, 0], other[:, 0], other[:, 2])
    z_o = np.interp(ref[sel, 0], other[:, 0], other[:, 1])
    denom = np.maximum(np.abs(ref[sel, 2]), 1e-12)
    return float(np.max(np.abs(f_o - ref[sel, 2]) / denom)), float(
        np.max(np.abs(z_o - ref[sel, 1])))


def compare_forces(a, lig_curves: dict, tdem_curves: dict) -> tuple[dict, str]:
    """Final punch forces of every run and curve differences against LIGGGHTS 1 rank."""
    report, lines = {}, []
    for n in sorted(set(lig_curves) | set(tdem_curves)):
        curves = {f"LIGGGHTS np{r} r{k}": c for (r, k), c in sorted(lig_curves.get(n, {}).items())}
        curves |= {f"TabletDEM t{t} r{k}": c for (t, k), c in sorted(tdem_curves.get(n, {}).items())}
        if not curves:
            continue
        ref_name = next((k for k in curves if k.startswith("LIGGGHTS")), None)
        entry = {"reference": ref_name, "runs": {}}
        lines.append(f"\nPunch force, compress N={n:,} ({a.steps} steps of a {FULL_STEPS}-step "
                     f"stroke; F_z of the particles on the punch):")  # fmt: skip
        lines.append("| run | final F_z (N) | final punch z (mm) | max rel. diff vs "
                     f"{ref_name or '-'} (last half) | max punch z diff (m) |")
        lines.append("| --- | --- | --- | --- | --- |")
        for name, c in curves.items():
            rd, zd = (None, None)
            if ref_name and name != ref_name:
                rd, zd = _last_half_reldiff(curves[ref_name], c, a.steps)
            entry["runs"][name] = {"final_force": float(c[-1, 2]), "final_z": float(c[-1, 1]),
                                   "max_rel_diff_last_half": rd, "max_z_diff": zd}  # fmt: skip
            lines.append(f"| {name} | {c[-1, 2]:.4g} | {c[-1, 1] * 1e3:.4f} | "
                         f"{'' if rd is None else f'{rd:.3f}'} | "
                         f"{'' if zd is None else f'{zd:.2e}'} |")  # fmt: skip
        tdem = [c for k, c in curves.items() if k.startswith("TabletDEM")]
        if len(tdem) > 1:
            same = all(t.shape == tdem[0].shape and np.array_equal(t[:, 2], tdem[0][:, 2])
                       for t in tdem)  # fmt: skip
            entry["tabletdem_runs_bit_identical"] = bool(same)
            lines.append(f"TabletDEM force curves identical across threads/repeats: {same}")
        report[n] = entry
        grid = sorted({int(s) for c in curves.values() for s in c[:, 0]})
        cols = [np.array(grid, float)]
        for c in curves.values():
            cols.append(np.interp(grid, c[:, 0], c[:, 2], left=np.nan, right=np.nan))
        np.savetxt(Path(a.out) / f"punch_force_compare_{n}.tsv", np.column_stack(cols),
                   delimiter="\t", header="step\t" + "\t".join(curves), comments="",
                   fmt="%.6g")  # fmt: skip
    return report, "\n".join(lines)


TSV_COLS = ["bench", "n", "engine", "cores", "rep", "steps", "loop_s", "particle_steps_per_s",
            "z_end", "final_force", "cold_s", "compile_est_s", "neighbour_builds", "others_cores",
            "load1", "ok", "error"]  # fmt: skip


def write_outputs(a, runs, rows, force_report, notes, info) -> None:
    out = Path(a.out)
    with open(out / "results.tsv", "w") as f:
        f.write("\t".join(TSV_COLS) + "\n")
        for r in runs:
            r = dict(r)
            if r.get("ok"):
                r["particle_steps_per_s"] = r["n"] * r["steps"] / r["loop_s"]
            f.write("\t".join("" if r.get(c) is None else str(r.get(c)) for c in TSV_COLS) + "\n")
    doc = {"machine": info, "args": vars(a), "summary": rows, "punch_force": force_report,
           "notes": notes, "runs": runs}  # fmt: skip
    (out / "results.json").write_text(json.dumps(doc, indent=1, default=str))


def main(argv=None) -> int:
    a = parse_args(argv)
    out = Path(a.out).resolve()
    a.out = str(out)
    out.mkdir(parents=True, exist_ok=True)
    info = machine_info()
    print(f"[bench] {info['cpu']} x{info['cores']}, out={out}", flush=True)
    runs: list = []
    notes: list = []
    beds = {}
    for n in sorted(set(_ints(a.sizes)) | set(_ints(a.compress_sizes))):
        beds[n] = bedmod.make_bed(n)
        bedmod.write_bed(beds[n], out)
    prep = out / "liggghts" / "prep"
    lig_curves = {} if a.skip_liggghts else run_liggghts(a, beds, out / "liggghts", prep, runs,
                                                          notes)  # fmt: skip
    if not a.skip_liggghts:
        info["liggghts"] = lig.version()
    tdem_curves = {} if a.skip_tabletdem else run_tabletdem(a, beds, out / "tabletdem", prep,
                                                             runs, notes)  # fmt: skip
    rows = summarize(runs)
    print("\n" + markdown_table(rows))
    print("\nTabletDEM/LIGGGHTS speed = particle-steps/s ratio at the same N and core count "
          "(> 1: TabletDEM faster); 2-core par. eff. = t(1) / (2 t(2)) of the same engine; "
          "cold start = TabletDEM first construction + warm-up run (compile or cache load); "
          f"* = other processes used > {BUSY_CORES} cores during a run (timing suspect).")
    force_report, text = compare_forces(a, lig_curves, tdem_curves)
    print(text)
    busy = [r for r in runs if (r.get("others_cores") or 0) > BUSY_CORES]
    if busy:
        notes.append(
            "machine busy (timings suspect) during: "
            + ", ".join(f"{r['engine']} {r['bench']} N={r['n']} cores={r['cores']} rep={r['rep']} "
                        f"({r['others_cores']:.2f} cores used by others)" for r in busy)
        )  # fmt: skip
    failed = [r for r in runs if not r.get("ok")]
    for r in failed:
        notes.append(f"FAILED {r['engine']} {r['bench']} N={r['n']} cores={r['cores']} "
                     f"rep={r['rep']}: {r.get('error')}")  # fmt: skip
    if notes:
        print("\nNotes:\n" + "\n".join(f"- {s}" for s in notes))
    write_outputs(a, runs, rows, force_report, notes, info)
    print(f"\nwritten: {out / 'results.tsv'}, {out / 'results.json'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
