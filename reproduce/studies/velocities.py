"""What the robots' goal-velocity distribution does to the returns and to the ranking of
the nine methods (issue on the full protocol, Table VII): the same environment changes
(runs 0-2, seed 0 each) drawn uniformly over each robot's range and as the authors' task
files, every method, beside the paper.

    python -m reproduce.studies.velocities > results/locomotion/velocities.md

Uniform: results/locomotion/ROBOT (bash reproduce/recipes/run_locomotion.sh 0 2 and
reproduce/recipes/run_baselines.sh ROBOT 0 2, with --goal-velocities uniform).  The authors'
velocities: the earlier Table VII set (results/locomotion/authors-10x1/caseROBOT, made by
`bash reproduce/recipes/run_protocol.sh 7:1` when `--goal-velocities authors` was the robots'
default), its runs 0-2 with seed 0 (there `--seed r`, as the uniform set's).
One difference besides v_g: the uniform set's baselines train their universal policy with
seed r in run r, the protocol's with seed 0 in every run (`--universal-seed 0`).

The jump-start: the return of the first adaptation generation (mean over the runs).
Ranking agreement: Kendall's tau (the fraction of method pairs in the same order minus the
fraction in the opposite order, 1 = the same order) of our nine means against the paper's.
Also checks that the protocol's IW-IES files of runs 0-2 equal those of
`bash reproduce/recipes/run_locomotion.sh 0 2 authors` (results/locomotion/velocities-authors), run
separately.
"""
import os
import sys

import numpy as np

from machinery import console
from reproduce.reading import resultset, stats
from names import BASELINES, METHOD_NAMES, METRICS, PAPER, ROBOTS

HERE = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "results")
METHODS = list(BASELINES) + list(METRICS)


kendall_tau = stats.kendall_tau


def seed0_of_runs(runs):
    """keep(results file): seed 0 of the given runs (run r's seed 0 is `--seed r`)."""
    return lambda r: resultset.run_of(r) in runs and r["seed"] == resultset.run_of(r)


def seed0_files(directory, runs):
    return resultset.load(directory, seed0_of_runs(runs))


def per_run(results, key=lambda r: r["average_return"]):
    """{method: [key(results file) of run r, ...]} over the runs every method has (default
    key: the average return; the jump-start is r["returns"][0])."""
    got = {m: {resultset.run_of(r): key(r) for r in results if r["metric"] == m} for m in METHODS}
    got = {m: v for m, v in got.items() if v}
    common = sorted(set.intersection(*(set(v) for v in got.values()))) if got else []
    return {m: [v[r] for r in common] for m, v in got.items()}


def means(runs_of):
    return {m: (*stats.mean_se(xs), len(xs)) for m, xs in runs_of.items()}


def tau_band(runs_of, paper, n_boot=2000, seed=0):
    """Kendall's tau of the methods' means against the paper's, and its 95% bootstrap
    interval over the runs (the same resampled runs for every method: they are paired)."""
    ms = [m for m in METHODS if m in runs_of]
    x = np.array([runs_of[m] for m in ms])                    # methods x runs
    ref = [paper[m] for m in ms]
    rng = np.random.default_rng(seed)
    boot = [kendall_tau(x[:, rng.integers(x.shape[1], size=x.shape[1])].mean(1), ref) for _ in range(n_boot)]
    return kendall_tau(x.mean(1), ref), *np.percentile(boot, [2.5, 97.5]), len(ms)


def ranking(cells):
    return " > ".join(METHOD_NAMES[m] for m in sorted(cells, key=lambda m: -cells[m]))


def same_files(a_results, b_results):
    """(files compared, largest |difference| of their per-generation returns)."""
    a = {(r["metric"], r["seed"]): r for r in a_results}
    b = {(r["metric"], r["seed"]): r for r in b_results}
    both = sorted(set(a) & set(b))
    worst = max((float(np.max(np.abs(np.subtract(a[k]["returns"], b[k]["returns"]))))
                 for k in both), default=float("nan"))
    return len(both), worst


def robot_report(robot, runs):
    files = {"uniform": seed0_files(os.path.join(HERE, "locomotion", robot), runs),
             "authors": seed0_files(os.path.join(HERE, "locomotion", "authors-10x1", f"case{robot}"), runs)}
    uniform_runs, authors_runs = per_run(files["uniform"]), per_run(files["authors"])
    uniform, authors = means(uniform_runs), means(authors_runs)
    paper = PAPER[robot]
    lines = [f"## {robot}, runs {', '.join(map(str, runs))} (seed 0 each)", "",
             "| method | uniform | authors' | authors' - uniform | jump-start uniform | authors' | paper |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    jump = [means(per_run(files[k], key=lambda r: r["returns"][0])) for k in ("uniform", "authors")]
    for m in METHODS:
        u, a = uniform.get(m), authors.get(m)
        cell = lambda x: f"{x[0]:.2f} +- {x[1]:.2f} ({x[2]})" if x else "-"
        shift = f"{a[0] - u[0]:+.2f}" if u and a else "-"
        starts = " | ".join(f"{j[m][0]:.1f}" if m in j else "-" for j in jump)
        lines.append(f"| {METHOD_NAMES[m]} | {cell(u)} | {cell(a)} | {shift} | {starts} | {paper[m]:.2f} |")
    lines.append("")
    for name, cells, runs_of in (("uniform", uniform, uniform_runs), ("authors'", authors, authors_runs)):
        if len(cells) > 1:
            tau, lo, hi, k = tau_band(runs_of, paper)
            lines.append(f"- {name}: {ranking({m: v[0] for m, v in cells.items()})}; Kendall's tau "
                         f"against the paper {tau:+.2f} (95% bootstrap over the runs [{lo:+.2f}, {hi:+.2f}], {k} methods)")
    lines.append(f"- paper: {ranking({m: paper[m] for m in METHODS})}")
    separate = seed0_files(os.path.join(HERE, "locomotion", "velocities-authors", robot), runs)
    n, worst = same_files(files["authors"], separate)
    lines.append(f"- the protocol's IW-IES files against run_locomotion.sh authors: {n} compared, "
                 f"largest |difference| of a generation's return {worst:.2g}")
    return "\n".join(lines)


PROG = "python -m reproduce.studies.velocities"


def main(argv=None):
    return console.command(command, argv, PROG)


def command(argv):
    if {"-h", "--help"} & set(argv):
        print(__doc__)
        return 0
    if not all(r.isdigit() for r in argv):
        console.say(PROG, "error: the arguments are run numbers (0 1 2 ...)")
        return 2
    try:
        report(argv)
    except resultset.Refused as exc:
        console.say(PROG, f"refused: {exc}")
        return 2
    return 0


def report(argv):
    runs = [int(r) for r in argv] or [0, 1, 2]
    print("# The robots' goal velocities: uniform draws against the authors' task files\n")
    print("`python -m reproduce.studies.velocities" + (" " + " ".join(argv) if argv else "")
          + "`: a cell is the mean +- standard error over the runs (changes) it has (n).\n")
    print("\n\n".join(robot_report(robot, runs) for robot in ROBOTS))
    print("\n## Table VII, every run of the protocol (the authors' velocities)\n")
    for robot in ROBOTS:
        all_runs = per_run(seed0_files(os.path.join(HERE, "locomotion", "authors-10x1", f"case{robot}"), range(1000)))
        if len(all_runs) > 1:
            tau, lo, hi, k = tau_band(all_runs, PAPER[robot])
            print(f"- {robot}: {ranking({m: np.mean(v) for m, v in all_runs.items()})}; Kendall's tau against "
                  f"the paper {tau:+.2f} (95% bootstrap over the {len(next(iter(all_runs.values())))} runs "
                  f"[{lo:+.2f}, {hi:+.2f}], {k} methods)")


if __name__ == "__main__":
    sys.exit(main())
