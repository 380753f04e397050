"""The paper's statistical protocol (Section IV-A): R environment changes x S seeds per
method, one results file each, and the paper's tables and figures from them.

    python run.py --table 4            # run what is missing for Table IV, then print it
    python run.py --figure 3 --quick   # a smoke run of Fig. 3
    python run.py --case 2 --metric all --runs 10 --seeds 3

Every (case, method, run, seed) is one `run.py` job with its own files under
OUT/protocol/case{C}/ (OUT/quick/ with --quick); a job whose files exist, are readable
and were made with the same settings is skipped, so an interrupted protocol resumes where
it stopped (a file of other settings is set aside as *.stale and recomputed).  The
tables and figures read only the files of this protocol's jobs.  Reporting is tables.py's.
"""
import concurrent.futures
import fcntl
import json
import os
import time

import numpy as np

from machinery import store
from reproduce import resultset, tables
from machinery.config import APPLIES, PASS_ON, fail, parse_config, protocol_root, shown
from machinery.experiment import methods_of, missing, run, saved_settings, settings, tag
from names import BASELINES, METHOD_NAMES, METRICS, ROBOTS
from machinery.pool import process_pool, ray_pool, results, stop, submit

SEEDS = ("seed", "env_seed", "universal_seed")      # differ from job to job of one column

QUICK = dict(generations=6, pretrain_generations=6, pop=4)


def job_settings(cfg):
    """{name: value} of the settings every job of this protocol is given (--quick's, then
    the flags of PASS_ON given on the command line)."""
    settings = dict(QUICK) if cfg.quick else {}
    settings.update({name: getattr(cfg, name) for name in PASS_ON if name in cfg.given})
    return settings


def applicable(settings, case, metric, baselines=False):
    """The job_settings a job of this case, --metric and (with or without) baselines takes:
    the case-bound flags of config.APPLIES only for their cases, --novelty-ref only -N's
    and -Mix's, the universal policy's flags only with baselines (a job would refuse them)."""
    out = dict(settings)
    for name, cases, _ in APPLIES:
        if case not in cases:
            out.pop(name, None)
    if metric not in ("n", "mix", "all"):
        out.pop("novelty_ref", None)
    if not baselines:
        out.pop("universal_generations", None)
    if not (baselines and case in ROBOTS):
        out.pop("train_velocities", None)
    return out


# ---------------------------------------------------------------- one protocol per folder
LOCK = ".protocol.lock"
NEUTRAL = ("start_method",)       # settings that change no number: protocols may differ in them


def lock(root, settings):
    """Hold the protocol's folder `root` for this process's life (returns the lock's file
    descriptor; os.close releases it).  The lock file root/.protocol.lock holds the
    settings of the protocols holding it and their pids; each holds a shared flock on
    it, which the kernel drops when the process ends however it ends (so a killed
    protocol leaves no stale lock).  Protocols of the same settings share the folder
    (their jobs write the same files); one of other settings while it is held is refused
    (exit 2, one line naming what differs and the pids).  A flock on the folder itself
    makes the check and the join one step.  unlock(root, fd) releases it."""
    mine = json.loads(json.dumps({k: v for k, v in settings.items() if k not in NEUTRAL}))
    os.makedirs(root, exist_ok=True)
    guard = os.open(root, os.O_RDONLY)
    try:
        fcntl.flock(guard, fcntl.LOCK_EX)
        fd = os.open(os.path.join(root, LOCK), os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            held = {"settings": mine, "pids": []}            # nobody holds it: ours now
        except BlockingIOError:
            held = _lock_content(fd)
            if held.get("settings") != mine:
                os.close(fd)
                theirs = held.get("settings")
                what = ("; ".join(_differences(theirs, mine)) if isinstance(theirs, dict)
                        else "settings unknown")
                pids = _alive(held.get("pids", []))
                who = (f"pid{'s' * (len(pids) > 1)} {', '.join(map(str, pids))}" if pids else "pid unknown")
                fail(f"--out {shown(os.path.dirname(root))}: another protocol ({who}) is using "
                     f"{os.path.basename(root)}/ with other settings ({what}); wait for it to end or "
                     "use another --out")
        held["pids"] = _alive(held.get("pids", [])) + [os.getpid()]
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(held) + "\n").encode(), 0)
        fcntl.flock(fd, fcntl.LOCK_SH)      # (from exclusive, or joining other shared holders)
        return fd
    finally:
        fcntl.flock(guard, fcntl.LOCK_UN)
        os.close(guard)


def unlock(root, fd):
    """Release lock(root, ...)'s hold `fd`, taking this process's pid out of the lock file."""
    guard = os.open(root, os.O_RDONLY)
    try:
        fcntl.flock(guard, fcntl.LOCK_EX)
        held = _lock_content(fd)
        held["pids"] = [pid for pid in _alive(held.get("pids", [])) if pid != os.getpid()]
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(held) + "\n").encode(), 0)
    finally:
        os.close(fd)
        fcntl.flock(guard, fcntl.LOCK_UN)
        os.close(guard)


def _lock_content(fd):
    try:
        held = json.loads(os.pread(fd, 1 << 20, 0).decode() or "{}")
        return held if isinstance(held, dict) else {}
    except ValueError:
        return {}


def _alive(pids):
    """The pids of `pids` whose process still exists (signal 0 sends nothing)."""
    out = []
    for pid in pids:
        if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        except PermissionError:           # another user's: it exists
            pass
        out.append(pid)
    return out


def _differences(theirs, mine):
    """'name: theirs -> mine' for every setting that differs ('default' where not given)."""
    return [f"{k}: {theirs.get(k, 'default')} -> {mine.get(k, 'default')}"
            for k in sorted(set(theirs) | set(mine)) if theirs.get(k) != mine.get(k)]


def flags(settings):
    """{name: value} -> ["--name", "value", ...] for run.py."""
    return [x for name, v in settings.items() for x in (f"--{name.replace('_', '-')}", str(v))]


def protocol_jobs(cfg, columns, root):
    """One run.py argument list per (column, run r, seed s): every method of the column on
    the environment change of run r (--env-seed r) with the ES seed r + 1000 s (so seed 0
    of run r is exactly `run.py --seed r`); the baselines' universal policy is seed s's in
    every run (--universal-seed s): it does not depend on the environment change."""
    R = cfg.runs or (2 if cfg.quick else 10)
    S = cfg.seeds or (1 if cfg.quick else 3)
    settings = job_settings(cfg)
    jobs = []
    for column, methods in columns:
        case = column[:-5] if column.endswith("-disc") else column
        metrics = [m for m in methods if m in METRICS]
        bases = [m for m in methods if m in BASELINES]
        metric = metrics[0] if len(metrics) == 1 else ("all" if metrics else "none")
        args = ["--case", case, "--out", os.path.join(root, f"case{column}"), "--resume", "--quiet",
                "--on-stale", "recompute", "--cache", cfg.cache or os.path.join(root, "cache"),
                *(["--discrepancy"] if column != case else []),
                "--metric", metric,
                *(["--compare", "none"] if metrics in (["n"], ["qu"], ["mix"]) and not bases else []),
                *(["--baseline", bases[0] if len(bases) == 1 else "all"] if bases else []),
                *flags(applicable(settings, case, metric, bool(bases)))]
        jobs += [args + ["--env-seed", str(r), "--seed", str(r + 1000 * s),
                         *(["--universal-seed", str(s)] if bases else [])]
                 for r in range(R) for s in range(S)]
    return jobs


def _protocol_job(args):
    cfg = parse_config(args)
    start = time.perf_counter()
    table, _ = run(cfg, log=lambda *a: None)
    return args, table, time.perf_counter() - start


def value(args, flag):
    return args[args.index(flag) + 1]


def run_protocol(cfg, columns, root, log):
    """Run every job whose results are not all on disk, readable and of these settings.
    With --workers N > 1 and more than one job, N jobs run at once, one process each
    (independent runs scale better than splitting one population, and fill a cluster with
    more cores than a population has instances: --pool ray); a single job uses the workers
    for its population.  A pool process that dies stops the protocol (pool.WorkerDied)."""
    jobs = protocol_jobs(cfg, columns, root)
    todo = []
    for args in jobs:
        c = parse_config(args)
        if missing(c, sum(methods_of(c), ())):
            todo.append(args)
    log(f"protocol: {len(jobs)} jobs, {len(jobs) - len(todo)} already done, results in {root}")
    parallel = cfg.workers > 1 and len(todo) > 1
    todo = [a + ["--workers", "1" if parallel else str(cfg.workers)] for a in todo]
    if parallel and cfg.pool == "ray":
        workers = ray_pool(min(cfg.workers, len(todo)))
    elif parallel:
        workers = process_pool(min(cfg.workers, len(todo)), cfg.start_method)
    else:
        workers = None

    try:
        i, start = 0, time.monotonic()
        for args, table, seconds in scheduled(todo, workers, cfg.pool, min(cfg.workers, len(todo))):
            i += 1
            cells = ", ".join(f"{METHOD_NAMES[m]} {np.mean(v):.2f}" for m, v in table.items())
            log(f"{time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())} [{i}/{len(todo)}] "
                f"{os.path.basename(value(args, '--out'))} env-seed {value(args, '--env-seed')} "
                f"seed {value(args, '--seed')}: {cells} ({seconds:.0f} s{left(time.monotonic() - start, i, len(todo))})")
    finally:
        if cfg.pool == "ray" and workers is not None:
            workers.terminate()
        elif workers is not None:
            stop(workers)
    return jobs


def left(elapsed, done, total):
    """', about H:MM left' at the pace so far (the first jobs, which pre-train the baselines'
    universal policies, are slower: an upper bound early on), or '' when all are done."""
    if done >= total:
        return ""
    minutes = round(elapsed / done * (total - done) / 60)
    return f", about {minutes // 60}:{minutes % 60:02d} left"


def provides(args):
    """The universal policies a job pre-trains for the later runs (its column and universal
    seed), or None: a job without baselines needs none and gives none."""
    return (value(args, "--out"), value(args, "--universal-seed")) if "--universal-seed" in args else None


def scheduled(todo, workers, pool_kind, n, job=None):
    """_protocol_job of every job of todo, yielded as each finishes, at most n at once.  A
    later run of a column waits for run 0 of its universal seed (which pre-trains the
    baselines' universal policies it loads), and only for that one: every other job
    starts as soon as a worker is free.  Jobs go run by run (run 0 of every column, then
    run 1 of every column, ...), so a table stopped half-way has its columns equally far.
    workers None: one at a time in that order.  job: what runs a job's arguments
    (default _protocol_job)."""
    job = job or _protocol_job

    def first(args):
        return value(args, "--env-seed") == "0"
    queue = sorted(todo, key=lambda a: int(value(a, "--env-seed")))     # stable: columns in order
    blocking = {provides(a) for a in queue if first(a) and provides(a)}
    if workers is None:
        yield from map(job, queue)
        return

    def start(args):
        if pool_kind == "ray":
            return workers.apply_async(job, (args,))
        return submit(workers, job, args)

    def finished(handles):                   # [(handle, result)] of those done (waits for one)
        if pool_kind == "ray":
            return _ray_finished(handles)
        done, _ = concurrent.futures.wait(handles, return_when=concurrent.futures.FIRST_COMPLETED)
        return [(h, next(results(workers, [h]))) for h in done]
    running = {}
    while queue or running:
        while len(running) < n:
            ready = next((a for a in queue if first(a) or provides(a) not in blocking), None)
            if ready is None:
                break
            queue.remove(ready)
            running[start(ready)] = ready
        for handle, out in finished(list(running)):
            args = running.pop(handle)
            if first(args):
                blocking.discard(provides(args))
            yield out


def _ray_finished(handles):
    """[(handle, result)] of the Ray AsyncResults among handles that are ready (waits for one)."""
    while True:
        done = [h for h in handles if h.ready()]
        if done:
            return [(h, h.get()) for h in done]
        time.sleep(0.2)


def of_these_jobs(jobs, column_dir):
    """keep(results file) for tables.py: only the files the protocol's jobs for this column
    directory made with its settings (not older runs or other settings left in it)."""
    mine = [parse_config(a) for a in jobs if value(a, "--out") == column_dir]
    runs = {(c.seed, c.env_seed) for c in mine}
    return lambda r: ((r["seed"], resultset.run_of(r)) in runs and bool(mine) and
                      not store.differences(saved_settings(r), settings(mine[0], r["metric"]), ignore=SEEDS))


def main(cfg, log):
    """--table N, --figure N, or --runs/--seeds for one case: run what is missing, report
    (holding the lock on OUT/protocol meanwhile)."""
    root = protocol_root(cfg)
    columns = columns_of(cfg)
    for name, cases, what in APPLIES:
        if name in cfg.given and not any(column in cases for column, _ in columns):
            fail(f"--{name.replace('_', '-')} applies only to {what}, not "
                 f"{'--table ' + str(cfg.table) if cfg.table else '--figure ' + str(cfg.figure)}")
    needs = {"train_velocities": ROBOTS, "universal_generations": (*ROBOTS, "1", "2", "3")}
    for name, cases in needs.items():
        if name in cfg.given and not any(column.removesuffix("-disc") in cases and set(methods) & set(BASELINES)
                                         for column, methods in columns):
            fail(f"--{name.replace('_', '-')} applies only to a protocol with baselines"
                 + (" on the robots" if name == "train_velocities" else ""))
    held = lock(root, job_settings(cfg))
    try:
        return _main(cfg, root, log)
    finally:
        unlock(root, held)


def columns_of(cfg):
    """[(column tag, methods)] of the protocol asked for (Table V: Case I's four variants)."""
    if cfg.table == 5:
        return [("1", ["ca", "n", "qu", "mix"])]
    if cfg.table:
        return [(column, tables.TABLES[cfg.table][1]) for column in tables.TABLES[cfg.table][0]]
    if cfg.figure:
        return tables.FIGURES[cfg.figure]
    return [(tag(cfg), list(sum(methods_of(cfg), ())))]


def _main(cfg, root, log):
    if cfg.table == 5:
        return runtime(cfg, os.path.join(root, "table5"), log)
    columns = columns_of(cfg)
    jobs = run_protocol(cfg, columns, root, log)
    dirs = {t: os.path.join(root, f"case{t}") for t, _ in columns}
    keep = {t: of_these_jobs(jobs, d) for t, d in dirs.items()}
    size = ("" if not (cfg.runs or cfg.seeds) else                  # not the default size: its own name
            f"-{cfg.runs or (2 if cfg.quick else 10)}x{cfg.seeds or (1 if cfg.quick else 3)}")
    if cfg.figure:
        path = os.path.join(root, f"figure{cfg.figure}{size}.png")
        tables.paper_figure(cfg.figure, dirs, path, keep)
        print(f"saved {path}")
        return
    if cfg.table:
        text = f"Table {cfg.table} (ours beside the paper's)\n\n" + tables.paper_table(cfg.table, dirs, keep)
        path = os.path.join(root, f"table{cfg.table}{size}.md")
    else:
        text = tables.markdown([dirs[tag(cfg)]], keep[tag(cfg)])
        path = os.path.join(root, f"case{tag(cfg)}.md")
    store.write_text(path, text + "\n")
    print(text + f"\n\nsaved {path}")


def runtime(cfg, root, log):
    """Table V: seconds of one Case I adaptation per IW-IES variant at 1, 2, ... workers
    (up to the cores present), one after another so the timings do not compete."""
    given = job_settings(cfg)
    for w in range(1, (os.cpu_count() or 1) + 1):
        for metric in ("ca", "n", "qu", "mix"):
            args = ["--case", "1", "--metric", metric, *(["--compare", "none"] if metric != "ca" else []), "--workers", str(w),
                    "--resume", "--on-stale", "recompute", "--quiet",
                    "--out", os.path.join(root, f"workers{w}"),
                    "--cache", cfg.cache or os.path.join(root, "cache"), *flags(applicable(given, "1", metric))]
            if missing(parse_config(args), (metric,)):
                _, _, seconds = _protocol_job(args)
                log(f"Table V: {METHOD_NAMES[metric]} at {w} workers: {seconds:.1f} s")
    text = "Table V (ours): adaptation seconds on Case I (speed-up over 1 worker)\n\n" + tables.runtime_table(root)
    store.write_text(os.path.join(root, "table5.md"), text + "\n")
    print(text)
