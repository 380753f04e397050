"""The verdicts README.md and docs/report.md state, written by the code: claims.py's output
on each committed result set, between marked lines.

    python -m reproduce.reading.verdicts            # print the block
    python -m reproduce.reading.verdicts --write    # put it into README.md and docs/report.md (make_report.sh does)
    python -m reproduce.reading.verdicts --check    # exit 1 if either file's block differs (tests/test_verdicts.py)

Each set is one claims.py command (SETS): the development set (changes 0-9 x 3 seeds: the
runs every default and remedy was chosen on), the held-out set (changes 10-19 x 3 seeds:
no default was chosen on them), the authors' navigation tasks (changes 0-9 x 3 seeds on
their tasks.npy rows), the robots on the paper's velocities, and the robots on
the authors' velocity distribution (10 x 1, the earlier set).  A set with no results files
yet is named as such; one that lacks some of its runs (in progress) says so (incomplete).
docs/report.md gets every line claims.py prints (block); README.md a summary (summary):
per group of sets one table, a row per claim, a column per set, each cell the verdict and
the comparison that decides it.
"""
import functools
import os
import subprocess
import sys

from machinery import console, store
from names import METHOD_NAMES, case_name
from reproduce.reading import claims, resultset

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
P, A = "results/protocol", "results/locomotion/authors-10x1"
N = "results/navigation/authors-tasks/protocol"
NAV = [f"1={P}/case1", f"2={P}/case2", f"3={P}/case3"]
ROBOTS = [f"{r}={P}/case{r}" for r in ("swimmer", "hopper", "halfcheetah")]
# (title, the summary's group, its column there, claims.py's arguments)
SETS = [
    ("Development set: changes 0-9 x 3 seeds (defaults and remedies were chosen on these runs)",
     "navigation", "development (0-9 x 3)",
     ["--changes", "0-9", "--seeds", "3", *NAV, f"1-disc={P}/case1-disc", f"table5={P}/table5"]),
    ("Held-out set: changes 10-19 x 3 seeds (no default was chosen on them before they ran; what was read after: docs/report.md, The held-out set)",
     "navigation", "held-out (10-19 x 3)", ["--changes", "10-19", "--seeds", "3", *NAV]),
    ("The authors' navigation tasks: changes 0-9 x 3 seeds (--tasks authors: run r takes row r of their tasks.npy and their M_1; Case III also their puddle rule, --puddle-rule point)",
     "navigation", "authors' tasks (0-9 x 3)", ["--changes", "0-9", "--seeds", "3", *(a.replace(P, N) for a in NAV)]),
    ("The robots at the paper's velocities: changes 0-9 x 3 seeds (Table VII's set)",
     "robots", "paper's velocities (0-9 x 3, development)", ["--changes", "0-9", "--seeds", "3", *ROBOTS]),
    ("The robots at the authors' velocity distribution: changes 0-9 x 1 seed (the earlier set)",
     "robots", "authors' distribution (0-9 x 1, development)", [f"{r}={A}/case{r}" for r in ("swimmer", "hopper", "halfcheetah")]),
]
GROUPS = {"navigation": "Navigation: Cases I-III, Table III's discrepancy study, Table V",
          "robots": "The robots: Table VII"}
BEGIN = "<!-- verdicts: begin (written by `python -m reproduce.reading.verdicts --write`; do not edit by hand) -->"
END = "<!-- verdicts: end -->"
NOT_RUN = "not run yet: no results directory"


def once(f):
    """f(args), computed once per args in this process: block() and summary() read the same
    sets, and the files do not change while the blocks are written."""
    memo = functools.lru_cache(maxsize=None)(lambda args: f(list(args)))
    return functools.wraps(f)(lambda args: memo(tuple(args)))


def at_root(f):
    """f(args) run in ROOT (the sets' directories are relative to it, and so are the files
    a warning names), a set it refuses named by its claims.py command."""
    def run(args):
        cwd = os.getcwd()
        try:
            os.chdir(ROOT)
            return f(args)
        except claims.Refused as exc:
            raise claims.Refused(f"python -m reproduce.reading.claims {' '.join(args)}: {exc}") from None
        finally:
            os.chdir(cwd)
    return functools.wraps(f)(run)


@once
@at_root
def collected(args):
    """claims.Claims of one set, or None when none of its directories exists yet."""
    present = [a for a in args if "=" in a and os.path.isdir(a.split("=", 1)[1])]
    if not any(a.split("=", 1)[0] != "table5" for a in present):
        return None
    return claims.collect(*claims.parse([a for a in args if "=" not in a] + present))


@once
@at_root
def incomplete(args):
    """'' for a set that is complete, else a note naming what is missing: a column whose
    directory is not there yet, and per column and method present, the (change, seed) runs
    of --changes x --seeds it lacks (a set in progress is not presented as the whole; sets
    without --changes/--seeds: '')."""
    if "--changes" not in args or "--seeds" not in args:
        return ""
    lo, hi = map(int, args[args.index("--changes") + 1].split("-"))
    seeds = int(args[args.index("--seeds") + 1])
    absent, short = [], []
    columns = [a.split("=", 1) for a in args if "=" in a and not a.startswith("table5=")]
    for tag, d in columns:
        if not os.path.isdir(d):
            absent.append(case_name(tag))
            continue
        rs = resultset.load(d, changes=range(lo, hi + 1), seeds=seeds)
        for m in METHOD_NAMES:
            n = len({resultset.run_key(r) for r in rs if r["metric"] == m})
            if 0 < n < (hi - lo + 1) * seeds:
                short.append(f"{case_name(tag)} {METHOD_NAMES[m]} {n} of {(hi - lo + 1) * seeds}")
    if len(absent) == len(columns) or (not absent and not short):    # nothing run yet is said as such elsewhere
        return ""
    notes = [f"{', '.join(absent)} not run yet"] if absent else []
    if short:
        notes.append(f"{len(short)} method columns lack runs, e.g. " + "; ".join(short[:3]))
    return "incomplete (a run in progress?): " + "; ".join(notes)


def claims_of(args):
    """claims.py's output for one set, or why there is none."""
    c = collected(args)
    if c is None:
        return f"- ({NOT_RUN})"
    return c.text().strip() if c.lines else "- (not run yet: no results files in this set)"


def command(args):
    return f"`python -m reproduce.reading.claims {' '.join(args)}`"


def block():
    """The whole generated block of docs/report.md, markers included: the verdict tables
    (table), then every line of each set's claims."""
    parts = [BEGIN, "", table()]
    for title, _, _, args in SETS:
        note = incomplete(args)
        parts += ["", f"**{title}**: {command(args)}" + (f" ({note})" if note else ""), "", claims_of(args)]
    return "\n".join(parts + ["", END])


def summary():
    """README.md's block, markers included: per set one line, how many claims each verdict
    and how many cells agree with the paper's (and what it lacks, a set in progress); the
    tables are docs/report.md's (table)."""
    parts = [BEGIN, ""]
    for _, group, column, args in SETS:
        c = collected(args)
        if not c:
            parts.append(f"- {GROUPS[group].split(':')[0]}, {column}: {NOT_RUN}")
            continue
        counts = [sum(claims.VERDICT[v] == word for _, v, _ in c.entries) for word in ("HELD", "NOT HELD", "UNDECIDED")]
        agree = sum(len(a) for _, a, _ in c.cells)
        total = sum(len(a) + len(d) for _, a, d in c.cells)
        note = incomplete(args)
        parts.append(f"- {GROUPS[group].split(':')[0]}, {column}: {counts[0]} HELD, {counts[1]} NOT HELD, "
                     f"{counts[2]} UNDECIDED of {len(c.entries)} claims; {agree} of {total} cells agree with the paper's"
                     + (f" ({note})" if note else ""))
    parts += ["", "Each claim, its verdict and the comparison that decides it: "
              "[docs/report.md](docs/report.md#how-a-verdict-is-decided)."]
    return "\n".join(parts + ["", END])


def table():
    """Per group of SETS a table, a row per claim (then per column of cells, how many agree
    with the paper's), a column per set."""
    parts = ["Each cell: the verdict, and the comparison that decides it (a difference over "
             "changes +- its standard error, over changes x seeds; of a claim made of several, the one "
             "nearest to failing)."]
    for group, heading in GROUPS.items():
        sets = [(column, args, collected(args)) for _, g, column, args in SETS if g == group]
        rows, cells = {}, {}
        for column, _, c in sets:
            for claim, verdict, short in c.entries if c else []:
                rows.setdefault(claim, {})[column] = f"{claims.VERDICT[verdict]}: {short}"
            for name, agree, differ in c.cells if c else []:
                cells.setdefault(name, {})[column] = f"{len(agree)} of {len(agree) + len(differ)}"
        parts += ["", f"**{heading}**", "", "| claim | " + " | ".join(col for col, _, _ in sets) + " |",
                  "| --- |" + " --- |" * len(sets)]
        for claim, row in rows.items():
            parts.append(f"| {claim} | " + " | ".join(
                row.get(col, "-") if c else NOT_RUN for col, _, c in sets) + " |")
        for name, row in cells.items():
            parts.append(f"| {name}: cells that agree with the paper's | " + " | ".join(
                row.get(col, "-") if c else NOT_RUN for col, _, c in sets) + " |")
        if not rows and not cells:
            parts.append("| (no results yet) |" + f" {NOT_RUN} |" * len(sets))
        parts += [f"\n{column}: {note}" for column, args, _ in sets if (note := incomplete(args))]
    return "\n".join(parts)


FILES = {"README.md": summary, "docs/report.md": block}


def replaced(text, new):
    """`text` with its block between BEGIN and END replaced by `new` (which has the markers)."""
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise claims.Refused(f"the file must hold each marker line once: {BEGIN} ... {END}")
    head, rest = text.split(BEGIN)
    return head + new + rest.split(END, 1)[1]


def uncommitted():
    """The results files under the sets' directories that git does not track (a run in
    progress, say), which make the blocks differ from a clone's; [] outside a checkout."""
    dirs = sorted({a.split("=", 1)[1] for _, _, _, args in SETS for a in args if "=" in a})
    try:
        p = subprocess.run(["git", "ls-files", "--others", "--exclude-standard", "--", *dirs], cwd=ROOT,
                           capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return []
    return [f for f in p.stdout.splitlines() if f.endswith(".json")] if p.returncode == 0 else []


PROG = "python -m reproduce.reading.verdicts"


def main(argv=None):
    return console.run(cli, sys.argv[1:] if argv is None else argv, PROG)


def cli(argv):
    """The command line: a refused set, an unreadable or unwritable file is one line (exit
    2, 2, 1); each warning about a file is said once, though several sets read it."""
    if argv in (["-h"], ["--help"]):
        print(__doc__)
        return 0
    if argv not in ([], ["--write"], ["--check"]):
        console.say(PROG, "error: takes --write, --check or nothing")
        return 2
    try:
        return compare(argv)
    except claims.Refused as exc:
        console.say(PROG, f"refused: {exc}")
        return 2
    except store.WriteError as exc:
        console.say(PROG, str(exc))
        return 1
    except OSError as exc:
        console.say(PROG, f"error: cannot read {exc.filename}: {exc.strerror or exc}")
        return 2


def compare(argv):
    """Print the block, or compare (--check) or replace (--write) the files' blocks."""
    if not argv:
        print(block())
        return 0
    stale = []
    for f, make in FILES.items():
        new = make()
        path = os.path.join(ROOT, f)
        with open(path) as fh:
            text = fh.read()
        if replaced(text, new) != text:
            stale.append(f)
            if argv == ["--write"]:
                store.write_text(path, replaced(text, new))
    if argv == ["--check"] and stale:
        extra = uncommitted()
        if extra:       # --write here would put numbers no clone has into the docs
            print(f"the verdict block of {', '.join(stale)} differs from claims.py's output on what is on "
                  f"disk, and {len(extra)} results files on disk are not committed (e.g. {extra[0]}: a run "
                  "in progress?): commit them first, or check on a clean checkout (git clone)", file=sys.stderr)
        else:
            print(f"the verdict block of {', '.join(stale)} differs from claims.py's output: "
                  "bash reproduce/recipes/make_report.sh (or python -m reproduce.reading.verdicts --write)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
