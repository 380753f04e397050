"""The escape study's tables (escape.py summary, paired, mechanism, and the map's table),
read from its results files: one JSON file per Case II run (or per `cases` run)."""
import glob
import json
import os

import numpy as np

from names import METHOD_NAMES
from reproduce.studies.escape.remedies import COLLAPSED
from reproduce.reading.stats import wilson_interval


def map_table(directory, cells, methods):
    """Markdown: one row per grid cell (cells: [(i, j, centre, theta* trapped there)]), its
    centre, whether theta* is trapped there, and per method the escapes over its seeds
    (with the escape generations)."""
    lines = ["| cell | centre | trapped | " + " | ".join(METHOD_NAMES[m] for m in methods) + " |",
             "| --- | --- | --- |" + " ---: |" * len(methods)]
    for i, j, sq, is_trapped in cells:
        row = []
        for m in methods:
            gens = [json.load(open(p))["escape_generation"]
                    for p in sorted(glob.glob(os.path.join(directory, f"cell{i}_{j}_{m}_seed*.json")))]
            hit = [g for g in gens if g]
            row.append(f"{len(hit)}/{len(gens)}" + (f" ({', '.join(map(str, hit))})" if hit else ""))
        lines.append(f"| {i},{j} | ({sq[0]:.3f}, {sq[1]:.3f}) | {'yes' if is_trapped else 'no'} | "
                     + " | ".join(row) + " |")
    return "\n".join(lines)


def summary(directories):
    """Markdown: per directory and method, escapes k/n (each run's escape_generation, found
    at its horizon's escape level, envs_nav.escape_level) with Wilson's 95% interval, on
    theta*-trapped and escapable squares, the mean average return of the runs that ran
    to the end, and the mean seconds per run."""
    lines = ["| results | method | escapes | Wilson 95% | trapped squares | other squares | "
             "median escape gen | average return (runs not stopped early) | s/run |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for d in directories:
        rs = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(d, "*.json")))
              if not p.endswith("trap.json")]
        for m in METHOD_NAMES:
            mine = [r for r in rs if r.get("metric") == m]
            if not mine:
                continue
            if "square" not in mine[0]:          # cmd_cases' files: averages only
                mean, se = np.mean([r["average_return"] for r in mine]), \
                    np.std([r["average_return"] for r in mine], ddof=1) / np.sqrt(len(mine))
                lines.append(f"| {d} | {METHOD_NAMES[m]} | - | - | - | - | - | "
                             f"{mean:.2f} +- {se:.2f} (n={len(mine)}) | {np.mean([r['seconds'] for r in mine]):.1f} |")
                continue
            esc = [r["escape_generation"] is not None for r in mine]
            k, n = sum(esc), len(esc)
            lo, hi = wilson_interval(k, n)
            tr = [e for e, r in zip(esc, mine) if r["theta_star_trapped"]]
            ot = [e for e, r in zip(esc, mine) if not r["theta_star_trapped"]]
            gens = [r["escape_generation"] for r in mine if r["escape_generation"]]
            full = [r["average_return"] for r in mine if "average_return" in r]
            lines.append(f"| {d} | {METHOD_NAMES[m]} | {k}/{n} | {lo:.2f}-{hi:.2f} | "
                         f"{sum(tr)}/{len(tr)} | {sum(ot)}/{len(ot)} | {np.median(gens) if gens else '-'} | "
                         f"{np.mean(full) if full else float('nan'):.2f} ({len(full)} runs) | "
                         f"{np.mean([r['seconds'] for r in mine]):.1f} |")
    return "\n".join(lines)


def paired(base, directories):
    """Markdown: for `cases` results, each directory against `base` (the same run.py seeds
    and methods): the two means, the base's standard error, the mean paired difference
    and its standard error, and whether the variant lost more than one base standard error."""
    def load_avgs(d):
        return {(r["metric"], r.get("case"), r["seed"]): r["average_return"]
                for r in (json.load(open(p)) for p in glob.glob(os.path.join(d, "case*_seed*.json")))}
    ref = load_avgs(base)
    lines = [f"| results | method | n | mean (base {base}) | mean | paired difference | lost > 1 se |",
             "| --- | --- | ---: | ---: | ---: | ---: | --- |"]
    for d in directories:
        got = load_avgs(d)
        for m in METHOD_NAMES:
            keys = sorted(k for k in got if k[0] == m and k in ref)
            if not keys:
                continue
            a, b = np.array([ref[k] for k in keys]), np.array([got[k] for k in keys])
            se = a.std(ddof=1) / np.sqrt(len(a)) if len(a) > 1 else float("nan")
            diff = b - a
            dse = diff.std(ddof=1) / np.sqrt(len(diff)) if len(diff) > 1 else float("nan")
            lines.append(f"| {d} | {METHOD_NAMES[m]} | {len(keys)} | {a.mean():.2f} +- {se:.2f} | "
                         f"{b.mean():.2f} | {diff.mean():+.2f} +- {dse:.2f} | "
                         f"{'yes' if a.mean() - b.mean() > se else 'no'} |")
    return "\n".join(lines)


def mechanism(directory):
    """Markdown, one line per Case II run of `directory`: the square, whether theta*
    freezes after its first step there, the escape generation, the population's behaviour
    spread (remedies.behaviour_spread) at generations 1, 50, 100 and 300, the first
    generation some feature's spread (remedies.feature_spread; older files: the first
    move's y) fell below COLLAPSED, the spread of the first move in y at 1 and 100, and
    the last layer's pre-activation (y) at the start at generations 1, 100 and the last."""
    def at(xs, g):
        return xs[g - 1] if len(xs) >= g else None

    def fmt(x, spec=".4f"):
        return "-" if x is None else format(x, spec)
    lines = ["| file | square | trapped | escape gen | lowest return (gen) | spread g1 / 50 / 100 / 300 "
             "| first gen collapsed | first-move sd y g1 / 100 | pre-act y g1 / 100 / last |",
             "| --- |" + " ---: |" * 8]
    for p in sorted(glob.glob(os.path.join(directory, "*.json"))):
        r = json.load(open(p))
        if "spread" not in r:
            continue
        sp, fm, pa = r["spread"], [v[1] for v in r["first_move_sd"]], [v[1] for v in r.get("start_preact", [])]
        low = next((g + 1 for g, x in enumerate(r["feature_spread"]) if min(x) < COLLAPSED), None) \
            if "feature_spread" in r else next((g + 1 for g, x in enumerate(fm) if x < COLLAPSED), None)
        worst = int(np.argmin(r["returns"]))
        lines.append(f"| {os.path.basename(p)} | ({r['square'][0]:.3f}, {r['square'][1]:.3f}) | "
                     f"{'yes' if r['theta_star_trapped'] else 'no'} | {r['escape_generation'] or '-'} | "
                     f"{r['returns'][worst]:.1f} ({worst + 1}) | "
                     + " / ".join(fmt(at(sp, g)) for g in (1, 50, 100, 300)) + f" | {low or '-'} | "
                     f"{fmt(at(fm, 1))} / {fmt(at(fm, 100))} | {fmt(at(pa, 1), '.2f')} / {fmt(at(pa, 100), '.2f')} / "
                     f"{fmt(pa[-1] if pa else None, '.2f')} |")
    return "\n".join(lines)
