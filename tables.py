"""Tables from results files: mean +- standard error of the average return per method.

    python tables.py results/navigation/case1/defaults results/navigation/case2/defaults
    python tables.py --runs results/navigation/case2/defaults     # one line per run

Reads every `case*_*_change*_seed*.json` that run.py wrote under the given directories and
prints a Markdown table like the paper's Table IV: one row per method, one column per
(case, directory), each cell the mean over the files (one file = one environment change
and seed) +- the standard error of that mean, and how many files it averages.  `--runs` prints one line per results file instead: its
average and final return, whether it "escaped" (final return above ESCAPED, which an agent
stuck below Case II's square, at least 0.7 from the goal, cannot reach), and how spread out
the population was over the first 50 generations (median novelty range and largest weight).
"""
import glob
import json
import os
import sys

import numpy as np

from run import METRIC_NAMES, PAPER


def mean_se(xs):
    """Mean and standard error (sample standard deviation / sqrt(n)); se = nan for n = 1."""
    xs = np.asarray(xs, dtype=float)
    se = xs.std(ddof=1) / np.sqrt(len(xs)) if len(xs) > 1 else float("nan")
    return float(xs.mean()), float(se)


ESCAPED = -50.0


def files(directory):
    return sorted(glob.glob(os.path.join(directory, "**", "case*_change*_seed*.json"), recursive=True))


def runs(directories):
    """One line per results file (see the module docstring)."""
    lines = ["| file | average | final | escaped | novelty range | largest weight |",
             "| --- | ---: | ---: | :---: | ---: | ---: |"]
    for d in directories:
        for path in files(d):
            with open(path) as fh:
                r = json.load(fh)
            p, final = r["population"], r["final_return"]
            spread = np.median(np.subtract(p["novelty_max"][:50], p["novelty_min"][:50]))
            lines.append(f"| {os.path.relpath(path, d)} | {r['average_return']:.2f} | {final:.2f} | "
                         f"{'yes' if final > ESCAPED else 'no'} | {spread:.3f} | "
                         f"{np.median(p['max_weight'][:50]):.2f} |")
    return "\n".join(lines)


def collect(directory):
    """{(case, metric): [average_return, ...]} of the results files under `directory`."""
    cells = {}
    for path in files(directory):
        with open(path) as fh:
            r = json.load(fh)
        cells.setdefault((r["case"], r["metric"]), []).append(r["average_return"])
    return cells


def markdown(directories):
    columns = [(d, collect(d)) for d in directories]
    head, rule, rows = ["method"], ["---"], []
    for d, cells in columns:
        for case in sorted({c for c, _ in cells}):
            head += [f"Case {case} ({os.path.basename(os.path.normpath(d))})", "paper"]
            rule += ["---:", "---:"]
    for metric, name in METRIC_NAMES.items():
        row = [name]
        for d, cells in columns:
            for case in sorted({c for c, _ in cells}):
                xs = cells.get((case, metric))
                row.append(f"{mean_se(xs)[0]:.2f} +- {mean_se(xs)[1]:.2f} (n={len(xs)})" if xs else "")
                row.append(f"{PAPER.get(case, {}).get(metric, float('nan')):.2f}")
        if any(row[1:]):
            rows.append(row)
    return "\n".join("| " + " | ".join(r) + " |" for r in [head, rule, *rows])


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1:] == ["--runs"]:
        sys.exit(__doc__)
    print(runs(sys.argv[2:]) if sys.argv[1] == "--runs" else markdown(sys.argv[1:]))
