"""What picking runs can do to a navigation cell (the paper's Table IV was computed on
picked runs: docs/paper-notes.md, "How the paper's numbers were computed").

    python -m reproduce.reading.selection 1=results/protocol/case1 2=results/protocol/case2 2=results/case2-500gen/protocol/case2

Each TAG=DIR is one set of environment changes with seed 0 each (the protocol's seed 0
of runs 0..N-1: `python run.py --table 4 --runs N --seeds 1`); a tag may come more than
once (the same changes at other settings).  Per set and method (FS, CA, -N, -Qu, -Mix):
the mean over all N changes +- its standard error, and the mean over the K changes on
which the picking method did best (K and the picking method as the authors' table: Case
I 10 changes by -Mix, Case II 5 by -N), the same changes for every method, beside the
paper's number.  We cannot know how the authors picked; this measures how far picking
the best K of N moves a cell.  For Case II also: on how many changes each method
escapes (Wilson 95% interval over changes) and at which generation.
"""
import sys

import numpy as np

from machinery import console
from names import METRICS, METHOD_NAMES, PAPER, case_name
from reproduce.reading import resultset, stats

PROG = "python -m reproduce.reading.selection"
PICK = {"1": ("mix", 10), "2": ("n", 5), "3": ("mix", 10)}     # the authors' rows kept per table


def selection_table(tag, directory):
    """The lines of one set's table (see the module docstring)."""
    rs = resultset.load(directory, seeds=1)
    if not rs:
        raise resultset.Refused(f"{directory}: no results files of seed 0")
    gens = sorted({len(r["returns"]) for r in rs})
    by = {m: dict(zip(*stats.by_change(rs, m))) for m in METRICS}
    picker, k = PICK[tag]
    if not by[picker]:
        raise resultset.Refused(f"{directory}: no results files of {METHOD_NAMES[picker]} (seed 0), the method "
                                f"that picks {case_name(tag)}'s changes")
    common = sorted(set.intersection(*(set(v) for v in by.values() if v)))
    best = sorted(common, key=lambda c: -by[picker][c])[:k]
    lines = [f"### {case_name(tag)}: {directory} ({len(common)} changes x seed 0, "
             f"{'/'.join(map(str, gens))} generations)", "",
             f"| method | all {len(common)} changes | the {k} where {METHOD_NAMES[picker]} did best | paper |",
             "| --- | ---: | ---: | ---: |"]
    for m in METRICS:
        if not by[m]:
            continue
        every = stats.mean_se([by[m][c] for c in common])
        picked = stats.mean_se([by[m][c] for c in best])
        lines.append(f"| {METHOD_NAMES[m]} | {every[0]:.2f} +- {every[1]:.2f} | {picked[0]:.2f} +- {picked[1]:.2f} "
                     f"| {PAPER[tag][m]:.2f} |")
    lines += ["", f"The {k} changes (env seeds): {', '.join(str(c[0]) for c in sorted(best))}."]
    if tag == "2":
        lines += ["", f"Escapes over the {len(common)} changes (the return of theta passed the escape level):", "",
                  "| method | changes escaped | Wilson 95% | first escape generation (median, range) |",
                  "| --- | ---: | ---: | ---: |"]
        for m in METRICS:
            firsts = [stats.first_above(r["returns"], stats.escape_level(r)) for r in rs
                      if r["metric"] == m and (resultset.run_of(r), r.get("change", 1)) in common]
            hit = [g for g in firsts if g]
            lo, hi = stats.wilson_interval(len(hit), len(firsts))
            when = f"{np.median(hit):.0f} ({min(hit)}-{max(hit)})" if hit else "-"
            lines.append(f"| {METHOD_NAMES[m]} | {len(hit)}/{len(firsts)} | {lo:.2f}-{hi:.2f} | {when} |")
    return lines


def main(argv=None):
    return console.run(command, sys.argv[1:] if argv is None else argv, PROG)


def command(argv):
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    if not argv:
        console.say(PROG, f"error: give at least one TAG=DIR, TAG one of {', '.join(PICK)} (--help says more)")
        return 2
    sets = []
    for a in argv:
        tag, eq, d = a.partition("=")
        if not eq or tag not in PICK or not d:
            console.say(PROG, f"error: {a!r} is not TAG=DIR with TAG one of {', '.join(PICK)}")
            return 2
        sets.append((tag, d))
    try:
        out = []
        for tag, d in sets:
            out += selection_table(tag, d) + [""]
    except resultset.Refused as exc:
        console.say(PROG, f"refused: {exc}")
        return 2
    print("\n".join(out).rstrip())
    return 0


if __name__ == "__main__":
    sys.exit(main())
