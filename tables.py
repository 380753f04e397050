"""Tables from results files: mean +- standard error of the average return per method.

    python tables.py results/navigation/case1/defaults results/navigation/case2/defaults
    python tables.py --runs results/navigation/case2/defaults     # one line per run
    python tables.py --runs --above -10 results/navigation/case1/defaults

Reads every `case*_*_change*_seed*.json` that run.py wrote under the given directories and
prints a Markdown table like the paper's Table IV: one row per method, one column per
(case, directory), each cell the mean over the files (one file = one environment change
and seed) +- the standard error of that mean, and how many files it averages.  `--runs` prints one line per results file instead: its
first (the jump-start), average and final return, the first generation whose return is
above a level (`--above R`, default ESCAPED: an agent stuck below Case II's square, at
least 0.7 from the goal, cannot get above it), and how spread out the population was
over the first 50 generations (median novelty range and largest weight); then one line
per method: mean first and final return, and how many runs got above the level.
"""
import glob
import json
import os
import sys

import numpy as np

from run import METHOD_NAMES, PAPER, case_name


def mean_se(xs):
    """Mean and standard error (sample standard deviation / sqrt(n)); se = nan for n = 1."""
    xs = np.asarray(xs, dtype=float)
    se = xs.std(ddof=1) / np.sqrt(len(xs)) if len(xs) > 1 else float("nan")
    return float(xs.mean()), float(se)


ESCAPED = -50.0


def files(directory):
    return sorted(glob.glob(os.path.join(directory, "**", "case*_change*_seed*.json"), recursive=True))


def first_above(returns, level):
    """1-based generation of the first return above `level`, or None."""
    return next((g + 1 for g, r in enumerate(returns) if r is not None and r > level), None)


def runs(directories, level=ESCAPED):
    """One line per results file, then one per (case, metric): see the module docstring."""
    lines = [f"| file | first | average | final | first gen > {level:g} | novelty range | largest weight |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    summary = {}
    for d in directories:
        for path in files(d):
            with open(path) as fh:
                r = json.load(fh)
            rets, p = r["returns"], r.get("population")     # older files have no population
            g = first_above(rets, level)
            spread = (f"{np.median(np.subtract(p['novelty_max'][:50], p['novelty_min'][:50])):.3f} | "
                      f"{np.median(p['max_weight'][:50]):.2f}") if p else "- | -"
            lines.append(f"| {os.path.relpath(path, d)} | {rets[0]:.2f} | {r['average_return']:.2f} | "
                         f"{r['final_return']:.2f} | {g or '-'} | {spread} |")
            summary.setdefault((d, case_key(r), r["metric"]), []).append((rets[0], r["final_return"], g))
    lines += ["", f"| results | method | runs | first | final | runs above {level:g} | median first gen above |",
              "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    order = list(METHOD_NAMES)
    for (d, case, metric), xs in sorted(summary.items(), key=lambda kv: (kv[0][:2], order.index(kv[0][2]))):
        first, final, gens = zip(*xs)
        hit = [g for g in gens if g]
        lines.append(f"| {d} | {METHOD_NAMES[metric]} | {len(xs)} | {np.mean(first):.2f} | "
                     f"{np.mean(final):.2f} | {len(hit)} | {np.median(hit) if hit else '-'} |")
    return "\n".join(lines)


def case_key(r):
    """A results file's table column: its case, or '1-disc' for the discrepancy study."""
    return r["case"] + ("-disc" if r.get("discrepancy") else "")


def collect(directory):
    """{(case, metric): [average_return, ...]} of the results files under `directory`."""
    cells = {}
    for path in files(directory):
        with open(path) as fh:
            r = json.load(fh)
        cells.setdefault((case_key(r), r["metric"]), []).append(r["average_return"])
    return cells


def markdown(directories):
    columns = [(d, collect(d)) for d in directories]
    head, rule, rows = ["method"], ["---"], []
    for d, cells in columns:
        for case in sorted({c for c, _ in cells}):
            head += [f"{case_name(case)} ({os.path.basename(os.path.normpath(d))})", "paper"]
            rule += ["---:", "---:"]
    for metric, name in METHOD_NAMES.items():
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
    args = sys.argv[1:]
    if not args or args == ["--runs"]:
        sys.exit(__doc__)
    if args[0] != "--runs":
        print(markdown(args))
    elif args[1] == "--above":
        print(runs(args[3:], float(args[2])))
    else:
        print(runs(args[1:]))
