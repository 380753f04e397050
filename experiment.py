"""One experiment: the settings (`Config`), the environments, caching theta*, running
Algorithm 2 (nes.iwies) or a baseline, and saving one results file per change.

run.py is the command line on top of this; the protocol (protocol.py) runs many of
these.  Results: OUT/case{C}_{method}_change{k}_seed{s}.json and a PNG learning curve;
pre-trained policies: CACHE/*.npz, keyed by everything they depend on.
"""
import argparse
import dataclasses
import functools
import importlib.util
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

import baselines
import envs_nav
import nes
import pool
import store
import weights
from names import METHOD_NAMES, METRIC_NAMES, ROBOTS, case_name

# The authors' per-case settings (docs/paper-notes.md).  rho = 1 / tau of their scripts; decay_* is
# the fraction of the adaptation generations over which 1/rho falls to 0.
CASE_DEFAULTS = {
    "1": dict(pretrain_generations=200, pretrain_lr=1e-2, generations=200, lr=1e-3,
              rho_n=1 / 10, decay_n=1 / 3, rho_q=1 / 0.5, decay_q=1.0),
    "2": dict(pretrain_generations=500, pretrain_lr=5e-3, generations=1000, lr=5e-3,
              rho_n=1 / 100, decay_n=1 / 3, rho_q=1 / 0.05, decay_q=1.0),
    "3": dict(pretrain_generations=500, pretrain_lr=1e-3, generations=500, lr=1e-3,
              rho_n=1 / 10, decay_n=1 / 3, rho_q=1 / 0.5, decay_q=1.0),
    "swimmer": dict(pretrain_generations=500, pretrain_lr=1e-2, generations=200, lr=1e-3,
                    rho_n=1 / 5, decay_n=1 / 5, rho_q=1 / 0.5, decay_q=1.0),
    "hopper": dict(pretrain_generations=500, pretrain_lr=1e-2, generations=200, lr=1e-3,
                   rho_n=1 / 20, decay_n=1 / 4, rho_q=1 / 0.5, decay_q=1.0),
    "halfcheetah": dict(pretrain_generations=500, pretrain_lr=1e-2, generations=200, lr=1e-3,
                        rho_n=1 / 3, decay_n=1 / 4, rho_q=1 / 0.1, decay_q=1.0),
}


def per_case(help):
    return field(default=None, metadata={"help": help + " (default: per case, docs/paper-notes.md)"})


def arg(default, help, **kw):
    return field(default=default, metadata={"help": help, **kw})


@dataclass
class Config:
    """Every hyperparameter, declared once; the CLI and the saved configuration come from it."""
    case: str = arg("1", "navigation: 1 = goal moves, 2 = obstacle moves, 3 = puddles and "
                    "goal move; locomotion at a goal velocity: swimmer, hopper, halfcheetah",
                    choices=list(CASE_DEFAULTS))
    metric: Optional[str] = arg(None, "fs, ca, n, qu, mix, all five on one theta*, or none "
                                "(default: qu, or none when --baseline is given)",
                                choices=[*weights.METRICS, "all", "none"])
    compare: str = arg("ca", "with one --metric n, qu or mix and no --baseline, also run this "
                       "method on the same theta* and changes, for comparison (none: do not)",
                       choices=["ca", "fs", "none"])
    baseline: Optional[str] = arg(None, "also (or, without --metric, only) run a baseline of "
                                  "Tables II, III, VI, VII: robust, so-cma, hist, es-maml, or all",
                                  choices=[*baselines.BASELINES, "all"])
    universal_seed: Optional[int] = arg(None, "seed of the baselines' universal policy (default: "
                                        "--seed; the protocol gives seed s's to all its runs)")
    discrepancy: bool = arg(False, "Table III (Case I only): the original goal and the "
                            "baselines' training goals in the first quadrant, new goals in the third")
    seed: int = arg(0, "seed of the ES noise and of the initial theta")
    env_seed: Optional[int] = arg(None, "seed of the environment sequence (default: --seed)")
    changes: int = arg(1, "K environment changes M_1 -> ... -> M_{K+1}")
    pop: int = arg(16, "population m (even: m/2 antithetic pairs)")
    sigma: float = arg(0.05, "noise standard deviation sigma")
    horizon: int = arg(100, "episode length H")
    generations: Optional[int] = per_case("adaptation generations")
    lr: Optional[float] = per_case("adaptation learning rate alpha")
    pretrain_generations: Optional[int] = per_case("pre-training generations in M_1")
    pretrain_lr: Optional[float] = per_case("pre-training learning rate")
    fitness: str = arg("utility", "f in eq. (13): utility (rank utility, authors' code) or "
                       "return (raw returns, as printed)", choices=["utility", "return"])
    schedule: str = arg("authors", "temperature schedule: authors (1/rho falls linearly to 0)"
                        " or paper (rho += delta_rho)", choices=["authors", "paper"])
    mixing: str = arg("product", "IW-IES-Mix rule: product (authors: softmax(N/rho_n + Qu/rho_q))"
                      " or literal (eq. (18): softmax(N*Qu/rho_q))", choices=["product", "literal"])
    distance: str = arg("mean", "behaviour distance for novelty: mean (eq. (20) / (22), mean "
                        "distance per step) or l2 (eq. (14), L2 norm of the whole behaviour)",
                        choices=weights.DISTANCES)
    rho_n: Optional[float] = per_case("initial novelty temperature rho_N")
    rho_q: Optional[float] = per_case("initial quality temperature rho_Qu")
    decay_n: Optional[float] = per_case("authors' schedule: fraction of generations over which 1/rho_N falls to 0")
    decay_q: Optional[float] = per_case("authors' schedule: same for 1/rho_Qu")
    delta_rho_n: Optional[float] = arg(None, "paper's rule: increment of rho_N per generation "
                                       "(default: rho_N reaches 10 rho_N0 after the decay_n window)")
    delta_rho_q: Optional[float] = arg(None, "paper's rule: same for rho_Qu (default: rho_Qu reaches 10 rho_Qu0 after the decay_q window)")
    workers: int = arg(os.cpu_count() or 1, "worker processes (1 = in-process, no pool)")
    start_method: Optional[str] = arg(None, "multiprocessing start method (default: platform's)",
                                      choices=["fork", "spawn", "forkserver"])
    pool: str = arg("mp", "worker pool: mp (multiprocessing) or ray (Ray's Pool on a local Ray "
                    "or the cluster in RAY_ADDRESS; pip install -r requirements-ray.txt)",
                    choices=["mp", "ray"])
    out: str = arg("runs", "directory for the results files and plots")
    cache: Optional[str] = arg(None, "directory of cached pre-trained theta* (default: OUT/cache)")
    runs: Optional[int] = arg(None, "the paper's protocol: R environment changes (paper: 10); "
                              "run r uses --env-seed r")
    seeds: Optional[int] = arg(None, "the protocol: S seeds of the ES noise per run (paper: 3); "
                               "run r, seed s uses --seed r + 1000 s, so seed 0 of run r is `--seed r`")
    table: Optional[int] = arg(None, "run what is missing for the paper's Table N and print it "
                               "beside the paper's numbers (results in OUT/protocol)", choices=[2, 3, 4, 5, 6, 7])
    figure: Optional[int] = arg(None, "run what is missing for the paper's Fig. N and save it",
                                choices=[3, 4, 5, 7, 9, 10])
    quick: bool = arg(False, "a smoke run of the protocol: 2 runs x 1 seed, 6 generations, "
                      "m = 4 (results in OUT/quick)")
    resume: bool = arg(False, "skip every method whose results files all exist, are readable and "
                       "were made with these settings (the protocol always does)")
    on_stale: str = arg("stop", "with --resume, a results file made with other settings: stop "
                        "(exit 2, naming what differs) or recompute (set it aside as *.stale)",
                        choices=["stop", "recompute"])
    log_every: Optional[int] = arg(None, "print progress every N generations (default: 10 lines a run)")
    quiet: bool = arg(False, "print only the summary")


# ---------------------------------------------------------------- configuration
class _Parser(argparse.ArgumentParser):
    def error(self, message):            # one line and exit status 2, before any work
        fail(message)


def fail(message):
    print(f"run.py: error: {message}", file=sys.stderr)
    sys.exit(2)


def parse_config(argv=None, description=__doc__):
    parser = _Parser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in dataclasses.fields(Config):
        flag = "--" + f.name.replace("_", "-")
        kind = f.type.__args__[0] if hasattr(f.type, "__args__") else f.type
        help = f.metadata["help"]
        if "default" not in help:
            help += f" (default: {'off' if kind is bool else 'none' if f.default is None else f.default})"
        if kind is bool:
            parser.add_argument(flag, action="store_true", help=help)
        else:
            parser.add_argument(flag, type=kind, default=f.default, help=help,
                                choices=f.metadata.get("choices"))
    unset = object()            # argparse leaves a flag that is not given as it finds it
    args = vars(parser.parse_args(argv, argparse.Namespace(**{
        f.name: unset for f in dataclasses.fields(Config)})))
    given = {name for name, v in args.items() if v is not unset}
    cfg = Config(**{name: v for name, v in args.items() if v is not unset})
    cfg.given = given
    if cfg.metric is None:
        cfg.metric = "qu" if cfg.baseline is None else "none"
    for name, value in CASE_DEFAULTS[cfg.case].items():
        if getattr(cfg, name) is None:
            setattr(cfg, name, value)
    if not is_protocol(cfg):     # one population: theta and m/2 pairs, so no more workers
        cfg.workers = min(cfg.workers, cfg.pop // 2 + 1)
    elif cfg.pool == "mp":       # independent jobs: no more processes than cores
        cfg.workers = min(cfg.workers, os.cpu_count() or 1)
    validate(cfg)
    if cfg.delta_rho_n is None:
        cfg.delta_rho_n = 9 * cfg.rho_n / (cfg.decay_n * cfg.generations)
    if cfg.delta_rho_q is None:
        cfg.delta_rho_q = 9 * cfg.rho_q / (cfg.decay_q * cfg.generations)
    return cfg


def is_protocol(cfg):
    return bool(cfg.table or cfg.figure or cfg.runs or cfg.seeds)


# The protocol passes these on to every job; its own are PROTOCOL_OWN, and --runs/--seeds
# without --table/--figure also take the case and methods (ONE_CASE).  Others are an error.
PASS_ON = ("pop", "sigma", "horizon", "generations", "lr", "pretrain_generations", "pretrain_lr",
           "fitness", "schedule", "mixing", "distance", "rho_n", "rho_q", "decay_n", "decay_q",
           "delta_rho_n", "delta_rho_q", "start_method")
PROTOCOL_OWN = ("workers", "pool", "out", "cache", "runs", "seeds", "table", "figure", "quick", "quiet")
ONE_CASE = ("case", "metric", "baseline", "discrepancy")
SEED_LIMIT = 2 ** 63        # seeds are hashed as 64-bit ints (nes.hash_key): larger ones would wrap


def flag(name):
    return "--" + name.replace("_", "-")


def check_mode(cfg):
    """Every flag given must apply to the mode chosen (one run, or the protocol)."""
    if is_protocol(cfg):
        if cfg.table and cfg.figure:
            fail("--table and --figure: give one (each runs its own protocol)")
        if cfg.table == 5 and (cfg.runs or cfg.seeds):
            fail("--table 5 times one Case I run per method and worker count: no --runs/--seeds")
        allowed = PASS_ON + PROTOCOL_OWN + (() if cfg.table or cfg.figure else ONE_CASE)
        mode = f"--table {cfg.table}" if cfg.table else f"--figure {cfg.figure}" if cfg.figure else "--runs/--seeds"
    else:
        allowed = tuple(f.name for f in dataclasses.fields(Config) if f.name != "quick")
        mode = "a single run (no --table, --figure, --runs or --seeds)"
        needs = {"universal_seed": (cfg.baseline is not None, "--baseline"),
                 "compare": (cfg.metric in ("n", "qu", "mix") and cfg.baseline is None,
                             "one --metric n, qu or mix and no --baseline"),
                 "on_stale": (cfg.resume, "--resume")}
        for name, (ok, what) in needs.items():
            if name in cfg.given and not ok:
                fail(f"{flag(name)} applies only with {what}")
    for name in ("delta_rho_n", "delta_rho_q"):
        if name in cfg.given and cfg.schedule != "paper":
            fail(f"{flag(name)} applies only with --schedule paper")
    extra = sorted(cfg.given - set(allowed), key=[f.name for f in dataclasses.fields(Config)].index)
    if extra:
        fail(f"{', '.join(map(flag, extra))} does not apply to {mode}"
             + (" (it sets the case and methods itself)" if set(extra) & set(ONE_CASE) else ""))


def validate(cfg):
    def positive(name, integer=False):
        v = getattr(cfg, name)
        if not (math.isfinite(v) and v > 0):
            fail(f"--{name.replace('_', '-')} must be a positive {'integer' if integer else 'number'}, got {v}")
    for name in ("pop", "horizon", "generations", "pretrain_generations", "changes", "workers"):
        positive(name, integer=True)
    for name in ("sigma", "lr", "pretrain_lr", "rho_n", "rho_q"):
        positive(name)
    for name in ("seed", "env_seed", "universal_seed"):
        v = getattr(cfg, name)
        if v is not None and not 0 <= v < SEED_LIMIT:
            fail(f"{flag(name)} must be in 0 .. 2**63 - 1, got {v}")
    if cfg.pop % 2:
        fail(f"--pop must be even (antithetic pairs), got {cfg.pop}")
    for name in ("decay_n", "decay_q"):
        if not 0 < getattr(cfg, name) <= 1:
            fail(f"--{name.replace('_', '-')} must be in (0, 1], got {getattr(cfg, name)}")
    for name in ("delta_rho_n", "delta_rho_q"):
        v = getattr(cfg, name)
        if v is not None and not (math.isfinite(v) and v >= 0):
            fail(f"--{name.replace('_', '-')} must be a finite number >= 0, got {v}")
    if cfg.discrepancy and cfg.case != "1":
        fail(f"--discrepancy is the Case I study of Table III, not case {cfg.case}")
    if cfg.metric == "none" and cfg.baseline is None:
        fail("--metric none runs nothing without --baseline")
    for name in ("runs", "seeds"):
        if getattr(cfg, name) is not None and not 0 < getattr(cfg, name) < 1000:
            fail(f"--{name} must be in 1..999, got {getattr(cfg, name)}")
    if cfg.log_every is not None and cfg.log_every < 1:
        fail(f"--log-every must be a positive integer, got {cfg.log_every}")
    check_mode(cfg)
    if cfg.pool == "ray" and importlib.util.find_spec("ray") is None:
        fail("--pool ray needs Ray: pip install -r requirements-ray.txt")
    check_memory(cfg)
    root = protocol_root(cfg) if is_protocol(cfg) else cfg.out
    writable("--out", root)
    writable("--cache", cfg.cache or os.path.join(root, "cache"))


def protocol_root(cfg):
    """Where the protocol keeps its results: OUT/protocol, or OUT/quick for --quick."""
    return os.path.abspath(os.path.join(cfg.out, "quick" if cfg.quick else "protocol"))


def writable(name, path):
    """Create `path` if needed and check that a file can be written in it (exit 2 if not)."""
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path):
            pass
    except OSError as exc:
        fail(f"{name} {path}: cannot write there ({exc.strerror or exc})")


def memory_estimate(cfg):
    """Bytes one run holds at its peak, roughly: the noise table in each process, one
    generation's perturbations, parameters and behaviours, and the tasks and curves of
    every change (as floats in arrays and, read back, in lists)."""
    obs, act = (2, 2) if cfg.case not in ROBOTS else (20, 6)       # HalfCheetah's, the largest
    d = nes.num_params(obs + 2, act)                                # + SO-CMA's feature
    generation = cfg.pop * (d * 20 + cfg.horizon * 2 * 8 * 3)
    changes = (cfg.changes + 1) * 200 + cfg.changes * cfg.generations * 100 * len(METHOD_NAMES)
    return nes.NOISE_SIZE * 4 * cfg.workers + generation + changes


def check_memory(cfg):
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    need = memory_estimate(cfg)
    if need > total / 2:
        fail(f"--pop {cfg.pop}, --horizon {cfg.horizon}, --changes {cfg.changes}, --generations "
             f"{cfg.generations}, --workers {cfg.workers} need about {need / 2 ** 30:.0f} GB, more "
             f"than half of this machine's {total / 2 ** 30:.0f} GB")


# ---------------------------------------------------------------- files
write_json = store.write_json

COMMON = ("case", "discrepancy", "seed", "env_seed", "pop", "sigma", "horizon", "generations",
          "lr", "pretrain_lr")
IWIES = ("pretrain_generations", "fitness")
WEIGHTED = ("schedule", "mixing", "distance", "rho_n", "rho_q", "decay_n", "decay_q",
            "delta_rho_n", "delta_rho_q")


def settings(config, method):
    """The settings a results file of `method` depends on, from a configuration (a Config,
    or a results file's saved `config` dict): what a resume compares before reusing it."""
    get = config.get if isinstance(config, dict) else functools.partial(getattr, config)
    names = COMMON + (("universal_seed",) if method in baselines.BASELINES else
                      IWIES + (WEIGHTED if method in ("n", "qu", "mix") else ()))
    out = {name: get(name) for name in names}
    for name in ("env_seed", "universal_seed"):         # None means: --seed
        if name in out and out[name] is None:
            out[name] = get("seed")
    return out


def saved_settings(r):
    """A results file's settings: its own (format 2) or derived from its config (format 1)."""
    return r.get("settings") or settings(r.get("config", {}), r["metric"])


def cache_dir(cfg):
    return cfg.cache or os.path.join(cfg.out, "cache")


def pretrained(cfg, evaluator, task, log):
    """theta*_1 and b(pi_theta*_1) by plain NES in M_1, cached by everything they depend on."""
    key = dict(case=cfg.case, task=[float(x) for x in task], seed=cfg.seed, pop=cfg.pop,
               sigma=cfg.sigma, horizon=cfg.horizon, generations=cfg.pretrain_generations,
               lr=cfg.pretrain_lr, hidden=list(nes.HIDDEN), version=2)
    if cfg.fitness != "utility":
        key["fitness"] = cfg.fitness

    def compute():
        theta, b, returns = nes.pretrain(evaluator, task, cfg, cfg.seed,
                                         progress(cfg, "pre-train", cfg.pretrain_generations, log))
        return dict(theta=theta, behaviour=b, returns=np.array(returns))
    z = store.cached(cache_dir(cfg), f"pretrain-case{cfg.case}", key, compute, log, "pre-trained theta*")
    return z["theta"], z["behaviour"], z["returns"].tolist()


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
    tmp = f"{path}.tmp{os.getpid()}.png"
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)


def env_factory(case, horizon):
    """A picklable callable that builds the environment of `case` (workers call it too)."""
    if case in ROBOTS:
        import envs_mujoco          # only the robots need mujoco
        return functools.partial(envs_mujoco.make, case, horizon)
    return functools.partial(envs_nav.make, int(case), horizon)


def draw_tasks(cfg, env):
    """[task of M_1, ..., task of M_{K+1}] from --env-seed (default --seed)."""
    rng = np.random.default_rng([cfg.seed if cfg.env_seed is None else cfg.env_seed, 4])
    if cfg.discrepancy:
        return baselines.discrepancy_tasks(rng, cfg.changes)
    return [env.original_task(rng)] + [env.sample_task(rng) for _ in range(cfg.changes)]


def tag(cfg):
    """The case as the results files name it: '1', ..., or '1-disc' for Table III."""
    return cfg.case + ("-disc" if cfg.discrepancy else "")


def run_baseline(cfg, method, make_env, record, log):
    """A baseline of baselines.py: its universal policy, pre-trained over the distribution
    for --generations at --pretrain-lr (cached), is transferred to each new environment
    M_2, ..., M_{K+1} in turn (every change starts again from the universal policy), with
    --generations at --lr, the same noise keys as IW-IES's adaptation.  The universal
    policy depends on --universal-seed (default --seed) only, not on the environments."""
    useed = cfg.seed if cfg.universal_seed is None else cfg.universal_seed
    stream = (useed, 10 + baselines.BASELINES.index(method.name), 0)
    with pool.Evaluator(method.env_factory(make_env), cfg.workers, cfg.start_method,
                       policy=method.policy, pool=cfg.pool) as ev:
        def compute():
            theta = method.init_theta(ev.env, np.random.default_rng(list(stream)))
            sampler = baselines.train_sampler(cfg.case, ev.env, cfg.discrepancy)
            theta, returns = method.pretrain(ev, theta, baselines.task_stream(sampler, cfg.pop, stream),
                                             cfg, stream, progress(cfg, f"{method.label} pre-train",
                                                                   cfg.generations, log))
            return dict(theta=theta, returns=np.array(returns))
        key = dict(baseline=method.name, case=cfg.case, discrepancy=cfg.discrepancy, seed=useed,
                   pop=cfg.pop, sigma=cfg.sigma, horizon=cfg.horizon, generations=cfg.generations,
                   lr=cfg.pretrain_lr, version=1)
        theta_u = store.cached(cache_dir(cfg), f"universal-{method.name}-case{cfg.case}", key, compute,
                               log, f"{method.label}'s universal policy")["theta"]
        for k in range(1, cfg.changes + 1):
            start = time.perf_counter()
            label = f"{method.label} change {k}/{cfg.changes}"
            returns = method.transfer(ev, theta_u, cfg.tasks[k], cfg, (cfg.seed, 1, k),
                                      progress(cfg, label, cfg.generations, log))
            record(method.name, k, returns, time.perf_counter() - start, {})


def run(cfg, log=print):
    """The whole experiment for one configuration: every requested method whose results
    are not already on disk (with --resume), one results file per change as soon as it
    is adapted; then the learning curves of every requested method from disk (also when
    interrupted).  Returns ({method: [average return per change]}, saved paths)."""
    make_env = env_factory(cfg.case, cfg.horizon)
    cfg.tasks = draw_tasks(cfg, make_env())
    metrics, methods = methods_of(cfg)
    os.makedirs(cfg.out, exist_ok=True)
    if cfg.resume:
        metrics, methods = missing(cfg, metrics), missing(cfg, methods)
    saved = []
    config = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(Config)}

    def record(method, k, returns, seconds, stats):
        path = result_path(cfg, method, k)
        store.write_json(path, dict(
            format=store.FORMAT, case=cfg.case, metric=method, seed=cfg.seed, change=k,
            discrepancy=cfg.discrepancy, settings=settings(cfg, method), config=config,
            tasks=[cfg.tasks[k - 1].tolist(), cfg.tasks[k].tolist()], returns=list(returns),
            average_return=float(np.mean(returns)), final_return=returns[-1],
            seconds=seconds, population=stats))
        saved.append(path)

    try:
        if metrics:
            with pool.Evaluator(make_env, cfg.workers, cfg.start_method, pool=cfg.pool) as evaluator:
                start = pretrained(cfg, evaluator, cfg.tasks[0], log)[:2]     # theta*_1, b*_1
                for metric in metrics:
                    stats = {}
                    label = lambda k, m=metric: f"{METRIC_NAMES[m]} change {k}/{cfg.changes}"  # noqa: E731
                    changes = nes.iwies(evaluator, cfg.tasks, metric, cfg, cfg.seed, start,
                                        lambda k: progress(cfg, label(k), cfg.generations, log),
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
            label = "+".join([cfg.metric] * (cfg.metric != "none") + [f"baseline-{cfg.baseline}"] * bool(cfg.baseline))
            png = os.path.join(cfg.out, f"case{tag(cfg)}_{label}_seed{cfg.seed}.png")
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
            r = store.read_result(result_path(cfg, m, k))
            if r is None or store.differences(saved_settings(r), settings(cfg, m)):
                break
            curves.setdefault(m, []).append(np.array([np.nan if x is None else x for x in r["returns"]]))
    return curves


def methods_of(cfg):
    """(IW-IES metrics, baselines) that --metric, --compare and --baseline ask for."""
    metrics = {"all": weights.METRICS, "none": ()}.get(cfg.metric, (cfg.metric,))
    if (cfg.compare != "none" and cfg.metric in ("n", "qu", "mix") and cfg.baseline is None
            and not is_protocol(cfg)):
        metrics = (cfg.compare, cfg.metric)
    return metrics, {"all": baselines.BASELINES, None: ()}.get(cfg.baseline, (cfg.baseline,))


def result_path(cfg, method, k):
    return os.path.join(cfg.out, f"case{tag(cfg)}_{method}_change{k}_seed{cfg.seed}.json")


def missing(cfg, methods):
    """The methods of `methods` with a results file still to write: missing, unreadable
    (set aside by store.read_result) or made by other settings.  A file of other settings
    stops the run (exit 2, naming the files and what differs), or with --on-stale
    recompute (the protocol's) is set aside as *.stale and recomputed."""
    todo, stale = [], []
    for m in methods:
        for k in range(1, cfg.changes + 1):
            path = result_path(cfg, m, k)
            r = store.read_result(path)
            diff = r and store.differences(saved_settings(r), settings(cfg, m))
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
