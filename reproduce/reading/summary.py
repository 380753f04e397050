"""What run.py prints after a single run: its average returns per method and change beside
the paper's cells and beside the committed protocol's means for the same case, saying
where this run's settings differ from either."""
import os

import numpy as np

from machinery import config, experiment, results
from names import METHOD_NAMES, PAPER, case_name
from reproduce.reading import resultset, stats

PROTOCOL_TABLE = {"1": 4, "2": 4, "3": 6, "swimmer": 7, "hopper": 7, "halfcheetah": 7}
PROTOCOL = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                        "results", "protocol")        # the committed one


def print_table(cfg, table):
    """Average return over the adaptation generations, per method and change (Tables II-VII),
    and what the paper's number beside it is; a run of other settings than the paper's (or
    the committed protocol's) is told so beside them."""
    tag = experiment.tag(cfg)
    paper = PAPER.get(tag, {})
    head = " | ".join(f"change {k}" for k in range(1, cfg.changes + 1))
    print(f"\nAverage return over {cfg.generations} adaptation generations, "
          f"{case_name(tag)}, seed {cfg.seed}")
    print(f"{'method':<11} | {head} | mean     | paper")
    for method, avgs in table.items():
        cells = " | ".join(f"{a:8.2f}" for a in avgs)
        print(f"{METHOD_NAMES[method]:<11} | {cells} | {np.mean(avgs):8.2f} | {paper.get(method, float('nan')):6.2f}")
    other = paper_differences(cfg, list(table))
    if paper and table and other:
        print(f"(paper: the paper's numbers, at other settings than this run's: {other})")
    ours, differ = protocol_means(tag, list(table), cfg)
    if ours:
        print("\nOur protocol on the same case (10 changes x 3 seeds, results/protocol; "
              "results/report/tables.md): " + ", ".join(f"{METHOD_NAMES[m]} {x:.2f} +- {se:.2f}"
                                                         for m, (x, se) in ours.items())
              + (f" (other settings than this run's: {differ})" if differ else ""))
    if paper and table:
        n = PROTOCOL_TABLE[cfg.case] if not cfg.discrepancy else 3
        runs = "one environment change" if cfg.changes == 1 else f"{cfg.changes} environment changes"
        print(f"\nThis is {runs} with one ES seed, and one change can land far from a mean over "
              "many (docs/report.md shows ours change by change).  The paper's text gives its numbers "
              "as means over 10 changes x 3 seeds; its authors' script averaged picked runs "
              f"(docs/paper-notes.md).  The paper's protocol, ours: python run.py --table {n}")


def differing(cfg, pairs):
    """'name: theirs vs this run's; ...' of results.comparable's differences over
    (theirs, this run's settings) pairs, each difference once ('' when none).  The paper's
    delta rho follows from the generations (config.make) unless given: not named apart."""
    derived = tuple(k for k in ("delta_rho_n", "delta_rho_q") if k not in cfg.given)
    seen = []
    for theirs, mine in pairs:
        seen += [d for d in results.comparable(theirs, mine, ignore=results.SEEDS + derived) if d not in seen]
    return "; ".join(seen)


def paper_differences(cfg, methods):
    """How this run's settings differ from the paper's (this code's defaults for its case,
    the authors' settings: names.CASE_DEFAULTS), '' when they do not."""
    paper = config.make(case=cfg.case, discrepancy=cfg.discrepancy)
    return differing(cfg, ((results.settings(paper, m), results.settings(cfg, m)) for m in methods))


def protocol_means(tag, methods, cfg=None):
    """({method: (mean, standard error over changes)} of the committed protocol's development
    set (changes 0-9 x 3 seeds) for this case, or {} where the clone has none; how its
    files' settings differ from cfg's run, '' when they do not)."""
    d = os.path.join(PROTOCOL, f"case{tag}")
    if not os.path.isdir(d):
        return {}, ""
    try:
        rs = resultset.load(d, changes=range(10), seeds=3, methods=methods)     # only its columns' files
    except resultset.Refused:
        return {}, ""
    means = {m: stats.mean_se(xs) for m in methods
             if len(xs := stats.per_run(rs, m)[0]) == 10 and stats.seeds_per_change(rs, m) == "3"}
    if cfg is None:
        return means, ""
    first = {r["metric"]: r for r in reversed(rs)}
    return means, differing(cfg, ((first[m], results.settings(cfg, m)) for m in means))
