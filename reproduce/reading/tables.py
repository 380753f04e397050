"""Tables and figures from results files: mean +- standard error over environment
changes, 95% bootstrap bands.

    python -m reproduce.reading.tables results/navigation/case1/defaults results/navigation/case2/defaults
    python -m reproduce.reading.tables --runs results/navigation/case2/defaults     # one line per results file
    python -m reproduce.reading.tables --runs --above -10 results/navigation/case1/defaults
    python -m reproduce.reading.tables --paired [--final] results/protocol/case3 mix:so-cma n:ca   # paired over the changes
    python -m reproduce.reading.tables --paired results/protocol/case3 n@results/navigation/case3/window83/protocol/case3:ca
    python -m reproduce.reading.tables --table 4 --changes 0-9 1=results/protocol/case1 2=results/protocol/case2
    python -m reproduce.reading.tables --figure 5 fig5.png --changes 0-9 1=results/protocol/case1 2=results/protocol/case2

Each directory is read as one result set (resultset.py: every results file once, a set
that mixes settings or holds two versions of a run is refused, exit 2, naming the
files); --changes A-B keeps environment changes (--env-seed) A to B, --seeds S the
protocol's first S seeds of each (run r's seed s is r + 1000 s).

A cell is the mean over environment changes (a change's value: the mean over its seeds)
+- the standard error over changes, "(R x S)" = changes x seeds.  The robots' cells come
in two views: ours (the mean over every adaptation generation) and "as the paper
aggregated" (stats.PAPER_VIEW: the first 100 generations minus 50 for Swimmer, the first
200 for Hopper and HalfCheetah, as the authors' aggregation script did; docs/paper-notes.md),
the second shown where it is another number (with 200-generation runs: Swimmer's only).
`--runs` prints one line per results file instead: its first (the jump-start), average
and final return, the first generation whose return is above a level (`--above R`,
default Case II's escape level), and how spread out the population was over the first
50 generations (median novelty range and largest weight); then one line per method.

`paper_table`, `paper_figure` and `runtime_table` lay the results of run.py's protocol
(`--table N`, `--figure N`) out as the paper's Tables II-VII and Figs. 3, 4, 5, 7, 9, 10;
claims.py judges the paper's claims on them.
"""
import argparse
import os
import sys

import numpy as np

from machinery import config, console, store
from names import BASELINES, METHOD_NAMES, METRICS, PAPER, ROBOTS, case_name
from reproduce.reading import paired, resultset
from reproduce.reading.resultset import Refused, case_key, load, load_with_paths, runtime
from reproduce.reading.stats import (adaptation_metrics, bootstrap_band, count_diverged, curves_of, escape_level, escapes,
                             first_above, mean_se, per_run, seeds_per_change, tau_against_paper,
                             universal_policies, value, views_of)


def runs(directories, level=None):
    """One line per results file, then one per (case, metric): see the module docstring.
    level: the level to pass (default: Case II's escape level -0.5 H of each file's horizon,
    escape_level, for Case II's files; the other cases have none: '-')."""
    name = "-0.5 H (Case II)" if level is None else f"{level:g}"
    lines = [f"| file | first | average | final | first gen > {name} | novelty range | largest weight |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    summary = {}

    def num(x):
        return "diverged" if x is None else f"{x:.2f}"
    for d in directories:
        for r, path in load_with_paths(d):
            rets, p = r["returns"], r.get("population")     # older files have no population
            g = (first_above(rets, level) if level is not None else      # by default Case II's only
                 first_above(rets, escape_level(r)) if r["case"] == "2" else None)
            spread = (f"{np.median(np.subtract(p['novelty_max'][:50], p['novelty_min'][:50])):.3f} | "
                      f"{np.median(p['max_weight'][:50]):.2f}") if p else "- | -"
            lines.append(f"| {os.path.relpath(path, d)} | {num(rets[0])} | {num(r['average_return'])} | "
                         f"{num(r['final_return'])} | {g or '-'} | {spread} |")
            summary.setdefault((d, case_key(r), r["metric"]), []).append((rets[0], r["final_return"], g))
    lines += ["", f"| results | method | runs | first | final | runs above {name} | median first gen above |",
              "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    order = list(METHOD_NAMES)
    for (d, case, metric), xs in sorted(summary.items(), key=lambda kv: (kv[0][:2], order.index(kv[0][2]))):
        first, final, gens = zip(*xs)
        hit = [g for g in gens if g]
        mean = lambda v: num(float(np.mean(v)) if all(x is not None for x in v) else None)  # noqa: E731
        counted = level is not None or case == "2"       # a level to pass: else, as per file, '-'
        lines.append(f"| {d} | {METHOD_NAMES[metric]} | {len(xs)} | {mean(first)} | "
                     f"{mean(final)} | {len(hit) if counted else '-'} | {np.median(hit) if hit else '-'} |")
    return "\n".join(lines)


def escape_note(results, case, metric):
    """', k/n escaped' for a Case II cell (files whose return passed the escape level), else ''."""
    if case != "2":
        return ""
    k, n = escapes(results, metric)
    return f", {k}/{n} escaped"


def nothing_in(directories, changes=None, seeds=None):
    """Refused: nothing to show in `directories`, naming --changes/--seeds when they matched none of its files."""
    found = sum(len(resultset.files(d)) for d in directories if os.path.isdir(d))
    picked = " ".join(([f"--changes {changes.start}-{changes.stop - 1}"] if changes else [])
                      + ([f"--seeds {seeds}"] if seeds else []))
    if found and picked:
        return Refused(f"none of the {found} files named as results in {', '.join(directories)} is of {picked}")
    return Refused(f"no results files in {', '.join(directories)}")


def markdown(directories, keep=None, changes=None, seeds=None):
    """One row per method, two columns (ours, the paper's) per case found in each
    directory: mean +- standard error over environment changes, "(R x S)"."""
    columns = [(d, load(d, keep, changes, seeds)) for d in directories]
    if not any(rs for _, rs in columns):
        raise nothing_in(directories, changes, seeds)
    head, rule, rows = ["method"], ["---"], []
    for d, rs in columns:
        for case in sorted({case_key(r) for r in rs}):
            head += [f"{case_name(case)} ({os.path.basename(os.path.normpath(d))})", "paper"]
            rule += ["---:", "---:"]
    for metric, name in METHOD_NAMES.items():
        row = [name]
        for d, rs in columns:
            for case in sorted({case_key(r) for r in rs}):
                mine = [r for r in rs if case_key(r) == case]
                xs = per_run(mine, metric)[0]
                bad = count_diverged(mine, metric)
                text = _cell(xs, seeds_per_change(mine, metric), False, bad) if xs or bad else ""
                if xs and case == "2":
                    text = text.replace(")", escape_note(mine, case, metric) + ")", 1)
                row += [text, f"{PAPER.get(case, {}).get(metric, float('nan')):.2f}" if text else ""]
        if any(row[1:]):
            rows.append(row)
    return "\n".join("| " + " | ".join(r) + " |" for r in [head, rule, *rows])


# ---------------------------------------------------------------- the paper's layout
IWIES, BASE = list(METRICS), list(BASELINES)
# Table n: (columns, rows) -- a column is a case tag ('1-disc': the discrepancy study).
# The paper's "IW-IES" row in Tables II, III, VI, VII is IW-IES-Mix.
TABLES = {2: (["1", "2"], BASE + ["mix"]), 3: (["1", "1-disc"], BASE + ["mix"]),
          4: (["1", "2"], IWIES), 6: (["3"], BASE + IWIES), 7: (list(ROBOTS), BASE + IWIES)}
# Fig. n: one (case tag, methods) per panel
FIGURES = {3: [("1", BASE + ["mix"]), ("2", BASE + ["mix"])], 4: [("1-disc", BASE + ["mix"])],
           5: [("1", IWIES), ("2", IWIES)], 7: [("3", BASE + ["mix"]), ("3", IWIES)],
           9: [(r, BASE + ["mix"]) for r in ROBOTS], 10: [(r, IWIES) for r in ROBOTS]}
COLOURS = {"fs": "#7f7f7f", "ca": "#1f77b4", "n": "#2ca02c", "qu": "#ff7f0e", "mix": "#d62728",
           "robust": "#9467bd", "so-cma": "#8c564b", "hist": "#e377c2", "es-maml": "#17becf"}


def protocol_columns():
    """Every (case tag, methods) that Tables II-VII need, each tag once, its methods the
    union over the tables (what the whole protocol runs)."""
    out = {}
    for n in sorted(TABLES):
        tags, methods = TABLES[n]
        for t in tags:
            out.setdefault(t, [])
            out[t] += [m for m in methods if m not in out[t]]
    return list(out.items())


def _cell(xs, seeds, bold, bad=0):
    """'mean +- se (R x S)' over the changes xs, S the seeds per change (seeds_per_change)."""
    if not xs:
        return f"diverged ({bad})" if bad else "-"
    mean, se = mean_se(xs)
    text = f"{mean:.2f} +- {se:.2f}" if len(xs) > 1 else f"{mean:.2f}"
    return (f"**{text}**" if bold else text) + f" ({len(xs)}x{seeds})" + (f", {bad} diverged" if bad else "")


def column_dirs(where, tags):
    """{case tag: directory}: `where` is the protocol's root (tag t in where/case{t}) or a
    dict that names each column's directory."""
    return where if isinstance(where, dict) else {t: os.path.join(where, f"case{t}") for t in tags}


VIEW_NAMES = {"ours": "", "paper": " as the paper aggregated"}


def paper_table(n, where, keep=None, changes=None, seeds=None, empty=True):
    """Table n in the paper's layout from the protocol's results under `where` (a root or
    {tag: directory}, see column_dirs): per method and column our mean +- standard error
    over environment changes (each the mean of its seeds; "(R x S)" = changes x seeds),
    the best mean per column in bold, the paper's number beside; a robot's column twice,
    ours and as the paper aggregated (stats.PAPER_VIEW) where that is another number
    (stats.views_of); then the adaptation metrics per
    column.  keep: {tag: keep(results file)} (see load), e.g. the protocol's own jobs
    only; changes, seeds: as load's; empty: a table without any results is shown (the
    protocol's before its first job), else Refused."""
    columns, methods = TABLES[n]
    dirs = column_dirs(where, columns)
    keep = keep or {}
    results = {tag: load(dirs[tag], keep.get(tag), changes, seeds, tag) if os.path.isdir(dirs.get(tag, "")) else []
               for tag in columns}                  # a column the protocol has not run yet: empty
    if not empty and not any(results.values()):
        raise nothing_in([dirs[t] for t in columns if t in dirs], changes, seeds)
    head = ["method"] + [x for tag in columns for x in
                         [case_name(tag) + VIEW_NAMES[v] for v in views_of(tag, results[tag])] + ["paper"]]
    lines = ["| " + " | ".join(head) + " |", "| --- |" + " ---: |" * (len(head) - 1)]
    cells = {(tag, v): {m: per_run(results[tag], m, lambda r, v=v: value(r, v))[0] for m in methods}
             for tag in columns for v in views_of(tag, results[tag])}
    for m in methods:
        row = [METHOD_NAMES[m]]
        for tag in columns:
            for v in views_of(tag, results[tag]):
                xs = cells[(tag, v)][m]
                means = {k: np.mean(x) for k, x in cells[(tag, v)].items() if x}
                cell = _cell(xs, seeds_per_change(results[tag], m), bool(xs) and means[m] == max(means.values()),
                             count_diverged(results[tag], m))
                if xs and tag == "2":
                    cell = cell.replace(")", escape_note(results[tag], tag, m) + ")", 1)
                if xs and m in BASELINES:                   # how many pre-trained policies it rests on
                    cell = cell.replace(")", f", {universal_policies(results[tag], m)} universal)", 1)
                row.append(cell)
            row.append(f"{PAPER.get(tag, {}).get(m, float('nan')):.2f}")
        lines.append("| " + " | ".join(row) + " |")
    for tag in columns:
        for v in views_of(tag, results[tag]):
            tau = tau_against_paper(results[tag], tag, methods, v)
            if tau:
                lines += ["", f"{case_name(tag)}{VIEW_NAMES[v]}: Kendall's tau of the order against the "
                          f"paper's {tau[0]:+.2f} (95% bootstrap interval over the {tau[3]} changes "
                          f"{tau[1]:+.2f} to {tau[2]:+.2f})"]
    for tag in columns:
        metrics = adaptation_metrics(results[tag], methods)
        if not metrics:
            continue
        lines += ["", f"{case_name(tag)}: jump-start (first generation), generations to the "
                  "level of 90% of the best final return, final return",
                  "", "| method | jump-start | generations to 90% | final |", "| --- | ---: | ---: | ---: |"]
        for m, (first, gens, final) in metrics.items():
            lines.append(f"| {METHOD_NAMES[m]} | {first:.2f} | {gens or 'never'} | {final:.2f} |")
    return "\n".join(lines)


def paper_figure(n, where, path, keep=None, changes=None, seeds=None, empty=True):
    """Fig. n: per panel, each method's mean return per generation over the environment
    changes with its 95% bootstrap band, in the method's fixed colour.  Returns the
    number of panels drawn.  keep, empty: as paper_table's."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = FIGURES[n]
    dirs = column_dirs(where, [tag for tag, _ in panels])
    found = {tag: load(dirs[tag], (keep or {}).get(tag), changes, seeds, tag)
             if os.path.isdir(dirs.get(tag, "")) else [] for tag in dict.fromkeys(tag for tag, _ in panels)}
    if not empty and not any(found.values()):
        raise nothing_in([dirs[t] for t in found if t in dirs], changes, seeds)
    fig, axes = plt.subplots(1, len(panels), figsize=(max(6.5, 5 * len(panels)), 3.8), squeeze=False)
    for ax, (tag, methods) in zip(axes[0], panels):
        results = found[tag]
        for m in methods:
            c = curves_of(results, m)
            if not len(c):
                continue
            mean, lo, hi = bootstrap_band(c)
            x = np.arange(1, len(mean) + 1)
            ax.plot(x, mean, color=COLOURS[m], lw=1.3, label=f"{METHOD_NAMES[m]} ({len(c)})")
            ax.fill_between(x, lo, hi, color=COLOURS[m], alpha=0.2, lw=0)
        ax.set(title=case_name(tag), xlabel="generation", ylabel="return")
        if ax.lines:
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "no results yet", ha="center", va="center", transform=ax.transAxes)
    fig.suptitle(f"Fig. {n} (ours): mean over environment changes, 95% bootstrap band", fontsize=10)
    fig.tight_layout()
    store.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return len(panels)


def runtime_table(root, methods=("ca", "n", "qu", "mix")):
    """Table V: adaptation wall-clock seconds per IW-IES variant (rows) and worker count
    (columns, from root/workers{w}/), and the speed-up over 1 worker."""
    secs = {}
    for w, times in runtime(root).items():
        for m, seconds in times.items():
            secs.setdefault(m, {})[w] = seconds
    workers = sorted({w for v in secs.values() for w in v})
    lines = ["| workers | " + " | ".join(map(str, workers)) + " |", "| --- |" + " ---: |" * len(workers)]
    for m in methods:
        if m in secs:
            base = secs[m].get(1)
            row = [f"{secs[m][w]:.2f}" + (f" ({base / secs[m][w]:.2f}x)" if base and w > 1 else "")
                   if w in secs[m] else "-" for w in workers]
            lines.append(f"| {METHOD_NAMES[m]} | " + " | ".join(row) + " |")
    return "\n".join(lines)


# ---------------------------------------------------------------- the command line
PROG = "python -m reproduce.reading.tables"


class _Parser(config.Parser):
    def error(self, message):                # one line and exit status 2, before any work
        console.say(self.prog, f"error: {message}")
        sys.exit(2)


def span(text):
    """'A-B' or 'A' -> range(A, B + 1) of environment changes (--changes)."""
    try:
        lo, _, hi = text.partition("-")
        lo, hi = int(lo), int(hi or lo)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not A-B (two non-negative integers)")
    if not 0 <= lo <= hi:
        raise argparse.ArgumentTypeError(f"{text!r}: need 0 <= A <= B")
    return range(lo, hi + 1)


def positive(text):
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive integer")
    return v


def parser(prog=PROG):
    p = _Parser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--runs", action="store_true", help="one line per results file, then one per method")
    mode.add_argument("--paired", action="store_true", help="DIR A:B ...: paired differences A - B over the changes "
                      "(a side METHOD@OTHER_DIR takes that method's files from another directory)")
    mode.add_argument("--table", type=int, choices=sorted(TABLES), help="TAG=DIR ...: the paper's Table N")
    mode.add_argument("--figure", type=int, choices=sorted(FIGURES), help="OUT.png TAG=DIR ...: the paper's Fig. N")
    p.add_argument("--above", type=float, help="with --runs: the level (default: Case II's escape level)")
    p.add_argument("--final", action="store_true", help="with --paired: final returns instead of average returns")
    p.add_argument("--changes", type=span, help="only environment changes A to B (--env-seed), e.g. 0-9")
    p.add_argument("--seeds", type=positive, help="only the protocol's first S seeds of each change")
    p.add_argument("args", nargs="*", metavar="ARG", help="directories, TAG=DIR pairs or A:B pairs (see above)")
    return p


def tagged(p, args, allowed):
    """{tag: directory} of TAG=DIR arguments, each tag one of `allowed`, each directory real."""
    out = {}
    for a in args:
        tag, eq, d = a.partition("=")
        if not eq or not d:
            p.error(f"{a!r} is not TAG=DIR (tags here: {', '.join(allowed)})")
        if tag not in allowed:
            p.error(f"{a!r}: tag {tag!r} is not one of {', '.join(allowed)}")
        if not os.path.isdir(d):
            p.error(f"{a!r}: {d} is not a directory")
        out[tag] = d
    if not out:
        p.error(f"give at least one TAG=DIR (tags: {', '.join(allowed)})")
    return out


def main(argv=None):
    return console.run(command, argv, PROG)


def command(argv):
    p = parser()
    a = p.parse_intermixed_args(argv)        # flags may come after the first directory
    if a.above is not None and not a.runs:
        p.error("--above applies only with --runs")
    if a.final and not a.paired:
        p.error("--final applies only with --paired")
    if (a.changes or a.seeds) and a.runs:
        p.error("--changes/--seeds do not apply with --runs (it lists every file)")
    sel = dict(changes=a.changes, seeds=a.seeds)
    try:
        if a.table:
            print(paper_table(a.table, tagged(p, a.args, TABLES[a.table][0]), empty=False, **sel))
        elif a.figure:
            if not a.args or not a.args[0].endswith(".png"):
                p.error("--figure N needs OUT.png first, then TAG=DIR ...")
            tags = sorted({t for t, _ in FIGURES[a.figure]})
            n = paper_figure(a.figure, tagged(p, a.args[1:], tags), a.args[0], empty=False, **sel)
            print(f"{n} panels saved to {a.args[0]}")
        elif a.paired:
            print(paired.paired(p, a.args, a.final, sel))
        else:
            if not a.args:
                p.error("give at least one results directory")
            for d in a.args:
                if not os.path.isdir(d):
                    p.error(f"{d} is not a directory")
            text = runs(a.args, a.above) if a.runs else markdown(a.args, **sel)
            print(text)
    except Refused as exc:
        console.say(p.prog, f"refused: {exc}")
        return 2
    except store.WriteError as exc:          # --figure to a folder that is not there, a full disk, ...
        console.say(p.prog, str(exc))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
