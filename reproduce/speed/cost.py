"""What the paper's protocol costs: estimated from measured per-generation costs, and
measured from what the protocol's runs left on disk.

    python -m reproduce.speed.cost                        # measured: results/protocol/table*.log and its results files
    python -m reproduce.speed.cost --estimate             # estimated (run it on an idle machine; benchmark.py --protocol)

The estimate: Tables II-VII, every column of tables.TABLES with all its methods, 10
environment changes x 3 seeds, the per-case generation counts of config.CASE_DEFAULTS,
from CPU seconds per generation and per episode measured here (process time, 1 worker).

Measured, per table and column:
- job-hours: the wall-clock of each finished job as the protocol logged it ("[i/n] ...
  (N s)"): pre-training, the universal policies and every method's adaptation of one
  (run, seed).  Each job runs on one worker, two at once on a 2-core machine, so their
  sum is what the two cores spent (two jobs at once each run slower than one alone:
  compare with the estimate's "two at once" column).
- adaptation seconds: the sum of the results files' `seconds` (adaptation only).
- wall-clock: per table, the time between its log's "== Table N" line and its last
  finished job (each job line carries its time), summed over the sessions that ran it
  (what a stopped session was running is lost and not counted).
"""
import argparse
import functools
import glob
import os
import re
import sys
import time
from collections import defaultdict
from datetime import datetime, timezone

import numpy as np

import envs_nav
import nes
from machinery import config, console, pool, results
from reproduce.reading import resultset, tables


def make_env_of(name):
    """The environment builder of a case ('1', '2', '3') or robot name."""
    if str(name).isdigit():
        return functools.partial(envs_nav.make, int(name))
    import envs_mujoco
    return functools.partial(envs_mujoco.make, name)


def _timed_rollouts(name, seconds, barrier=None):
    """ms per rollout of a fixed theta in `name` (a case or robot), rolling out for about
    `seconds` of wall time; with a barrier, only after every process has reached it."""
    env = make_env_of(name)()
    theta = nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0],
                           np.random.default_rng(0))
    env.set_task(env.sample_task(np.random.default_rng(1)))
    nes.rollout(env, theta, 0)
    if barrier is not None:
        barrier.wait()
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        nes.rollout(env, theta, 0)
        n += 1
    return (time.perf_counter() - start) / n * 1e3


def _in_process(name, seconds, barrier, out):
    out.put(_timed_rollouts(name, seconds, barrier))


def two_process_slowdown(name, seconds=3.0):
    """(ms per rollout alone, ms per rollout in each of two processes at once).  The two
    start together (a barrier) and each rolls out for `seconds`, so they overlap for the
    whole measurement: a short one lets one process finish before the other starts, and
    hides the slowdown (it read +11% here where two long jobs run 70% slower each)."""
    import multiprocessing
    ctx = multiprocessing.get_context("fork")
    alone = _timed_rollouts(name, seconds)
    barrier, out = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=_in_process, args=(name, seconds, barrier, out)) for _ in range(2)]
    for p in procs:
        p.start()
    both = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return alone, float(np.mean(both))


# ---------------------------------------------------------------- the estimate
# Tables II-VII: (case tag, methods), 10 environment changes x 3 seeds each (tables.TABLES);
# '1-disc' is Table III's discrepancy study (IW-IES-Mix and the four baselines).
PROTOCOL = tables.protocol_columns()        # [(case tag, methods)], e.g. ("1-disc", BASE + ["mix"])


def cpu_per_episode(name, policy=nes.mlp_policy, init=nes.init_theta, n=20):
    """(CPU seconds per full-length episode, the fraction of the horizon a random theta's
    episodes last).  Process time, what a CPU-hour counts.  A random Hopper falls within
    about 30 of the 100 steps, a trained one runs the horizon: the cost is per step times H."""
    env = make_env_of(name)()
    theta = init(env.observation_space.shape[0], env.action_space.shape[0], np.random.default_rng(0))
    nes.rollout(env, theta, 0, policy)
    steps, start = 0, time.process_time()
    for i in range(n):
        nes.rollout(env, theta, i, policy)
        steps += env.t
    per_step = (time.process_time() - start) / steps
    return per_step * env.horizon, steps / (n * env.horizon)


def cpu_per_generation(name, generations):
    """CPU seconds per generation of the lockstep path at 1 worker, pop 16."""
    env = make_env_of(name)()
    theta = nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0],
                           np.random.default_rng(0))
    task = env.sample_task(np.random.default_rng(1))
    with pool.Evaluator(make_env_of(name)) as ev:
        nes.evolve(ev, theta, task, 2, 1e-3, 0.05, 16, (0, 1, 0))
        start = time.process_time()
        nes.evolve(ev, theta, task, generations, 1e-3, 0.05, 16, (0, 1, 0))
        return (time.process_time() - start) / (generations + 1 / 17)


def method_cpu_seconds(method, P, G, gen, episode, hist_episode, changes=10, pop=16):
    """CPU seconds of one seed of `method` on one case (see run.py and baselines.py):
    IW-IES: every (change, seed) job pre-trains its own theta*_1 (its --seed is r + 1000 s),
    P generations (shared by the five variants of a job, counted with each here and removed
    by estimate()), then adapts G; the baselines pre-train G generations over the
    distribution once per seed (the universal policy, --universal-seed s), then G per change.  SO-CMA's search
    and ES-MAML's meta-training run the readable path: 16 and m (m + 1) + 1 = 273 episodes
    a generation; Hist is the LSTM, every episode on the readable path."""
    if method in tables.IWIES:
        return changes * (P + G) * gen
    if method == "robust":
        return G * gen + changes * G * gen
    if method == "so-cma":
        return G * gen + changes * G * pop * episode
    if method == "hist":
        return (1 + changes) * G * (pop + 1) * hist_episode
    if method == "es-maml":
        return G * (pop * (pop + 1) + 1) * episode + changes * G * gen
    raise ValueError(method)


def estimate(generations, seeds=3, changes=10, cluster=64):
    """CPU-hours of Tables II-VII at the paper's generation counts (config.CASE_DEFAULTS),
    from per-generation and per-episode CPU costs measured here, and wall-clock on this
    machine (2 cores, each run on 1 worker) and on a `cluster`-core machine."""
    import baselines
    from machinery import config
    print("per-case CPU cost (process time, 1 worker): lockstep generation, readable episode, Hist episode,"
          " all at full length (H steps an episode)")
    cost = {}
    for case in sorted({c.replace("-disc", "") for c, _ in PROTOCOL}, key=str):
        ep, lasts = cpu_per_episode(case)
        gen = cpu_per_generation(case, generations) / lasts        # full-length episodes too
        hist, _ = cpu_per_episode(case, baselines.hist_policy, baselines.init_hist, n=5)
        cost[case] = gen, ep, hist
        note = f", scaled from random-theta episodes of {lasts:.0%} of H" if lasts < 1 else ""
        print(f"{case:>11}: {gen * 1e3:8.2f} ms/gen {ep * 1e3:8.3f} ms/episode {hist * 1e3:8.2f} ms/Hist episode"
              f" (Hist {hist / ep:.0f}x{note})")
    total, longest, rows = 0.0, 0.0, []
    for tag, methods in PROTOCOL:
        case = tag.replace("-disc", "")
        d = config.CASE_DEFAULTS[case]
        P, G = d["pretrain_generations"], d["generations"]
        secs = {m: method_cpu_seconds(m, P, G, *cost[case], changes=changes) for m in methods}
        shared = (len([m for m in methods if m in tables.IWIES]) - 1) * changes * P * cost[case][0]
        per_seed = sum(secs.values()) - shared           # one pre-training for the IW-IES variants
        longest = max(longest, max(secs.values()))
        total += seeds * per_seed
        rows.append((tag, P, G, per_seed))
    alone, both = two_process_slowdown("1")
    slow = max(1.0, both / alone)          # a faster second process is this machine's noise
    print(f"\n{'case':>11} {'P':>5} {'G':>5}  CPU-hours for {seeds} seeds x {changes} changes: alone, "
          f"and two runs at once ({both / alone - 1:+.0%} each, counted as {slow - 1:+.0%}; cost.py's job hours)")
    for tag, P, G, per_seed in rows:
        print(f"{tag:>11} {P:5d} {G:5d}  {seeds * per_seed / 3600:8.2f} {seeds * per_seed * slow / 3600:8.2f}")
    print(f"{'all':>11} {'':>5} {'':>5}  {total / 3600:8.2f} {total * slow / 3600:8.2f} CPU-hours")
    print(f"this machine, 2 runs at once: {total * slow / 2 / 3600:.1f} h wall-clock")
    print(f"{cluster} cores, one run per core: {max(total / cluster, longest) / 3600:.2f} h wall-clock "
          f"(the longest single run, one method and seed: {longest / 3600:.2f} h, bounds it)")


# ---------------------------------------------------------------- the measured cost
ROOT = os.path.join("results", "protocol")
JOB = re.compile(r"^(\S+Z )?\[\d+/\d+\] (\S+) env-seed (\d+) seed (\d+): .* \((\d+) s(?:, about \d+:\d\d left)?\)$")


class Refused(Exception):
    """A log or a set of results files that cannot be measured: the message names it."""


def stamp(word, where):
    """The time of a log line's stamp `word` (2026-12-14T00:10:00Z); Refused naming the
    line `where` when it is none."""
    try:
        return datetime.strptime(word, "%Y-%m-%dT%H:%M:%SZ")
    except ValueError:
        raise Refused(f"{where}: {word!r} is no time stamp (YYYY-MM-DDTHH:MM:SSZ), which the protocol's "
                      "'== ' lines end with") from None


def from_log(path):
    """{column: {(run, seed): seconds}}, wall-clock seconds (from the log's own lines)."""
    jobs, wall, start, last = defaultdict(dict), 0.0, None, None
    odd = results.not_regular(path)
    if odd:
        raise Refused(f"{path} {odd}, not a protocol log")
    mtime = datetime.fromtimestamp(os.path.getmtime(path), timezone.utc).replace(tzinfo=None)
    try:
        with open(path, errors="replace") as fh:
            lines = fh.read().splitlines()
    except OSError as exc:
        raise Refused(f"{path}: cannot be read ({exc.strerror or exc})") from None
    for number, line in enumerate(lines, 1):
        where = f"{path} line {number}"
        if line.startswith("== ") and "ended" not in line:     # a segment starts (== Table 4, == selection: ...)
            if start is not None and last is not None:
                wall += (last - start).total_seconds()
            start, last = stamp(line.split()[-1], where), None
        elif line.startswith("== "):
            last = stamp(line.split()[-1], where)
        else:
            m = JOB.match(line.strip())
            if m:
                at, column, run, seed, secs = m.groups()
                jobs[column.removeprefix("case")][(int(run), int(seed))] = int(secs)
                # older lines carry no time: then the log's last write bounds the segment
                last = stamp(at.strip(), where) if at else mtime
    if start is not None and last is not None:
        wall += (last - start).total_seconds()
    return jobs, wall


def adaptation_seconds(root, column):
    """(the sum of the `seconds` of the results files of column `column`, their number):
    one result set (resultset.load: a bad file named and skipped, files of other settings
    refused), seconds that are missing counted as 0."""
    folder = os.path.join(root, f"case{column}")
    if not os.path.isdir(folder):
        return 0.0, 0
    try:
        rs = resultset.load(folder)
    except resultset.Refused as exc:
        raise Refused(f"{exc} (the adaptation hours are of one set of settings)") from None
    return sum(r.get("seconds") or 0.0 for r in rs), len(rs)


def logs(root):
    """The protocol's logs: table*.log, then the other sets' (selection.log, heldout*.log)."""
    tables_ = sorted(glob.glob(os.path.join(root, "table*.log")))
    return tables_ + sorted(set(glob.glob(os.path.join(root, "*.log"))) - set(tables_))


def measured(root=ROOT):
    print("| table | column | jobs | job-hours | per (run, seed) | wall-clock h (table) |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    per_column = defaultdict(float)
    for log in logs(root):
        name = os.path.basename(log)[:-4]
        table = name[5:] if name.startswith("table") else name       # selection, heldout4, ...
        jobs, wall = from_log(log)
        for i, (column, done) in enumerate(sorted(jobs.items())):
            secs = sum(done.values())
            per_column[column] += secs
            print(f"| {table} | {column} | {len(done)} | {secs / 3600:.2f} | {secs / len(done):.0f} s | "
                  + (f"{wall / 3600:.2f} |" if i == 0 else "|"))
    print()
    print("| column | job-hours, all tables | adaptation hours (results files) | files |")
    print("| --- | ---: | ---: | ---: |")
    for column, secs in sorted(per_column.items()):
        adapt, n = adaptation_seconds(root, column)
        print(f"| {column} | {secs / 3600:.2f} | {adapt / 3600:.2f} | {n} |")


def parse(argv):
    """The arguments, each checked before any work (one line naming the flag, exit 2)."""
    parser = config.Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--estimate", action="store_true", help="estimate from costs measured now")
    parser.add_argument("--generations", type=int, default=None,
                        help="--estimate: generations timed per case (default: 20)")
    parser.add_argument("--root", default=None, help="the protocol's results, measured (run.py --out "
                        f"OUT: OUT/protocol; default: {ROOT})")
    args = parser.parse_args(argv)
    if args.estimate:
        if args.root is not None:
            config.fail("--root applies only to the measured cost, not --estimate")
        if args.generations is None:
            args.generations = 20
        if args.generations < 1:
            config.fail(f"--generations must be a positive integer, got {args.generations}")
        return args
    if args.generations is not None:
        config.fail("--generations applies only with --estimate")
    args.root = ROOT if args.root is None else args.root
    if os.path.lexists(args.root) and not os.path.isdir(args.root):
        config.fail(f"--root {args.root}: is a file, not a directory")
    if not os.path.isdir(args.root):
        config.fail(f"--root {args.root}: no such directory")
    if not glob.glob(os.path.join(args.root, "table*.log")):
        config.fail(f"--root {args.root}: no protocol log (table*.log) there to measure")
    return args


PROG = "cost.py"


def main(argv=None):
    return console.command(command, argv, PROG)


def command(argv):
    args = parse(argv)
    try:
        if args.estimate:
            estimate(args.generations)
        else:
            measured(args.root)
    except Refused as exc:
        console.say(PROG, f"refused: {exc}")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
