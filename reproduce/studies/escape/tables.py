"""The escape study's tables (escape.py summary, paired, mechanism, and the map's table),
read from its results files: one JSON file per Case II run (or per `cases` run), of their
own kind.

An escape file says `"kind": "escape"` (escape_runs.save writes it); one written before
the key, named as the study names its files (drawNNN_, cellI_J_ or caseC_METHOD_seedS.json)
and holding its keys (OLD_KEYS), is one too.  `read` refuses (Refused, naming the file)
anything else: run.py's results files (python -m reproduce.reading.tables reads those), a file
that is no regular file, not strict JSON (NaN), or not of the study's shape.  The runs
of one table share their case, horizon, length and population (SHARED; a file without
horizon or pop was made at run.py's defaults): runs of other problems are refused, never
counted or paired together.
"""
import glob
import json
import math
import os
import re

import numpy as np

from machinery import results
from machinery.config import DEFAULTS
from names import METHOD_NAMES
from reproduce.studies.escape.remedies import COLLAPSED
from reproduce.reading.stats import wilson_interval

KIND = "escape"
OLD_NAME = re.compile(r"(draw\d+|cell\d+_\d+|case\d+)_[a-z-]+_seed\d+\.json")
OLD_KEYS = ("metric", "remedy", "returns", "escape_generation", "stopped_early")
SHARED = ("case", "horizon", "generations", "pop")
OTHER_FILES = ("trap.json",)        # escape.py trap's summary, beside the runs


class Refused(Exception):
    """A file or a set of the escape study that cannot be read as one: the message names it."""


def _strict(constant):
    raise ValueError(f"{constant} is not strict JSON")


def _number(x, low=-math.inf):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x >= low


def check(r, name):
    """None when `r` (a file named `name`, as parsed) is an escape results file, else why not."""
    if not isinstance(r, dict):
        return f"it holds a JSON {type(r).__name__}, not an object"
    if r.get("kind") != KIND:
        if results.NAME_RE.fullmatch(name):
            return "it is run.py's results file: python -m reproduce.reading.tables reads it"
        if "kind" in r:
            return f"its kind is {r['kind']!r}, not {KIND!r}"
        if not OLD_NAME.fullmatch(name) or any(k not in r for k in OLD_KEYS):
            return f'it has no "kind": "{KIND}" (nor the name and keys of an earlier escape file)'
    if r["metric"] not in METHOD_NAMES:
        return f"metric {r['metric']!r} is none of {', '.join(METHOD_NAMES)}"
    returns = r["returns"]
    if not (isinstance(returns, list) and returns and all(x is None or _number(x) for x in returns)):
        return "returns is not a list of numbers (null for a diverged one)"
    g = r["escape_generation"]
    if g is not None and not (isinstance(g, int) and 1 <= g <= len(returns)):
        return f"escape_generation {g!r} is not a generation of its {len(returns)} returns"
    for key, low in (("seconds", 0), ("average_return", -math.inf)):
        if r.get(key) is not None and not _number(r[key], low):
            return f"its {key} {r[key]!r} is not a number" + (" >= 0" if low == 0 else "")
    for key in ("horizon", "generations", "pop"):
        if key in r and not (isinstance(r[key], int) and r[key] >= 1):
            return f"its {key} {r[key]!r} is not a positive integer"
    if "square" in r and not (isinstance(r["square"], list) and len(r["square"]) == 2
                              and all(_number(x) for x in r["square"])):
        return "its square is not two numbers"
    return None


def read(path):
    """The escape results file at `path` (a dict); Refused naming it when it is none."""
    odd = results.not_regular(path)
    if odd:
        raise Refused(f"{path} {odd}, not an escape results file")
    try:
        with open(path) as fh:
            r = json.load(fh, parse_constant=_strict)
    except (OSError, ValueError, RecursionError) as exc:       # JSONDecodeError, UnicodeDecodeError too
        raise Refused(f"{path} cannot be read ({type(exc).__name__}: {exc})") from None
    why = check(r, os.path.basename(path))
    if why:
        raise Refused(f"{path} is not an escape results file ({why})")
    return r


def settings(r):
    """What the runs of one table must share (SHARED): case, horizon, generations, pop."""
    return dict(case=str(r.get("case")), horizon=r.get("horizon", DEFAULTS["horizon"]),
                generations=r.get("generations", len(r["returns"])), pop=r.get("pop", DEFAULTS["pop"]))


def one_problem(files):
    """Refuse (Refused) [(file, path)] whose runs are of other problems (SHARED differs)."""
    for r, path in files[1:]:
        differ = results.comparable(settings(files[0][0]), settings(r))
        if differ:
            raise Refused(f"{files[0][1]} and {path} are runs of other problems ({'; '.join(differ)}): "
                          "they are not counted or paired together")
    return files


def load(directory, pattern="*.json"):
    """[(file, path)] of the escape results files of `directory` named like `pattern`
    (trap.json aside), sorted, each read (read) and all of one problem (one_problem)."""
    paths = sorted(p for p in glob.glob(os.path.join(directory, pattern))
                   if os.path.basename(p) not in OTHER_FILES)
    return one_problem([(read(p), p) for p in paths])


def map_table(directory, cells, methods):
    """Markdown: one row per grid cell (cells: [(i, j, centre, theta* trapped there)]), its
    centre, whether theta* is trapped there, and per method the escapes over its seeds
    (with the escape generations)."""
    lines = ["| cell | centre | trapped | " + " | ".join(METHOD_NAMES[m] for m in methods) + " |",
             "| --- | --- | --- |" + " ---: |" * len(methods)]
    for i, j, sq, is_trapped in cells:
        row = []
        for m in methods:
            gens = [r["escape_generation"] for r, _ in load(directory, f"cell{i}_{j}_{m}_seed*.json")]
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
    sets = [load(d) for d in directories]
    one_problem([files[0] for files in sets if files])           # the rows of one table: one problem
    for d, files in zip(directories, sets):
        rs = [r for r, _ in files]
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
            full = [r["average_return"] for r in mine if r.get("average_return") is not None]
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
        files = load(d, "case*_seed*.json")
        for r, path in files:
            if r.get("average_return") is None or "seed" not in r:
                raise Refused(f"{path} has no average return of a run.py seed (a `cases` run's): it cannot be paired")
        return files, {(r["metric"], r.get("case"), r["seed"]): r["average_return"] for r, _ in files}
    base_files, ref = load_avgs(base)
    lines = [f"| results | method | n | mean (base {base}) | mean | paired difference | lost > 1 se |",
             "| --- | --- | ---: | ---: | ---: | ---: | --- |"]
    for d in directories:
        files, got = load_avgs(d)
        if base_files and files:
            one_problem([base_files[0], files[0]])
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
    for r, p in load(directory):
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


if __name__ == "__main__":
    from machinery import console
    console.library("reproduce.studies.escape.tables", "its tables are printed by python -m reproduce.studies.escape "
                    "summary, paired and mechanism")
