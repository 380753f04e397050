"""The real cost of the protocol, per table and column, from what its runs left on disk,
beside benchmark.py --protocol's estimate (issue on the full protocol).

    python results/protocol_cost.py            # reads results/protocol/table*.log and the results files

- job seconds: the wall-clock of each finished job as the protocol logged it ("[i/n] ...
  (N s)"): pre-training, the universal policies and every method's adaptation of one
  (run, seed).  Each job runs on one worker, two at once on this 2-core machine, so the
  sum is the CPU time (within the slowdown of two processes sharing the machine).
- adaptation seconds: the sum of the results files' `seconds` (adaptation only).
- wall-clock: per table, the time between its log's "== Table N" line and its last
  finished job, summed over the sessions that ran it (a session's end stops what runs;
  the unfinished jobs' work is lost and not counted).
"""
import glob
import json
import os
import re
from collections import defaultdict
from datetime import datetime

ROOT = os.path.join(os.path.dirname(__file__), "protocol")
JOB = re.compile(r"^\[\d+/\d+\] (\S+) env-seed (\d+) seed (\d+): .* \((\d+) s\)$")
# benchmark.py --protocol --cases, CPU-hours for 10 changes x 3 seeds of each column (all
# nine methods), the two runs recorded in results/speed.txt (a fast and a slow host)
ESTIMATE = {"1": (0.50, 0.92), "2": (2.71, 5.08), "1-disc": (0.37, 0.70), "3": (1.46, 2.72),
            "swimmer": (3.14, 4.53), "hopper": (3.95, 8.20), "halfcheetah": (1.99, 3.78)}


def stamp(line):
    return datetime.strptime(line.split(", ")[-1].strip(), "%Y-%m-%dT%H:%M:%SZ")


def from_log(path):
    """{column: {(run, seed): seconds}}, wall-clock seconds (from the log's own lines)."""
    jobs, wall, start, last = defaultdict(dict), 0.0, None, None
    mtime = datetime.utcfromtimestamp(os.path.getmtime(path))
    for line in open(path):
        if line.startswith("== Table") and "ended" not in line:
            if start is not None and last is not None:
                wall += (last - start).total_seconds()
            start, last = stamp(line), None
        elif line.startswith("== Table"):
            last = stamp(line)
        else:
            m = JOB.match(line.strip())
            if m:
                column, run, seed, secs = m.groups()
                jobs[column.removeprefix("case")][(int(run), int(seed))] = int(secs)
                last = mtime           # a job line has no time of its own: the log's last write bounds it
    if start is not None and last is not None:
        wall += (last - start).total_seconds()
    return jobs, wall


def adaptation_seconds(column):
    total, n = 0.0, 0
    for p in glob.glob(os.path.join(ROOT, f"case{column}", "*.json")):
        try:
            total += json.load(open(p)).get("seconds") or 0.0
            n += 1
        except (OSError, ValueError):
            pass
    return total, n


def main():
    print("| table | column | jobs | job CPU-hours | per (run, seed) | wall-clock h (table) |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    per_column = defaultdict(float)
    for log in sorted(glob.glob(os.path.join(ROOT, "table*.log"))):
        table = os.path.basename(log)[5:-4]
        jobs, wall = from_log(log)
        for i, (column, done) in enumerate(sorted(jobs.items())):
            secs = sum(done.values())
            per_column[column] += secs
            print(f"| {table} | {column} | {len(done)} | {secs / 3600:.2f} | {secs / len(done):.0f} s | "
                  + (f"{wall / 3600:.2f} |" if i == 0 else "|"))
    print()
    print("| column | job CPU-hours, all tables | adaptation CPU-hours (results files) | files | "
          "estimate for 10 x 3, all nine methods |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for column, secs in sorted(per_column.items()):
        adapt, n = adaptation_seconds(column)
        lo, hi = ESTIMATE.get(column, (float("nan"),) * 2)
        print(f"| {column} | {secs / 3600:.2f} | {adapt / 3600:.2f} | {n} | {lo:.2f}-{hi:.2f} |")


if __name__ == "__main__":
    main()
