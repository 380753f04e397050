"""The paper's statistical protocol (Section IV-A): R environment changes x S seeds per
method, one results file each, and the paper's tables and figures from them.

    python run.py --table 4            # run what is missing for Table IV, then print it
    python run.py --figure 3 --quick   # a smoke run of Fig. 3
    python run.py --case 2 --metric all --runs 10 --seeds 3

Every (case, run, seed) is one job, a Config (config.make, as `run.py` would parse it)
that experiment.run runs, with its own files under
OUT/protocol/case{C}/ (OUT/quick/ with --quick); a job whose files exist, are readable
and were made with the same settings is skipped, so an interrupted protocol resumes where
it stopped (a file of other settings is set aside as *.stale and recomputed).  The
tables and figures read only the files of this protocol's jobs.  Reporting is tables.py's.
"""
import concurrent.futures
import dataclasses
import os
import time

import numpy as np

from machinery import config, lock, pool, results, store
from machinery.config import APPLIES, fail, protocol_root
from machinery.experiment import methods_of, missing, run, tag
from names import BASELINES, METHOD_NAMES, METRICS, ROBOTS
from reproduce.reading import tables

# The protocol passes these on to every job; its own are PROTOCOL_OWN, and --runs/--seeds
# without --table/--figure also take the case and methods (ONE_CASE).  Others are an error.
PASS_ON = ("pop", "sigma", "horizon", "generations", "lr", "pretrain_generations", "pretrain_lr",
           "fitness", "schedule", "mixing", "distance", "novelty_ref", "rho_n", "rho_q", "decay_n", "decay_q",
           "delta_rho_n", "delta_rho_q", "goal_velocities", "start_method", "train_velocities",
           "universal_generations", "episode_start", "tasks", "puddle_rule", "torso")
PROTOCOL_OWN = ("workers", "pool", "out", "cache", "runs", "seeds", "table", "figure", "quick", "quiet")
ONE_CASE = ("case", "metric", "baseline", "discrepancy")
QUICK = dict(generations=6, pretrain_generations=6, pop=4)


def check(cfg):
    """The protocol's rules for the flags of --table, --figure or --runs/--seeds (one line,
    exit 2): what it takes (PASS_ON, PROTOCOL_OWN, and ONE_CASE for --runs/--seeds), and
    that a case-bound flag applies to one of its columns."""
    if cfg.table and cfg.figure:
        fail("--table and --figure: give one (each runs its own protocol)")
    if cfg.table == 5 and (cfg.runs or cfg.seeds):
        fail("--table 5 times one Case I run per method and worker count: no --runs/--seeds")
    allowed = PASS_ON + PROTOCOL_OWN + (() if cfg.table or cfg.figure else ONE_CASE)
    mode = f"--table {cfg.table}" if cfg.table else f"--figure {cfg.figure}" if cfg.figure else "--runs/--seeds"
    names = [f.name for f in dataclasses.fields(config.Config)]
    extra = sorted(cfg.given - set(allowed), key=names.index)
    if extra:
        fail(f"{', '.join(map(config.flag, extra))} does not apply to {mode}"
             + (" (it sets the case and methods itself)" if set(extra) & set(ONE_CASE) else ""))
    columns = columns_of(cfg)
    for name, cases, what in APPLIES:
        if name in cfg.given and not any(column in cases for column, _ in columns):
            fail(f"{config.flag(name)} applies only to {what}, not {mode}")
    needs = {"train_velocities": ROBOTS, "universal_generations": (*ROBOTS, "1", "2", "3")}
    for name, cases in needs.items():
        if name in cfg.given and not any(column.removesuffix("-disc") in cases and set(methods) & set(BASELINES)
                                         for column, methods in columns):
            fail(f"{config.flag(name)} applies only to a protocol with baselines"
                 + (" on the robots" if name == "train_velocities" else ""))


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
NEUTRAL = ("start_method",)       # settings that change no number: protocols may differ in them


def locked(settings):
    """What the protocol's folder lock compares: its job settings but the NEUTRAL ones."""
    return {k: v for k, v in settings.items() if k not in NEUTRAL}


def protocol_jobs(cfg, columns, root):
    """One job's Config per (column, run r, seed s): every method of the column on the
    environment change of run r (env_seed r) with the ES seed r + 1000 s (so seed 0 of run
    r is exactly `run.py --seed r`); the baselines' universal policy is seed s's in every
    run (universal_seed s): it does not depend on the environment change.  Each job runs
    with one worker (job_config gives it more when it runs alone)."""
    R = cfg.runs or (2 if cfg.quick else 10)
    S = cfg.seeds or (1 if cfg.quick else 3)
    settings = job_settings(cfg)
    jobs = []
    for column, methods in columns:
        case = column.removesuffix("-disc")
        metrics = [m for m in methods if m in METRICS]
        bases = [m for m in methods if m in BASELINES]
        metric = metrics[0] if len(metrics) == 1 else ("all" if metrics else "none")
        fields = dict(case=case, out=os.path.join(root, f"case{column}"), resume=True, quiet=True,
                      on_stale="recompute", cache=cfg.cache or os.path.join(root, "cache"), metric=metric,
                      **(dict(discrepancy=True) if column != case else {}),
                      **(dict(compare="none") if metrics in (["n"], ["qu"], ["mix"]) and not bases else {}),
                      **(dict(baseline=bases[0] if len(bases) == 1 else "all") if bases else {}),
                      **applicable(settings, case, metric, bool(bases)))
        jobs += [job_config(dict(fields, env_seed=r, seed=r + 1000 * s,
                                 **(dict(universal_seed=s) if bases else {})))
                 for r in range(R) for s in range(S)]
    return jobs


def job_config(fields, workers=1):
    """The Config of one job (config.make: checked as a single run is)."""
    cfg = config.make(**fields, workers=workers)
    cfg.fields = fields
    return cfg


def _protocol_job(cfg):
    start = time.perf_counter()
    table, _ = run(cfg, log=lambda *a: None)
    return cfg, table, time.perf_counter() - start


def run_protocol(cfg, columns, root, log):
    """Run every job whose results are not all on disk, readable and of these settings.
    With --workers N > 1 and more than one job, N jobs run at once, one process each
    (independent runs scale better than splitting one population, and fill a cluster with
    more cores than a population has instances: --pool ray); a single job uses the workers
    for its population.  A pool process that dies stops the protocol (pool.WorkerDied)."""
    jobs = protocol_jobs(cfg, columns, root)
    todo = [job for job in jobs if missing(job, sum(methods_of(job), ()))]
    log(f"protocol: {len(jobs)} jobs, {len(jobs) - len(todo)} already done, results in {root}")
    parallel = cfg.workers > 1 and len(todo) > 1
    if not parallel:                     # one job at a time: its population takes the workers
        todo = [job_config(job.fields, cfg.workers) for job in todo]
    if parallel and cfg.pool == "ray":
        workers = pool.ray_pool(min(cfg.workers, len(todo)))
    elif parallel:
        workers = pool.process_pool(min(cfg.workers, len(todo)), cfg.start_method)
    else:
        workers = None

    try:
        i, start = 0, time.monotonic()
        for job, table, seconds in scheduled(todo, workers, cfg.pool, min(cfg.workers, len(todo))):
            i += 1
            cells = ", ".join(f"{METHOD_NAMES[m]} {np.mean(v):.2f}" for m, v in table.items())
            log(f"{time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())} [{i}/{len(todo)}] "
                f"{os.path.basename(job.out)} env-seed {job.env_seed} "
                f"seed {job.seed}: {cells} ({seconds:.0f} s{left(time.monotonic() - start, i, len(todo))})")
    finally:
        if cfg.pool == "ray" and workers is not None:
            workers.terminate()
        elif workers is not None:
            pool.stop(workers)
    return jobs


def left(elapsed, done, total):
    """', about H:MM left' at the pace so far (the first jobs, which pre-train the baselines'
    universal policies, are slower: an upper bound early on), or '' when all are done."""
    if done >= total:
        return ""
    minutes = round(elapsed / done * (total - done) / 60)
    return f", about {minutes // 60}:{minutes % 60:02d} left"


def provides(job):
    """The universal policies a job pre-trains for the later runs (its column and universal
    seed), or None: a job without baselines needs none and gives none."""
    return (job.out, job.universal_seed) if job.baseline is not None else None


def scheduled(todo, workers, pool_kind, n, job=None):
    """_protocol_job of every job of todo, yielded as each finishes, at most n at once.  A
    later run of a column waits for run 0 of its universal seed (which pre-trains the
    baselines' universal policies it loads), and only for that one: every other job
    starts as soon as a worker is free.  Jobs go run by run (run 0 of every column, then
    run 1 of every column, ...), so a table stopped half-way has its columns equally far.
    workers None: one at a time in that order.  job: what runs a job's arguments
    (default _protocol_job)."""
    job = job or _protocol_job

    def first(cfg):
        return cfg.env_seed == 0
    queue = sorted(todo, key=lambda cfg: cfg.env_seed)          # stable: columns in order
    blocking = {provides(a) for a in queue if first(a) and provides(a)}
    if workers is None:
        yield from map(job, queue)
        return

    def start(args):
        if pool_kind == "ray":
            return workers.apply_async(job, (args,))
        return pool.submit(workers, job, args)

    def finished(handles):                   # [(handle, result)] of those done (waits for one)
        if pool_kind == "ray":
            return _ray_finished(handles)
        done, _ = concurrent.futures.wait(handles, return_when=concurrent.futures.FIRST_COMPLETED)
        return [(h, next(pool.results(workers, [h]))) for h in done]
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
    mine = [c for c in jobs if c.out == column_dir]
    runs = {(c.seed, c.env_seed) for c in mine}
    return lambda r: ((r["seed"], results.run_of(r)) in runs and bool(mine) and
                      not results.differences(results.saved_settings(r), results.settings(mine[0], r["metric"]),
                                              ignore=results.SEEDS))


def main(cfg, log):
    """--table N, --figure N, or --runs/--seeds for one case: run what is missing, report
    (holding the lock on OUT/protocol meanwhile)."""
    root = protocol_root(cfg)
    held = lock.hold(root, locked(job_settings(cfg)))
    try:
        return _main(cfg, root, log)
    finally:
        lock.release(root, held)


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
            job = job_config(dict(case="1", metric=metric, **(dict(compare="none") if metric != "ca" else {}),
                                  resume=True, on_stale="recompute", quiet=True,
                                  out=os.path.join(root, f"workers{w}"),
                                  cache=cfg.cache or os.path.join(root, "cache"),
                                  **applicable(given, "1", metric)), workers=w)
            if missing(job, (metric,)):
                _, _, seconds = _protocol_job(job)
                log(f"Table V: {METHOD_NAMES[metric]} at {w} workers: {seconds:.1f} s")
    text = "Table V (ours): adaptation seconds on Case I (speed-up over 1 worker)\n\n" + tables.runtime_table(root)
    store.write_text(os.path.join(root, "table5.md"), text + "\n")
    print(text)
