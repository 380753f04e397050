"""The statistics of a result set (resultset.load): a cell is the mean over environment
changes (a change's value: the mean over its seeds) +- the standard error over changes;
paired differences over the changes two methods share; escapes with Wilson intervals;
Kendall's tau against the paper's order; bootstrap bands of the mean curve.

A robot's number comes in two views (`value`): ours, the mean over every adaptation
generation, and "as the paper aggregated" (PAPER_VIEW: the first 100 generations minus 50
for Swimmer, the first 200 for Hopper and HalfCheetah, as the authors' aggregation script
did; docs/paper-notes.md).
"""
import itertools

import numpy as np

import envs_nav
from machinery.results import saved_settings, tag as case_tag
from names import PAPER
from reproduce.reading.resultset import Refused, run_key, run_of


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


def diverged(xs):
    """The numbers of xs that are not None (a diverged run's return is saved as null), and
    how many were None."""
    ok = [x for x in xs if x is not None]
    return ok, len(xs) - len(ok)


def first_above(returns, level):
    """1-based generation of the first return above `level`, or None."""
    return next((g + 1 for g, r in enumerate(returns) if r is not None and r > level), None)


def escape_level(r):
    """Case II's escape level for the episode length of results file r
    (envs_nav.escape_level: -0.5 H, ESCAPED = -50 at the paper's horizon of 100)."""
    try:
        return envs_nav.escape_level(saved_settings(r).get("horizon", 100))
    except ValueError as exc:            # a horizon too short to escape in: say so, count nothing
        raise Refused(f"a Case II file of {r['metric']}, seed {r['seed']}: {exc}")


def escapes(results, method, level=None):
    """(runs whose return ever passed the escape level (default: each file's
    escape_level), runs) of a method: Case II's escape count per file."""
    xs = [first_above(r["returns"], escape_level(r) if level is None else level) is not None
          for r in results if r["metric"] == method]
    return sum(xs), len(xs)


# The authors' aggregation (their first public commit, 54c9e3b, data_process.py, data_stats()):
# each robot cell is the mean of the first `cutoff` generations, then shifted; their
# navigation cells cut at the full length (200, 1000, 500) with no shift, as ours.
PAPER_VIEW = {"swimmer": (100, -50.0), "hopper": (200, 0.0), "halfcheetah": (200, 0.0)}


def value(r, view="ours"):
    """A results file's number in a view: 'ours', its average return over every adaptation
    generation; 'paper', as the paper aggregated (PAPER_VIEW; = ours for navigation).
    None for a diverged run."""
    if view == "ours" or r["case"] not in PAPER_VIEW:
        return r["average_return"]
    cutoff, shift = PAPER_VIEW[r["case"]]
    head = r["returns"][:cutoff]
    return None if any(x is None for x in head) else float(np.mean(head)) + shift


def views_of(tag, results):
    """The views a column is shown and judged in: ours, and as the paper aggregated where
    that is another number (a cutoff shorter than the runs, or a shift: Swimmer; Hopper's
    and HalfCheetah's cutoff of 200 is all of a protocol run's generations)."""
    if tag not in PAPER_VIEW:
        return ("ours",)
    cutoff, shift = PAPER_VIEW[tag]
    longer = any(len(r["returns"]) > cutoff for r in results)
    return ("ours", "paper") if longer or shift else ("ours",)


def kendall_tau(a, b):
    """Kendall's tau-a of two equally long sequences of scores (ties count as neither):
    the fraction of pairs in the same order minus the fraction in the opposite order."""
    pairs = list(itertools.combinations(range(len(a)), 2))
    s = sum(np.sign(a[i] - a[j]) * np.sign(b[i] - b[j]) for i, j in pairs)
    return float(s / len(pairs))


def tau_against_paper(results, tag, methods, view="ours", n_boot=2000, seed=0):
    """Kendall's tau of our per-method means (over the changes every method ran) against
    the paper's, with a 95% bootstrap interval over those changes (resampled together:
    the methods are paired), and how many changes.  None when fewer than 2 methods."""
    runs = {m: dict(zip(*by_change(results, m, lambda r: value(r, view)))) for m in methods}
    ms = [m for m in methods if runs[m] and m in PAPER.get(tag, {})]
    common = sorted(set.intersection(*(set(runs[m]) for m in ms))) if ms else []
    if len(ms) < 2 or not common:
        return None
    x = np.array([[runs[m][c] for c in common] for m in ms])
    ref = [PAPER[tag][m] for m in ms]
    rng = np.random.default_rng(seed)
    boot = [kendall_tau(x[:, rng.integers(x.shape[1], size=x.shape[1])].mean(1), ref) for _ in range(n_boot)]
    return kendall_tau(x.mean(1), ref), *np.percentile(boot, [2.5, 97.5]), len(common)


def by_change(results, method, key=lambda r: r["average_return"]):
    """([change, ...], [mean of key over its seeds, ...]) of `method`, sorted by change,
    over the files whose key is a number (a diverged run's is None: see count_diverged)."""
    runs, cases = {}, set()
    for r in results:
        if r["metric"] == method and key(r) is not None:
            runs.setdefault((run_of(r), r.get("change", 1)), []).append(key(r))
            cases.add(case_tag(r))
    if len(cases) > 1:                  # run r of two cases is not one environment change
        raise ValueError(f"{method}'s files are of {len(cases)} cases ({', '.join(sorted(cases))}): "
                         "one case at a time (resultset.load's tag)")
    keys = sorted(runs)
    return keys, [float(np.mean(runs[k])) for k in keys]


def per_run(results, method, key=lambda r: r["average_return"]):
    """([mean of key over the seeds of one run, ...], files): one number per environment
    change, over the files whose key is a number (a diverged run's is None: see count_diverged)."""
    _, xs = by_change(results, method, key)
    return xs, sum(r["metric"] == method and key(r) is not None for r in results)


def universal_policies(results, method):
    """How many universal policies a baseline's files start from (one per --universal-seed):
    its cells' standard error leaves out the spread of pre-training beyond these."""
    return len({saved_settings(r).get("universal_seed") for r in results if r["metric"] == method})


def by_universal_seed(results, method, key=lambda r: r["average_return"]):
    """{universal seed: (mean, standard error over changes, changes)} of a baseline: its
    cell split by the universal policy its files start from, to see how far one
    pre-training moves a cell (each seed's value per change is that change's file)."""
    seeds = sorted({saved_settings(r).get("universal_seed") for r in results if r["metric"] == method},
                   key=lambda s: (s is None, s))
    out = {}
    for s in seeds:
        xs = per_run([r for r in results if saved_settings(r).get("universal_seed") == s], method, key)[0]
        out[s] = (*mean_se(xs), len(xs))
    return out


def seeds_per_change(results, method):
    """'S' when every change of `method` has S seeds, else 'S1-S2' (an unequal set)."""
    counts = {}
    for r in results:
        if r["metric"] == method:
            counts[run_of(r)] = counts.get(run_of(r), 0) + 1
    lo, hi = (min(counts.values()), max(counts.values())) if counts else (0, 0)
    return f"{lo}" if lo == hi else f"{lo}-{hi}"


def common_files(results, a, b, key=lambda r: r["average_return"]):
    """The files of methods a and b on the (change, seed) pairs both have a number for:
    what a paired difference pairs (an unequal set, e.g. a protocol still running, is cut
    to its common part)."""
    def runs(m):
        return {run_key(r) for r in results if r["metric"] == m and key(r) is not None}
    both = runs(a) & runs(b)
    return [r for r in results if r["metric"] in (a, b) and key(r) is not None and run_key(r) in both]


def paired_difference(results, a, b, key=lambda r: r["average_return"]):
    """Mean and standard error of (a - b) over the environment changes both methods ran
    (each change's mean over the seeds both ran on it, so the noise they share cancels),
    and how many changes."""
    common = common_files(results, a, b, key)
    ka, xa = by_change(common, a, key)
    kb, xb = by_change(common, b, key)
    ra, rb = dict(zip(ka, xa)), dict(zip(kb, xb))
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


if __name__ == "__main__":
    from machinery import console
    console.library("reproduce.reading.stats", "its statistics are printed by python -m reproduce.reading.tables and "
                    "python -m reproduce.reading.claims")
