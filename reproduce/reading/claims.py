"""The paper's claims, each judged on our results files by one rule, and every cell held
against the paper's number by one test.

    python -m reproduce.reading.claims [--changes A-B] [--seeds S] 1=DIR 2=DIR 3=DIR 1-disc=DIR swimmer=DIR ... [table5=DIR]

TAG=DIR: a column's results directory, as tables.py takes them; table5: Table V's root
(`python run.py --table 5`); --changes, --seeds: which environment changes and seeds
(tables.py's).  This file is the only implementation of the rule docs/report.md states:

- The unit is the environment change: a change's value is the mean over its seeds, and
  every standard error is over changes.
- A comparison "A beats B" is HELD when the paired difference A - B over the changes both
  ran is more than two standard errors above 0, NOT HELD when it is more than two below,
  else UNDECIDED.  A claim made of several comparisons is HELD when all are, NOT HELD
  when any is, else UNDECIDED.
- Escapes (Case II) are counted per change: a change's value is the fraction of its seeds
  whose return ever passed the escape level; "A escapes more than B" is then a comparison
  as above.
- "Our value agrees with the paper's": the paper's number lies within our mean +- two
  standard errors over changes; otherwise it DIFFERS, by how much.  Every cell, the same.
- Table V is the exception, named as such: one timing per cell has no standard error, so
  its claim is a stated threshold (10%).
"""
import sys

import numpy as np

from machinery import console
from names import METHOD_NAMES, PAPER, ROBOTS, case_name
from reproduce.reading import resultset, stats, tables
from reproduce.reading.resultset import Refused
from reproduce.reading.stats import views_of
from reproduce.reading.tables import BASE, VIEW_NAMES

PROG = "python -m reproduce.reading.claims"
VERDICT = {True: "HELD", False: "NOT HELD", None: "UNDECIDED"}


def decide(d, se):
    """The rule: True beyond +2 se, False beyond -2 se, None (undecided) in between or
    without a standard error (one change)."""
    if not np.isfinite(se):
        return None
    return True if d > 2 * se else False if d < -2 * se else None


def combine(verdicts):
    """All HELD: HELD; any NOT HELD: NOT HELD; else UNDECIDED."""
    verdicts = list(verdicts)
    return False if False in verdicts else True if verdicts and all(verdicts) else None


class Part:
    """One decided comparison: its verdict, the evidence in full and in short, and its
    distance from 0 in standard errors (z; -inf without a standard error)."""

    def __init__(self, verdict, text, short, z):
        self.verdict, self.text, self.short, self.z = verdict, text, short, z


def distance(d, se):
    """z of a difference: d / se; +-inf when se is 0 and d is not (decided either way);
    -inf without a standard error or with nothing to decide (undecided, sorted first)."""
    if np.isfinite(se) and se > 0:
        return d / se
    return float(np.sign(d)) * float("inf") if se == 0 and d else float("-inf")


def compare(results, a, b, key):
    """The Part "a beats b": the paired difference over changes, decided."""
    common = stats.common_files(results, a, b, key)          # the runs the difference pairs
    d, se, n = stats.paired_difference(common, a, b, key)
    seeds = stats.seeds_per_change(common, a)
    diff = f"{METHOD_NAMES[a]} - {METHOD_NAMES[b]} {d:+.2f} +- {se:.2f}"
    return Part(decide(d, se), f"{diff} ({n} changes x {seeds})", f"{diff} ({n}x{seeds})", distance(d, se))


def weakest(parts):
    """The part that decides a claim made of several: a NOT HELD part if there is one, else
    an UNDECIDED one, else the closest call; among parts of one verdict the lowest z."""
    rank = {False: 0, None: 1, True: 2}
    return min(parts, key=lambda part: (rank[part.verdict], part.z))


def escape_fraction(results, level=None):
    """A results-file key: 1 if its return ever passed Case II's escape level, else 0."""
    def key(r):
        return float(stats.first_above(r["returns"], stats.escape_level(r) if level is None else level) is not None)
    return key


def escape_counts(results, method, key):
    """(changes with an escape in some seed, changes, seeds that escaped, seeds)."""
    changes, fractions = stats.by_change(results, method, key)
    files = [r for r in results if r["metric"] == method]
    return sum(f > 0 for f in fractions), len(changes), int(sum(key(r) for r in files)), len(files)


class Claims:
    """Collects the verdicts: `lines` in full; `entries` (claim, verdict, short evidence)
    and `cells` (column, agree, of) for a summary (verdicts.py's README table)."""

    def __init__(self):
        self.lines, self.entries, self.cells = [], [], []

    def say(self, verdict, claim, evidence, short, tail=""):
        self.lines.append(f"- {VERDICT[verdict]}: {claim} ({evidence}){tail}")
        self.entries.append((claim, verdict, short))

    def text(self):
        return "\n".join(self.lines + [""] + agreement_lines(self.cells))


def judge(where, runtime=None, changes=None, seeds=None):
    """Every claim the results under `where` ({tag: directory}) can speak to, one line each,
    then the agreement of every cell with the paper's.  runtime: Table V's root."""
    return collect(where, runtime, changes, seeds).text()


def collect(where, runtime=None, changes=None, seeds=None):
    """The Claims of judge (which prints them)."""
    res = {tag: resultset.load(d, changes=changes, seeds=seeds, tag=tag) for tag, d in where.items()}
    out = Claims()
    for tag, rs in res.items():                          # IW-IES-Mix best in every domain
        for view in views_of(tag, rs):
            key = lambda r, v=view: stats.value(r, v)   # noqa: E731
            means = {m: np.mean(x) for m in METHOD_NAMES if (x := stats.per_run(rs, m, key)[0])}
            if "mix" not in means or len(means) < 2:
                continue
            rival = max((m for m in means if m != "mix"), key=means.get)
            part = compare(rs, "mix", rival, key)
            out.say(part.verdict, f"{case_name(tag)}{VIEW_NAMES[view]}: IW-IES-Mix has the best average return",
                    f"the best other is {METHOD_NAMES[rival]}; {part.text}", part.short)
    if "2" in res:                                       # Case II: the novelty variants escape
        rs, key = res["2"], escape_fraction(res["2"])
        have = [m for m in ("n", "mix", "ca", "qu", "fs") if any(r["metric"] == m for r in rs)]
        novel, plain = [m for m in have if m in ("n", "mix")], [m for m in have if m in ("ca", "qu", "fs")]
        if novel and plain:
            parts = [compare(rs, a, b, key) for a in novel for b in plain]
            counts = ", ".join("{} {}/{} changes ({}/{} seeds)".format(METHOD_NAMES[m], *escape_counts(rs, m, key))
                               for m in have)
            out.say(combine(x.verdict for x in parts), "Case 2: the novelty variants escape the square more "
                    "often than CA, -Qu and FS", "per change, the fraction of its seeds whose return passed the "
                    f"escape level; {'; '.join(x.text for x in parts)}", weakest(parts).short, f". Escaped: {counts}")
    for tag, rs in res.items():                          # Case I and the robots: Qu, Mix > CA > FS
        if tag not in ("1", *ROBOTS):
            continue
        for view in views_of(tag, rs):
            key = lambda r, v=view: stats.value(r, v)   # noqa: E731
            if not all(any(r["metric"] == m for r in rs) for m in ("fs", "ca", "qu", "mix")):
                continue
            parts = [compare(rs, a, b, key) for a, b in (("qu", "ca"), ("mix", "ca"), ("ca", "fs"))]
            out.say(combine(x.verdict for x in parts), f"{case_name(tag)}{VIEW_NAMES[view]}: -Qu and -Mix beat CA, "
                    "which beats FS", "; ".join(x.text for x in parts), weakest(parts).short)
            part = compare(rs, "mix", "qu", key)
            out.say(part.verdict, f"{case_name(tag)}{VIEW_NAMES[view]}: -Mix beats -Qu, by the paper's small margin",
                    f"paper {PAPER[tag]['mix'] - PAPER[tag]['qu']:+.2f}; ours {part.text}", part.short)
    if "1" in res and "1-disc" in res:                   # Table III: the lead grows with discrepancy
        leads = {}
        for tag in ("1", "1-disc"):
            means = {m: np.mean(x) for m in BASE if (x := stats.per_run(res[tag], m)[0])}
            if means and any(r["metric"] == "mix" for r in res[tag]):
                best = max(means, key=means.get)
                leads[tag] = (best, *stats.paired_difference(res[tag], "mix", best))
        if len(leads) == 2:
            (b0, d0, s0, n0), (b1, d1, s1, n1) = leads["1"], leads["1-disc"]
            growth, se = d1 - d0, float(np.hypot(s0, s1))     # two sets of changes: independent
            out.say(decide(growth, se), "Table III: IW-IES-Mix's lead over the best baseline grows with "
                    "discrepancy", f"without: over {METHOD_NAMES[b0]} {d0:+.2f} +- {s0:.2f}, {n0} changes; with: "
                    f"over {METHOD_NAMES[b1]} {d1:+.2f} +- {s1:.2f}, {n1} changes; growth {growth:+.2f} +- {se:.2f}",
                    f"growth {growth:+.2f} +- {se:.2f}")
    if runtime:
        secs = resultset.runtime(runtime)
        gaps = [abs(s[m] / s["ca"] - 1) for s in secs.values() for m in s if "ca" in s]
        if gaps:
            out.say(max(gaps) <= 0.1, "Table V (a stated threshold, not the rule: one timing per cell): "
                    "weighting costs no measurable runtime", f"largest difference from CA at the same worker "
                    f"count {100 * max(gaps):.1f}%; held if <= 10%", f"largest gap {100 * max(gaps):.1f}% (<= 10%)")
    out.cells = agreement(res)
    return out


def agreement_lines(cells):
    """The lines of agreement's cells."""
    lines = ["Cells against the paper (agrees: the paper's number lies within our mean +- two "
             "standard errors over changes):"]
    for column, agree, differ in cells:
        lines.append(f"- {column}: {len(agree)} of {len(agree) + len(differ)} "
                     f"agree ({', '.join(agree) or 'none'}); differ (ours - paper): {', '.join(differ) or 'none'}")
    return lines


def agreement(res):
    """Per column and view: (column, the methods whose cell agrees with the paper's number
    (it lies within our mean +- 2 standard errors over changes), 'method gap +- se' of those
    that differ)."""
    cells = []
    for tag, rs in res.items():
        for view in views_of(tag, rs):
            key = lambda r, v=view: stats.value(r, v)   # noqa: E731
            agree, differ = [], []
            for m in METHOD_NAMES:
                xs = stats.per_run(rs, m, key)[0]
                if m not in PAPER.get(tag, {}) or not xs:
                    continue
                mean, se = stats.mean_se(xs)
                gap = mean - PAPER[tag][m]
                if np.isfinite(se) and abs(gap) <= 2 * se:
                    agree.append(METHOD_NAMES[m])
                else:
                    differ.append(f"{METHOD_NAMES[m]} {gap:+.2f} +- {se:.2f}")
            if agree or differ:
                cells.append((f"{case_name(tag)}{VIEW_NAMES[view]}", agree, differ))
    return cells


def parse(argv=None):
    """(where, runtime, changes, seeds) of the command line; a bad one exits 2 in one line."""
    p = tables.parser(PROG)
    p.description = __doc__
    a = p.parse_intermixed_args(argv)        # flags may come after the first directory
    if a.runs or a.paired or a.table or a.figure or a.above is not None or a.final:
        p.error("takes only --changes, --seeds and TAG=DIR arguments")
    allowed = sorted({t for cols, _ in tables.TABLES.values() for t in cols}) + ["table5"]
    where = tables.tagged(p, a.args, allowed)
    runtime = where.pop("table5", None)
    if not where:
        p.error("give at least one results TAG=DIR besides table5")
    return where, runtime, a.changes, a.seeds


def main(argv=None):
    return console.run(command, argv, PROG)


def command(argv):
    args = parse(argv)
    try:
        print(judge(*args))
    except Refused as exc:
        console.say(PROG, f"refused: {exc}")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
