"""IW-IES from the command line: pre-train, change the environment, adapt (Algorithm 2).

    python run.py --case 1 --metric qu          # Case I, IW-IES-Qu beside CA, the paper's settings
    python run.py --case 2 --metric all         # the five methods of Table IV on Case II
    python run.py --case 2 --baseline all       # the four baselines of Table II (baselines.py)
    python run.py --table 4                     # the paper's protocol for Table IV, then the table

t = 1: plain NES in the original environment M_1 gives theta*_1 and b(pi_theta*_1)
(cached on disk).  t >= 2: the environment changes to M_t and theta is adapted from
theta*_{t-1} with the chosen metric; `--changes K` chains M_1 -> ... -> M_{K+1}.
Writes one JSON file per (case, metric, change, seed) and a PNG learning curve to --out.
The protocol (--runs/--seeds, --table N, --figure N) is reproduce/protocol.py's; the summary
printed after a run is reproduce/reading/summary.py's.
"""
import signal
import sys

import envs_nav
from machinery import config
from machinery import console
from machinery import experiment
from machinery import preflight
from machinery import store
from reproduce import protocol
from reproduce.reading import summary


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
            summary.print_table(cfg, table)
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
