"""The verdicts README.md and docs/report.md state, written by the code: claims.py's output
on each committed result set, between marked lines.

    python -m reproduce.verdicts            # print the block
    python -m reproduce.verdicts --write    # put it into README.md and docs/report.md (make_report.sh does)
    python -m reproduce.verdicts --check    # exit 1 if either file's block differs (tests/test_tables.py)

Each set is one claims.py command (SETS): the development set (changes 0-9 x 3 seeds: the
runs every default and remedy was chosen on), the held-out set (changes 10-19 x 3 seeds:
no default was chosen on them), the robots on the paper's velocities, and the robots on
the authors' velocity distribution (10 x 1, the earlier set).  A set with no results files
yet is named as such.
"""
import contextlib
import io
import os
import sys

from reproduce import claims

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
P, A = "results/protocol", "results/locomotion/authors-10x1"
NAV = [f"1={P}/case1", f"2={P}/case2", f"3={P}/case3"]
ROBOTS = [f"{r}={P}/case{r}" for r in ("swimmer", "hopper", "halfcheetah")]
SETS = [
    ("Development set: changes 0-9 x 3 seeds (defaults and remedies were chosen on these runs)",
     ["--changes", "0-9", "--seeds", "3", *NAV, f"1-disc={P}/case1-disc", f"table5={P}/table5"]),
    ("Held-out set: changes 10-19 x 3 seeds (no default was chosen on them)",
     ["--changes", "10-19", "--seeds", "3", *NAV]),
    ("The robots at the paper's velocities: changes 0-9 x 3 seeds (Table VII's set)",
     ["--changes", "0-9", "--seeds", "3", *ROBOTS]),
    ("The robots at the authors' velocity distribution: changes 0-9 x 1 seed (the earlier set)",
     [f"{r}={A}/case{r}" for r in ("swimmer", "hopper", "halfcheetah")]),
]
BEGIN = "<!-- verdicts: begin (written by `python -m reproduce.verdicts --write`; do not edit by hand) -->"
END = "<!-- verdicts: end -->"
FILES = ("README.md", "docs/report.md")


def claims_of(args):
    """claims.py's output for one set, or why there is none."""
    present = [a for a in args if "=" in a and os.path.isdir(os.path.join(ROOT, a.split("=", 1)[1]))]
    if not any(a.split("=", 1)[0] != "table5" for a in present):
        return "- (not run yet: no results directory)"
    rest = [a for a in args if "=" not in a]
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    try:
        os.chdir(ROOT)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = claims.main(rest + present)
    finally:
        os.chdir(cwd)
    text = out.getvalue().strip()
    if code != 0:
        raise SystemExit(f"python -m reproduce.claims {' '.join(args)} failed: {err.getvalue().strip()}")
    return text or "- (not run yet: no results files in this set)"


def block():
    """The whole generated block, markers included."""
    parts = [BEGIN]
    for title, args in SETS:
        parts += ["", f"**{title}**: `python -m reproduce.claims {' '.join(args)}`", "", claims_of(args)]
    return "\n".join(parts + ["", END])


def replaced(text, new):
    """`text` with its block between BEGIN and END replaced by `new` (which has the markers)."""
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise SystemExit(f"the file must hold each marker line once: {BEGIN} ... {END}")
    head, rest = text.split(BEGIN)
    return head + new + rest.split(END, 1)[1]


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv not in ([], ["--write"], ["--check"]):
        print(__doc__ if argv in (["-h"], ["--help"]) else "python -m reproduce.verdicts: error: "
              "takes --write, --check or nothing", file=sys.stdout if argv in (["-h"], ["--help"]) else sys.stderr)
        return 0 if argv in (["-h"], ["--help"]) else 2
    new = block()
    if not argv:
        print(new)
        return 0
    stale = []
    for f in FILES:
        path = os.path.join(ROOT, f)
        with open(path) as fh:
            text = fh.read()
        if replaced(text, new) != text:
            stale.append(f)
            if argv == ["--write"]:
                with open(path, "w") as fh:
                    fh.write(replaced(text, new))
    if argv == ["--check"] and stale:
        print(f"the verdict block of {', '.join(stale)} differs from claims.py's output: "
              "bash reproduce/make_report.sh (or python -m reproduce.verdicts --write)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
