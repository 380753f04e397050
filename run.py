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

from machinery import config
from machinery import experiment
from machinery import preflight
from machinery import store
from reproduce import protocol
from names import METHOD_NAMES, PAPER, case_name

PROTOCOL_TABLE = {"1": 4, "2": 4, "3": 6, "swimmer": 7, "hopper": 7, "halfcheetah": 7}


def print_table(cfg, table):
    """Average return over the adaptation generations, per method and change (Tables II-VII),
    and what the paper's number beside it is."""
    tag = experiment.tag(cfg)
    paper = PAPER.get(tag, {})
    head = " | ".join(f"change {k}" for k in range(1, cfg.changes + 1))
    print(f"\nAverage return over {cfg.generations} adaptation generations, "
          f"{case_name(tag)}, seed {cfg.seed}")
    print(f"{'method':<11} | {head} | mean     | paper")
    for method, avgs in table.items():
        cells = " | ".join(f"{a:8.2f}" for a in avgs)
        print(f"{METHOD_NAMES[method]:<11} | {cells} | {np.mean(avgs):8.2f} | {paper.get(method, float('nan')):6.2f}")
    ours = protocol_means(tag, list(table))
    if ours:
        print("\nOur protocol on the same case (10 changes x 3 seeds, results/protocol; "
              "results/report/tables.md): " + ", ".join(f"{METHOD_NAMES[m]} {x:.2f} +- {se:.2f}"
                                                         for m, (x, se) in ours.items()))
    if paper and table:
        n = PROTOCOL_TABLE[cfg.case] if not cfg.discrepancy else 3
        runs = "one environment change" if cfg.changes == 1 else f"{cfg.changes} environment changes"
        print(f"\nThis is {runs} with one ES seed, and one change can land far from a mean over "
              "many (docs/report.md shows ours change by change).  The paper's text gives its numbers "
              "as means over 10 changes x 3 seeds; its authors' script averaged picked runs "
              f"(docs/paper-notes.md).  The paper's protocol, ours: python run.py --table {n}")


def protocol_means(tag, methods):
    """{method: (mean, standard error over changes)} of the committed protocol's development
    set (changes 0-9 x 3 seeds) for this case, or {} where the clone has none."""
    from reproduce.reading import resultset, stats
    d = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "protocol", f"case{tag}")
    if not os.path.isdir(d):
        return {}
    try:
        rs = resultset.load(d, changes=range(10), seeds=3)
    except resultset.Refused:
        return {}
    return {m: stats.mean_se(xs) for m in methods
            if len(xs := stats.per_run(rs, m)[0]) == 10 and stats.seeds_per_change(rs, m) == "3"}


class Console:
    """Standard output that a failed write does not stop: on a full device or an I/O
    error the run goes on and saves everything, the rest of its output is dropped, and
    one warning says so (main then exits 1: what was asked for was not all printed).  A
    closed pipe (BrokenPipeError) still stops the run, as `| head` expects."""

    def __init__(self, stream):
        self.stream, self.lost = stream, None

    def _lose(self, exc):
        self.lost = exc
        try:                              # the unwritten buffer goes nowhere, not to the exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), self.stream.fileno())
        except (OSError, ValueError):
            pass
        try:
            print(f"run.py: warning: cannot write to standard output ({exc.strerror or exc}); "
                  "going on without it, results files are saved as usual", file=sys.stderr, flush=True)
        except OSError:
            pass

    def write(self, text):
        if self.lost is None:
            try:
                return self.stream.write(text)
            except BrokenPipeError:
                raise
            except OSError as exc:
                self._lose(exc)
        return len(text)

    def flush(self):
        if self.lost is None:
            try:
                self.stream.flush()
            except BrokenPipeError:
                raise
            except OSError as exc:
                self._lose(exc)

    def __getattr__(self, name):
        return getattr(self.stream, name)


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the unfinished change stops, the finished ones stay."""


def terminate(signum, frame):
    raise Terminated()


def main(argv=None):
    cfg = config.parse_config(argv, __doc__)
    if config.is_protocol(cfg):
        protocol.check(cfg)
    preflight.check(cfg, config.protocol_root(cfg) if config.is_protocol(cfg) else cfg.out)
    log = (lambda *a: None) if cfg.quiet else (lambda msg: print(msg, flush=True))
    signal.signal(signal.SIGTERM, terminate)
    console = sys.stdout = Console(sys.stdout)
    try:
        if config.is_protocol(cfg):
            protocol.main(cfg, log)
        else:
            table, saved = experiment.run(cfg, log)
            print_table(cfg, table)
            print("\nsaved:", *saved, sep="\n  ")
        sys.stdout.flush()
        return 1 if console.lost else 0
    except KeyboardInterrupt as stop:
        what = "terminated" if isinstance(stop, Terminated) else "interrupted"
        again = ("rerun the same command to go on" if config.is_protocol(cfg)
                 else "rerun with --resume to go on")
        print(f"\n{what}: finished results are saved (and their curves), the unfinished "
              f"change is not; {again}", file=sys.stderr)
        return 143 if isinstance(stop, Terminated) else 130
    except BrokenPipeError:               # e.g. run.py ... | head -1: stop quietly, as cat would
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except store.WriteError as exc:       # a full disk, ulimit -f, ...: named, its temporary file gone
        print(f"run.py: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:              # a worker's error (or death) arrives here with its message
        print(f"run.py: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    finally:
        sys.stdout = console.stream


if __name__ == "__main__":
    sys.exit(main())
