"""Tables and figures from results files: mean +- standard error, 95% bootstrap bands.

    python -m reproduce.tables results/navigation/case1/defaults results/navigation/case2/defaults
    python -m reproduce.tables --runs results/navigation/case2/defaults     # one line per run
    python -m reproduce.tables --runs --above -10 results/navigation/case1/defaults
    python -m reproduce.tables --paired [--final] results/protocol/case3 mix:so-cma n:ca   # paired over the changes
    python -m reproduce.tables --paired results/protocol/case3 n@results/navigation/case3/window83/protocol/case3:ca  # METHOD@DIR
    python -m reproduce.tables --table 4 1=results/navigation/case1/defaults 2=results/navigation/case2/defaults
    python -m reproduce.tables --figure 5 fig5.png 1=results/navigation/case1/defaults 2=results/navigation/case2/defaults

Reads every `case*_*_change*_seed*.json` that run.py (experiment.py) wrote under the given directories and
prints a Markdown table like the paper's Table IV: one row per method, one column per
(case, directory), each cell the mean over the files (one file = one environment change
and seed) +- the standard error of that mean, and how many files it averages.  `--runs` prints one line per results file instead: its
first (the jump-start), average and final return, the first generation whose return is
above a level (`--above R`, default ESCAPED: an agent stuck below Case II's square, at
least 0.7 from the goal, cannot get above it), and how spread out the population was
over the first 50 generations (median novelty range and largest weight); then one line
per method: mean first and final return, and how many runs got above the level.

`paper_table`, `paper_figure` and `runtime_table` lay the results of run.py's protocol
(`--table N`, `--figure N`) out as the paper's Tables II-VII and Figs. 3, 4, 5, 7, 9, 10;
claims.py checks the paper's claims on them.
"""
import glob
import os
import sys

import numpy as np

from machinery import store
from names import BASELINES, METHOD_NAMES, METRICS, PAPER, ROBOTS, case_name


def mean_se(xs):
    """Mean and standard error (sample standard deviation / sqrt(n)); se = nan for n = 1."""
    xs = np.asarray(xs, dtype=float)
    se = xs.std(ddof=1) / np.sqrt(len(xs)) if len(xs) > 1 else float("nan")
    return float(xs.mean()), float(se)


ESCAPED = -50.0


def wilson_interval(k, n, z=1.96):
    """Wilson's score interval for a proportion k/n (95% for z = 1.96): (low, high)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def files(directory):
    return sorted(glob.glob(os.path.join(directory, "**", "case*_change*_seed*.json"), recursive=True))


def load(directory, keep=None):
    """The readable results files under `directory` (an unreadable one is named in a
    warning and skipped), those for which keep(r) holds if `keep` is given."""
    out = [r for r in (store.read_result(p, repair=False) for p in files(directory)) if r]
    return [r for r in out if keep is None or keep(r)]


def diverged(xs):
    """The numbers of xs that are not None (a diverged run's return is saved as null), and
    how many were None."""
    ok = [x for x in xs if x is not None]
    return ok, len(xs) - len(ok)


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
            r = store.read_result(path, repair=False)
            if r is None:
                continue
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


def collect(directory, keep=None):
    """{(case, metric): [average_return, ...]} of the results files under `directory`."""
    cells = {}
    for r in load(directory, keep):
        cells.setdefault((case_key(r), r["metric"]), []).append(r["average_return"])
    return cells


def escapes(results, method, level=ESCAPED):
    """(runs whose return ever passed `level`, runs) of a method: Case II's escape count."""
    xs = [first_above(r["returns"], level) is not None for r in results if r["metric"] == method]
    return sum(xs), len(xs)


def escape_note(results, case, metric):
    """', k/n escaped' for a Case II cell (runs whose return passed ESCAPED), else ''."""
    if case != "2":
        return ""
    k, n = escapes(results, metric)
    return f", {k}/{n} escaped"


def markdown(directories, keep=None):
    columns = [(d, collect(d, keep)) for d in directories]
    loaded = {d: load(d, keep) for d, cells in columns if any(c == "2" for c, _ in cells)}
    head, rule, rows = ["method"], ["---"], []
    for d, cells in columns:
        for case in sorted({c for c, _ in cells}):
            head += [f"{case_name(case)} ({os.path.basename(os.path.normpath(d))})", "paper"]
            rule += ["---:", "---:"]
    for metric, name in METHOD_NAMES.items():
        row = [name]
        for d, cells in columns:
            for case in sorted({c for c, _ in cells}):
                xs, bad = diverged(cells.get((case, metric), []))
                text = (f"{mean_se(xs)[0]:.2f} +- {mean_se(xs)[1]:.2f} (n={len(xs)}"
                        f"{escape_note(loaded.get(d), case, metric)})" if xs else "")
                row.append(text + (f", {bad} diverged" if bad else ""))
                row.append(f"{PAPER.get(case, {}).get(metric, float('nan')):.2f}")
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

def run_of(r):
    """The environment change a results file belongs to: its --env-seed (default --seed)."""
    c = r.get("config", {})
    return c.get("env_seed") if c.get("env_seed") is not None else r["seed"]


def per_run(results, method, key=lambda r: r["average_return"]):
    """([mean of key over the seeds of one run, ...], files): one number per environment
    change, over the files whose key is a number (a diverged run's is None: see count_diverged)."""
    runs = {}
    for r in results:
        if r["metric"] == method and key(r) is not None:
            runs.setdefault((run_of(r), r.get("change", 1)), []).append(key(r))
    return [float(np.mean(v)) for _, v in sorted(runs.items())], sum(map(len, runs.values()))


def paired_difference(results, a, b):
    """Mean and standard error of (a - b) over the environment changes both methods ran
    (each change's mean over its seeds; the same changes and seeds, so the noise they
    share cancels), and how many changes."""
    def by_run(m):
        runs = {}
        for r in results:
            if r["metric"] == m and r["average_return"] is not None:
                runs.setdefault((run_of(r), r.get("change", 1)), []).append(r["average_return"])
        return {k: np.mean(v) for k, v in runs.items()}
    ra, rb = by_run(a), by_run(b)
    diffs = [ra[k] - rb[k] for k in sorted(set(ra) & set(rb))]
    return (*mean_se(diffs), len(diffs)) if diffs else (float("nan"), float("nan"), 0)


def count_diverged(results, method):
    """How many results files of `method` diverged (a non-finite return: average saved as null)."""
    return sum(r["metric"] == method and r["average_return"] is None for r in results)


def bootstrap_band(curves, level=0.95, n_boot=2000, seed=0):
    """Mean curve of `curves` (n, G) and its bootstrap confidence band (lo, hi): resample
    the n curves with replacement n_boot times; the band holds the central `level` of the
    resampled means at each generation."""
    curves = np.asarray(curves, dtype=float)
    idx = np.random.default_rng(seed).integers(0, len(curves), (n_boot, len(curves)))
    means = curves[idx].mean(axis=1)
    tail = 100 * (1 - level) / 2
    return curves.mean(axis=0), np.percentile(means, tail, axis=0), np.percentile(means, 100 - tail, axis=0)


def curves_of(results, method):
    """(n, G) returns per generation, one row per run (its seeds averaged), diverged
    files (see count_diverged) left out."""
    rows = {}
    for r in results:
        if r["metric"] == method and r["average_return"] is not None:
            y = np.array([np.nan if x is None else x for x in r["returns"]], dtype=float)
            rows.setdefault((run_of(r), r.get("change", 1)), []).append(y)
    return np.array([np.mean(v, axis=0) for _, v in sorted(rows.items())])


def adaptation_metrics(results, methods):
    """{method: (jump-start, generations to the level, final)}: the mean first-generation
    return, the first generation at which the method's mean curve reaches 90% of the best
    method's final return (for a negative final return: comes within 10% of it, i.e. the
    level is final - 0.1 |final|), and the mean final return.  None: never reached."""
    curves = {m: curves_of(results, m) for m in methods}
    curves = {m: c for m, c in curves.items() if len(c)}
    if not curves:
        return {}
    finals = {m: float(np.nanmean(c[:, -1])) for m, c in curves.items()}
    best = max(finals.values())
    level = best - 0.1 * abs(best)
    out = {}
    for m, c in curves.items():
        mean = np.nanmean(c, axis=0)
        hit = np.flatnonzero(mean >= level)
        out[m] = (float(np.nanmean(c[:, 0])), int(hit[0]) + 1 if len(hit) else None, finals[m])
    return out


def _cell(xs, n, bold, bad=0):
    if not xs:
        return f"diverged ({bad})" if bad else "-"
    mean, se = mean_se(xs)
    text = f"{mean:.2f} +- {se:.2f}" if len(xs) > 1 else f"{mean:.2f}"
    return (f"**{text}**" if bold else text) + f" ({len(xs)}x{n // len(xs)})" + (f", {bad} diverged" if bad else "")


def column_dirs(where, tags):
    """{case tag: directory}: `where` is the protocol's root (tag t in where/case{t}) or a
    dict that names each column's directory."""
    return where if isinstance(where, dict) else {t: os.path.join(where, f"case{t}") for t in tags}


def paper_table(n, where, keep=None):
    """Table n in the paper's layout from the protocol's results under `where` (a root or
    {tag: directory}, see column_dirs): per method
    and column our mean +- standard error over environment changes (each the mean of its
    seeds; "(R x S)" = changes x seeds), the best mean per column in bold, the paper's
    number beside; then the adaptation metrics per column.  keep: {tag: keep(results
    file)} (see load), e.g. the protocol's own jobs only."""
    columns, methods = TABLES[n]
    dirs = column_dirs(where, columns)
    keep = keep or {}
    results = {tag: load(dirs[tag], keep.get(tag)) if tag in dirs else [] for tag in columns}
    cells = {tag: {m: per_run(results[tag], m) for m in methods} for tag in columns}
    head = ["method"] + [x for tag in columns for x in (case_name(tag), "paper")]
    lines = ["| " + " | ".join(head) + " |", "| --- |" + " ---: |" * (len(head) - 1)]
    for m in methods:
        row = [METHOD_NAMES[m]]
        for tag in columns:
            xs, count = cells[tag][m]
            means = {k: np.mean(v[0]) for k, v in cells[tag].items() if v[0]}
            cell = _cell(xs, count, bool(xs) and means[m] == max(means.values()),
                         count_diverged(results[tag], m))
            if xs and tag == "2":
                cell = cell.replace(")", escape_note(results[tag], tag, m) + ")", 1)
            row += [cell, f"{PAPER.get(tag, {}).get(m, float('nan')):.2f}"]
        lines.append("| " + " | ".join(row) + " |")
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


def paper_figure(n, where, path, keep=None):
    """Fig. n: per panel, each method's mean return per generation over the environment
    changes with its 95% bootstrap band, in the method's fixed colour.  Returns the
    number of panels drawn.  keep: as paper_table's."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = FIGURES[n]
    dirs = column_dirs(where, [tag for tag, _ in panels])
    fig, axes = plt.subplots(1, len(panels), figsize=(max(6.5, 5 * len(panels)), 3.8), squeeze=False)
    for ax, (tag, methods) in zip(axes[0], panels):
        results = load(dirs[tag], (keep or {}).get(tag)) if tag in dirs else []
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
    tmp = f"{path}.tmp{os.getpid()}.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return len(panels)


def runtime_table(root, methods=("ca", "n", "qu", "mix")):
    """Table V: adaptation wall-clock seconds per IW-IES variant (rows) and worker count
    (columns, from root/workers{w}/), and the speed-up over 1 worker."""
    secs = {}
    for d in sorted(glob.glob(os.path.join(root, "workers*"))):
        w = int(os.path.basename(d)[len("workers"):])
        for r in load(d):
            secs.setdefault(r["metric"], {})[w] = r["seconds"]
    workers = sorted({w for v in secs.values() for w in v})
    lines = ["| workers | " + " | ".join(map(str, workers)) + " |", "| --- |" + " ---: |" * len(workers)]
    for m in methods:
        if m in secs:
            base = secs[m].get(1)
            row = [f"{secs[m][w]:.2f}" + (f" ({base / secs[m][w]:.2f}x)" if base and w > 1 else "")
                   if w in secs[m] else "-" for w in workers]
            lines.append(f"| {METHOD_NAMES[m]} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def _pairs(args):
    return dict(a.split("=", 1) for a in args)


if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or args == ["--runs"]:
        sys.exit(__doc__)
    if args[0] == "--table":               # --table N TAG=DIR ...
        print(paper_table(int(args[1]), _pairs(args[2:])))
    elif args[0] == "--figure":            # --figure N OUT.png TAG=DIR ...
        print(f"{paper_figure(int(args[1]), _pairs(args[3:]), args[2])} panels saved to {args[2]}")
    elif args[0] == "--paired":            # --paired [--final] DIR A:B ...: paired differences
        final = args[1] == "--final"

        def results_of(d, metric=None, tag=None):    # tag: the metric's name in the pair
            return [dict(r, metric=tag or r["metric"], **({"average_return": r["final_return"]} if final else {}))
                    for r in load(d) if metric is None or r["metric"] == metric]
        rs = results_of(args[2 if final else 1])
        for pair in args[3 if final else 2:]:          # a side METHOD@OTHER_DIR: that directory's files
            sides = pair.split(":")
            extra = [r for side in sides if "@" in side
                     for r in results_of(side.split("@", 1)[1], side.split("@")[0], side)]
            name = lambda side: METHOD_NAMES[side.split("@")[0]] + (f" ({side.split('@', 1)[1]})" if "@" in side else "")
            print(f"{name(sides[0])} - {name(sides[1])}: %+.2f +- %.2f over %d changes"
                  % paired_difference(rs + extra, *sides))
    elif args[0] != "--runs":
        print(markdown(args))
    elif args[1] == "--above":
        print(runs(args[3:], float(args[2])))
    else:
        print(runs(args[1:]))
