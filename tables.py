"""Tables from results files: mean +- standard error of the average return per method.

    python tables.py results/navigation/case1/defaults results/navigation/case2/defaults

Reads every `case*_*_change*_seed*.json` that run.py wrote under the given directories and
prints a Markdown table like the paper's Table IV: one row per method, one column per
(case, directory), each cell the mean over the files (one file = one environment change
and seed) +- the standard error of that mean, and how many files it averages.
"""
import glob
import json
import os
import sys

import numpy as np

from run import METRIC_NAMES, PAPER_TABLE_IV


def mean_se(xs):
    """Mean and standard error (sample standard deviation / sqrt(n)); se = nan for n = 1."""
    xs = np.asarray(xs, dtype=float)
    se = xs.std(ddof=1) / np.sqrt(len(xs)) if len(xs) > 1 else float("nan")
    return float(xs.mean()), float(se)


def collect(directory):
    """{(case, metric): [average_return, ...]} of the results files under `directory`."""
    cells = {}
    for path in sorted(glob.glob(os.path.join(directory, "**", "case*_change*_seed*.json"),
                                 recursive=True)):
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
                row.append(f"{PAPER_TABLE_IV.get(case, {}).get(metric, float('nan')):.2f}")
        if any(row[1:]):
            rows.append(row)
    return "\n".join("| " + " | ".join(r) + " |" for r in [head, rule, *rows])


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    print(markdown(sys.argv[1:]))
