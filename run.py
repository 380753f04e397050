"""IW-IES from the command line: pre-train, change the environment, adapt (Algorithm 2).

    python run.py --case 1 --metric qu          # Case I, IW-IES-Qu beside CA, the paper's settings
    python run.py --case 2 --metric all         # the five methods of Table IV on Case II
    python run.py --case 2 --baseline all       # the four baselines of Table II (baselines.py)
    python run.py --table 4                     # the paper's protocol for Table IV, then the table

t = 1: plain NES in the original environment M_1 gives theta*_1 and b(pi_theta*_1)
(cached on disk).  t >= 2: the environment changes to M_t and theta is adapted from
theta*_{t-1} with the chosen metric; `--changes K` chains M_1 -> ... -> M_{K+1}.
Writes one JSON file per (case, metric, change, seed) and a PNG learning curve to --out.
The protocol (--runs/--seeds, --table N, --figure N) is protocol.py's.
"""
import os
import signal
import sys

import numpy as np

import envs_nav
from machinery import config
from machinery import console
from machinery import experiment
from machinery import preflight
from machinery import results
from machinery import store
from reproduce import protocol
from names import METHOD_NAMES, PAPER, case_name

PROTOCOL_TABLE = {"1": 4, "2": 4, "3": 6, "swimmer": 7, "hopper": 7, "halfcheetah": 7}
PROTOCOL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "protocol")   # the committed one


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
    from reproduce.reading import resultset, stats
    d = os.path.join(PROTOCOL, f"case{tag}")
    if not os.path.isdir(d):
        return {}, ""
    try:
        rs = resultset.load(d, changes=range(10), seeds=3)
    except resultset.Refused:
        return {}, ""
    means = {m: stats.mean_se(xs) for m in methods
             if len(xs := stats.per_run(rs, m)[0]) == 10 and stats.seeds_per_change(rs, m) == "3"}
    if cfg is None:
        return means, ""
    first = {r["metric"]: r for r in reversed(rs)}
    return means, differing(cfg, ((first[m], results.settings(cfg, m)) for m in means))


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the unfinished change stops, the finished ones stay."""


def terminate(signum, frame):
    raise Terminated()


def cases_of(cfg):
    """The cases a run (or the protocol's jobs) adapts in."""
    from reproduce.reading import tables
    if cfg.table:
        tags = tables.TABLES.get(cfg.table, (["1"],))[0]          # Table V: Case I's timings
    elif cfg.figure:
        tags = [t for t, _ in tables.FIGURES[cfg.figure]]
    else:
        return {cfg.case}
    return {t.removesuffix("-disc") for t in tags}


def check_horizon(cfg):
    """Case II's results are read at its escape level, which needs episodes of at least
    envs_nav.ESCAPE_MIN_HORIZON steps: a shorter --horizon is refused before any work (every
    table would refuse its files after it)."""
    if "2" in cases_of(cfg) and cfg.horizon < envs_nav.ESCAPE_MIN_HORIZON:
        config.fail(f"--horizon {cfg.horizon}: Case II needs episodes of at least "
                    f"{envs_nav.ESCAPE_MIN_HORIZON} steps (its escape level, envs_nav.escape_level)")


def main(argv=None):
    return console.run(run, argv, "run.py", "going on without it, results files are saved as usual", once=False)


def run(argv):
    """The command line, with console.run's Console on standard output."""
    cfg = config.parse_config(argv, __doc__)
    check_horizon(cfg)
    if config.is_protocol(cfg):
        protocol.check(cfg)
    preflight.check(cfg, config.protocol_root(cfg) if config.is_protocol(cfg) else cfg.out)
    log = (lambda *a: None) if cfg.quiet else (lambda msg: print(msg, flush=True))
    signal.signal(signal.SIGTERM, terminate)
    try:
        if config.is_protocol(cfg):
            protocol.main(cfg, log)
        else:
            table, saved = experiment.run(cfg, log)
            print_table(cfg, table)
            print("\nsaved:", *saved, sep="\n  ")
        sys.stdout.flush()
        return 0
    except KeyboardInterrupt as stop:
        what = "terminated" if isinstance(stop, Terminated) else "interrupted"
        again = ("rerun the same command to go on" if config.is_protocol(cfg)
                 else "rerun with --resume to go on")
        print(f"\n{what}: finished results are saved (and their curves), the unfinished "
              f"change is not; {again}", file=sys.stderr)
        return 143 if isinstance(stop, Terminated) else 130
    except BrokenPipeError:               # e.g. run.py ... | head -1: stop quietly, as cat would
        console.quiet_pipe()
        return 141
    except store.WriteError as exc:       # a full disk, ulimit -f, ...: named, its temporary file gone
        print(f"run.py: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:              # a worker's error (or death) arrives here with its message
        print(f"run.py: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
