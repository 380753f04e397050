"""One experiment: the environments, caching theta*, running Algorithm 2 (nes.iwies) or a
baseline with the settings of config.Config, and saving one results file per change.

run.py is the command line on top of this; the protocol (reproduce/protocol.py) runs
many of these.  Results: one file per method and change (machinery/results.py says what
it is) and a PNG learning curve; pre-trained policies: CACHE/*.npz, keyed by everything
they depend on.  A run holds its --out (machinery/lock.py) while it writes there.
"""
import dataclasses
import functools
import os
import time

import numpy as np

import baselines
import envs_nav
import nes
from machinery import lock, pool, results, store
import weights
from machinery.config import Config, curves_label, fail, is_protocol, methods, train_range
from names import METHOD_NAMES, METRIC_NAMES, ROBOTS, case_name

# ---------------------------------------------------------------- files
def recorded_config(cfg):
    """The configuration a results file records: every Config field, with --out and
    --cache relative to the output folder (out is "."; the protocol's shared cache is
    "../cache"), so that a file names no directory of the machine that made it."""
    config = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(Config)}
    config["out"] = "."
    if cfg.cache is not None:
        config["cache"] = os.path.relpath(os.path.abspath(cfg.cache), os.path.abspath(cfg.out))
    return config


def cache_dir(cfg):
    return cfg.cache or os.path.join(cfg.out, "cache")


def pretrained(cfg, evaluator, task, log):
    """theta*_1 and b(pi_theta*_1) by plain NES in M_1, cached by everything they depend on."""
    key = dict(case=cfg.case, task=[float(x) for x in task], seed=cfg.seed, pop=cfg.pop,
               sigma=cfg.sigma, horizon=cfg.horizon, generations=cfg.pretrain_generations,
               lr=cfg.pretrain_lr, hidden=list(nes.HIDDEN), version=2)
    if cfg.fitness != "utility":
        key["fitness"] = cfg.fitness
    key.update(env_key(cfg))

    def compute():
        theta, b, returns = nes.pretrain(evaluator, task, cfg, cfg.seed,
                                         nes.reporting(progress(cfg, "pre-train", cfg.pretrain_generations, log)))
        return dict(theta=theta, behaviour=b, returns=np.array(returns))
    shapes = dict(theta=(nes.num_params(evaluator.env.observation_space.shape[0], evaluator.env.action_space.shape[0]),),
                  behaviour=evaluator.env.behaviour().shape)
    z = store.cached(cache_dir(cfg), f"pretrain-case{cfg.case}", key, compute, log, "pre-trained theta*", shapes)
    return z["theta"], z["behaviour"], z["returns"].tolist()


def env_key(cfg):
    """What a cached policy's key adds for an environment that is not the default one
    (Case III's puddle rule, HalfCheetah's torso): nothing for the defaults, so their old
    keys and caches stay valid."""
    return {name: getattr(cfg, name) for name, default in (("puddle_rule", "segment"), ("torso", "xipos"))
            if getattr(cfg, name) != default}


def progress(cfg, label, generations, log):
    every = cfg.log_every or max(1, generations // 10)
    start = time.perf_counter()

    def report(g, r):
        if (g + 1) % every == 0 or g + 1 == generations:
            rate = (time.perf_counter() - start) / (g + 1)
            log(f"case {cfg.case} | {label:<22} | gen {g + 1:>4}/{generations} | "
                f"return {r:8.2f} | {rate:.3f} s/gen")
    return report


def recording(cfg, stats):
    """weights.make_weight_fn, also filling `stats` per generation of each change with the
    population's best return, novelty range and largest weight (the results' "population")."""
    def make(metric, b_prev, hp):
        weight_fn = weights.make_weight_fn(metric, b_prev, hp)
        distance = weights.distance_fn(cfg.distance, b_prev)
        stats.clear()
        stats.update(best_return=[], novelty_min=[], novelty_max=[], max_weight=[])

        def recorded(g, f, b):
            w = np.ones(len(f)) if weight_fn is None else weight_fn(g, f, b)
            N = weights.novelty(b, b_prev, distance)
            for name, x in zip(stats, (weights.quality(f).max(), N.min(), N.max(), w.max())):
                stats[name].append(float(x))
            return w
        return recorded
    return make


def plot_curves(path, cfg, curves):
    """Return of the unperturbed theta per generation, one line per metric, changes in a row."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    for metric, runs in curves.items():
        y = np.concatenate(runs)
        ax.plot(np.arange(1, len(y) + 1), y, label=METHOD_NAMES[metric], lw=1.2)
    for k in range(1, cfg.changes):
        ax.axvline(k * cfg.generations + 0.5, color="grey", ls=":", lw=0.8)
    ax.set(xlabel="generation" + (" (environment changes at dotted lines)" if cfg.changes > 1 else ""),
           ylabel="return of theta", title=f"{case_name(tag(cfg))}, seed {cfg.seed}")
    ax.legend()
    fig.tight_layout()
    try:
        store.save_figure(fig, path, dpi=120)
    finally:
        plt.close(fig)


def env_factory(case, horizon, velocities="authors", puddle_rule="segment", torso="xipos"):
    """A picklable callable that builds the environment of `case` (workers call it too);
    velocities: the robots' goal-velocity distribution (--goal-velocities); puddle_rule:
    Case III's (--puddle-rule); torso: HalfCheetah's observation (--torso)."""
    if case in ROBOTS:
        import envs_mujoco          # only the robots need mujoco
        return functools.partial(envs_mujoco.make, case, horizon, velocities,
                                 **({"torso": torso} if torso != "xipos" else {}))
    return functools.partial(envs_nav.make, int(case), horizon, puddle_rule)


def draw_tasks(cfg, env):
    """[task of M_1, ..., task of M_{K+1}] from --env-seed (default --seed).  The robots'
    'paper' velocities are no draw: run r's change k is the paper's run r + k - 1; nor are
    the authors' navigation tasks (--tasks authors): their M_1, then row r + k - 1."""
    run = cfg.seed if cfg.env_seed is None else cfg.env_seed
    rng = np.random.default_rng([run, 4])
    if cfg.discrepancy:
        return baselines.discrepancy_tasks(rng, cfg.changes)
    if cfg.tasks == "authors":
        return [env.authors_m1.copy()] + [env.authors_task(run + k) for k in range(cfg.changes)]
    if getattr(env, "velocities", None) == "paper":
        return [env.original_task(rng)] + [env.paper_task(run + k) for k in range(cfg.changes)]
    return [env.original_task(rng)] + [env.sample_task(rng) for _ in range(cfg.changes)]


def tag(cfg):
    """The case as the results files name it: '1', ..., or '1-disc' for Table III."""
    return cfg.case + ("-disc" if cfg.discrepancy else "")


def run_baseline(cfg, method, make_env, record, log):
    """A baseline of baselines.py: its universal policy, pre-trained over the distribution
    for --universal-generations (default --generations) at --pretrain-lr (over
    --train-velocities on the robots; cached), is transferred to each new environment
    M_2, ..., M_{K+1} in turn (every change starts again from the universal policy), with
    --generations at --lr, the same noise keys as IW-IES's adaptation.  The universal
    policy depends on --universal-seed (default --seed) only, not on the environments."""
    useed = cfg.seed if cfg.universal_seed is None else cfg.universal_seed
    box = (baselines.authors_train(cfg.case, method.name) if cfg.train_velocities == "authors"
           else train_range(cfg.train_velocities) if cfg.train_velocities else None)
    ucfg = dataclasses.replace(cfg, generations=cfg.universal_generations or cfg.generations)
    stream = (useed, 10 + baselines.BASELINES.index(method.name), 0)
    with pool.Evaluator(method.env_factory(make_env), cfg.workers, cfg.start_method,
                       policy=method.policy, pool=cfg.pool) as ev:
        def compute():
            theta = method.init_theta(ev.env, np.random.default_rng(list(stream)))
            sampler = baselines.train_sampler(cfg.case, ev.env, cfg.discrepancy, box)
            theta, returns = method.pretrain(ev, theta, baselines.task_stream(sampler, cfg.pop, stream),
                                             ucfg, stream, progress(cfg, f"{method.label} pre-train",
                                                                    ucfg.generations, log))
            return dict(theta=theta, returns=np.array(returns))
        key = dict(baseline=method.name, case=cfg.case, discrepancy=cfg.discrepancy, seed=useed,
                   pop=cfg.pop, sigma=cfg.sigma, horizon=cfg.horizon, generations=ucfg.generations,
                   lr=cfg.pretrain_lr, version=1)
        if cfg.case in ROBOTS:        # the distribution it trains over ('paper' draws as 'authors')
            key["velocities"] = {"paper": "authors"}.get(cfg.goal_velocities, cfg.goal_velocities)
        if box and box != baselines.TRAIN_BEFORE[cfg.case]:     # keys from before the setting stay as they were
            key["train"] = [box[0][0], box[1][0]]
        key.update(env_key(cfg))
        shapes = dict(theta=method.init_theta(ev.env, np.random.default_rng(0)).shape)
        theta_u = store.cached(cache_dir(cfg), f"universal-{method.name}-case{cfg.case}", key, compute,
                               log, f"{method.label}'s universal policy", shapes)["theta"]
        for k in range(1, cfg.changes + 1):
            start = time.perf_counter()
            label = f"{method.label} change {k}/{cfg.changes}"
            returns = method.transfer(ev, theta_u, cfg.task_list[k], cfg, (cfg.seed, 1, k),
                                      progress(cfg, label, cfg.generations, log))
            record(method.name, k, returns, time.perf_counter() - start, {})


def run(cfg, log=print):
    """The whole experiment for one configuration: every requested method whose results
    are not already on disk (with --resume), one results file per change as soon as it
    is adapted; then the learning curves of every requested method from disk (also when
    interrupted).  Returns ({method: [average return per change]}, saved paths)."""
    make_env = env_factory(cfg.case, cfg.horizon, cfg.goal_velocities, cfg.puddle_rule, cfg.torso)
    cfg.task_list = draw_tasks(cfg, make_env())
    metrics, methods = methods_of(cfg)
    held = lock.hold(cfg.out, {m: {k: v for k, v in results.settings(cfg, m).items() if k not in results.SEEDS}
                               for m in metrics + methods}, lock.RUN, lock.PER_METHOD, "run")
    try:
        return _run(cfg, make_env, metrics, methods, log)
    finally:
        lock.release(cfg.out, held)


def _run(cfg, make_env, metrics, methods, log):
    if cfg.resume:
        metrics, methods = missing(cfg, metrics), missing(cfg, methods)
    saved = []
    config = recorded_config(cfg)

    def record(method, k, returns, seconds, stats):
        path = result_path(cfg, method, k)
        results.write(path, results.record(cfg, method, k, cfg.task_list[k - 1:k + 1], returns,
                                           seconds, stats, config))
        saved.append(path)

    try:
        if metrics:
            with pool.Evaluator(make_env, cfg.workers, cfg.start_method, pool=cfg.pool) as evaluator:
                start = pretrained(cfg, evaluator, cfg.task_list[0], log)[:2]     # theta*_1, b*_1
                for metric in metrics:
                    stats = {}
                    label = lambda k, m=metric: f"{METRIC_NAMES[m]} change {k}/{cfg.changes}"  # noqa: E731
                    changes = nes.iwies(evaluator, cfg.task_list, metric, cfg, cfg.seed, start,
                                        lambda k: nes.reporting(progress(cfg, label(k), cfg.generations, log)),
                                        make_weight_fn=recording(cfg, stats))
                    clock = time.perf_counter()
                    for k, _, returns, _ in changes:
                        record(metric, k, returns, time.perf_counter() - clock, dict(stats))
                        clock = time.perf_counter()
        for name in methods:
            run_baseline(cfg, baselines.METHODS[name], make_env, record, log)
    finally:                    # the curves of what is on disk, even after Ctrl-C
        curves = on_disk(cfg, sum(methods_of(cfg), ()))
        if curves:
            png = os.path.join(cfg.out, results.curves_name(tag(cfg), curves_label(cfg.metric, cfg.baseline), cfg.seed))
            plot_curves(png, cfg, curves)
            saved.append(png)
    return {m: [float(np.mean(r)) for r in runs] for m, runs in curves.items()}, saved


def on_disk(cfg, methods):
    """{method: [returns of change 1, 2, ...]} of this configuration's results files on
    disk made with these settings: for each method its changes from the first up to the
    first one missing."""
    curves = {}
    for m in methods:
        for k in range(1, cfg.changes + 1):
            r = results.read(result_path(cfg, m, k))
            if r is None or results.differences(results.saved_settings(r), results.settings(cfg, m)):
                break
            curves.setdefault(m, []).append(np.array([np.nan if x is None else x for x in r["returns"]]))
    return curves


def methods_of(cfg):
    """(IW-IES metrics, baselines) that --metric, --compare and --baseline ask for."""
    return methods(cfg.metric, cfg.compare, cfg.baseline, is_protocol(cfg))


def result_path(cfg, method, k):
    return results.path(cfg.out, tag(cfg), method, k, cfg.seed)


def missing(cfg, methods):
    """The methods of `methods` with a results file still to write: missing, unreadable
    or not a valid results file (results.read sets it aside, naming the reason), or
    made by other settings.  A file of other settings
    stops the run (exit 2, naming the files and what differs), or with --on-stale
    recompute (the protocol's) is set aside as *.stale and recomputed."""
    todo, stale = [], []
    for m in methods:
        for k in range(1, cfg.changes + 1):
            path = result_path(cfg, m, k)
            r = results.read(path)
            diff = r and results.differences(results.saved_settings(r), results.settings(cfg, m))
            if diff and cfg.on_stale == "recompute":
                store.set_aside(path, f"was made with other settings ({'; '.join(diff)})", "stale")
            elif diff:
                stale.append(f"{path} ({'; '.join(diff)})")
            if (r is None or diff) and m not in todo:
                todo.append(m)
    if stale:
        fail(f"--resume: {len(stale)} results file(s) were made with other settings: "
             + ", ".join(stale) + "; use another --out, or --on-stale recompute")
    return tuple(todo)
