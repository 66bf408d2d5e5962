"""Where a Snakemake run's time went: the job timeline and busy time per rule from its log.

Reads the log Snakemake prints (``snakemake --cores 2 > pipe.log 2>&1``, or a file of
``.snakemake/log/``), pairs every job's start stamp with its ``Finished jobid`` stamp and prints
the wall time, the busy job-seconds, the utilisation of the cores and per rule the number of
jobs, their sum, mean and largest duration (whole seconds: Snakemake's stamps are)::

    python benchmarks/pipeline_timeline.py pipe.log [--cores 2] [--jobs]

``--jobs`` also lists every job: start and end [s from the first start], duration, rule and
wildcards.  A utilisation near 1 means the schedule leaves nothing to gain; then only cheaper
jobs make the run shorter.
"""

from __future__ import annotations

import argparse
import re
from datetime import datetime

STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ [\d:]+ \d{4})\]$")
RULE = re.compile(r"^(?:local)?rule (\w+):")
JOBID = re.compile(r"^\s+jobid: (\d+)")
WILDCARDS = re.compile(r"^\s+wildcards: (.*)")
FINISHED = (re.compile(r"^Finished jobid: (\d+)"), re.compile(r"^Finished job (\d+)\."))


def parse(lines) -> dict:
    """``{jobid: {rule, start, end, wildcards}}`` (datetimes; ``end`` missing while running)."""
    stamp, jobs, cur = None, {}, None
    for ln in lines:
        if m := STAMP.match(ln):
            stamp = datetime.strptime(m.group(1), "%a %b %d %H:%M:%S %Y")
        elif m := RULE.match(ln):
            cur = {"rule": m.group(1), "start": stamp, "wildcards": ""}
        elif (m := JOBID.match(ln)) and cur is not None:
            jobs[int(m.group(1))] = cur
        elif (m := WILDCARDS.match(ln)) and cur is not None:
            cur["wildcards"] = m.group(1)
        elif m := (FINISHED[0].match(ln) or FINISHED[1].match(ln)):
            if int(m.group(1)) in jobs:
                jobs[int(m.group(1))]["end"] = stamp
            cur = None
    return jobs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--jobs", action="store_true", help="list every job")
    a = ap.parse_args(argv)
    with open(a.log) as f:
        jobs = parse(f.read().splitlines())
    done = [j for j in jobs.values() if "end" in j]
    if not done:
        raise SystemExit(f"{a.log}: no finished job found (is it a Snakemake log?)")
    t0 = min(j["start"] for j in jobs.values())
    per_rule: dict[str, list[float]] = {}
    for j in sorted(jobs.values(), key=lambda j: j["start"]):
        s = (j["start"] - t0).total_seconds()
        e = (j["end"] - t0).total_seconds() if "end" in j else float("nan")
        if "end" in j:
            per_rule.setdefault(j["rule"], []).append(e - s)
        if a.jobs:
            print(f"{s:7.0f} {e:7.0f} {e - s:6.0f}  {j['rule']:24s} {j['wildcards']}")
    wall = max((j["end"] - t0).total_seconds() for j in done)
    busy = sum(sum(v) for v in per_rule.values())
    running = len(jobs) - len(done)
    print(f"wall {wall:.0f} s, busy {busy:.0f} job-s, utilisation {busy / (a.cores * wall):.2f} of "
          f"{a.cores} cores" + (f" ({running} jobs still running)" if running else ""))  # fmt: skip
    for rule, d in sorted(per_rule.items(), key=lambda kv: -sum(kv[1])):
        mean = sum(d) / len(d)
        print(f"  {rule:24s} n {len(d):3d}  sum {sum(d):6.0f}  mean {mean:5.0f}  max {max(d):5.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
