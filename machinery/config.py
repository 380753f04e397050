"""The settings of a run: every hyperparameter once (`Config`), the authors' defaults per
case, the command line built from them, and the checks that stop bad input before any
work (one line, exit 2).
"""
import argparse
import dataclasses
import importlib.util
import math
import os
import re
import sys
from dataclasses import dataclass, field
from typing import Optional

import weights
from names import BASELINES, CASE_DEFAULTS, METRICS, ROBOTS, velocity_range, velocity_text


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
                                choices=[*METRICS, "all", "none"])
    compare: str = arg("ca", "with one --metric n, qu or mix and no --baseline, also run this "
                       "method on the same theta* and changes, for comparison (none: do not)",
                       choices=["ca", "fs", "none"])
    baseline: Optional[str] = arg(None, "also (or, without --metric, only) run a baseline of "
                                  "Tables II, III, VI, VII: robust, so-cma, hist, es-maml, or all",
                                  choices=[*BASELINES, "all"])
    universal_seed: Optional[int] = arg(None, "seed of the baselines' universal policy (default: "
                                        "--seed; the protocol gives seed s's to all its runs)")
    universal_generations: Optional[int] = arg(None, "with --baseline: generations the universal policy "
                                               "pre-trains (default: --generations, as the authors' scripts)")
    train_velocities: Optional[str] = arg(None, "robots, with --baseline: the goal velocities LO,HI "
                                          "the universal policy pre-trains over, U(LO, HI), or authors "
                                          "(the range the authors' env file gives each baseline: Hopper's "
                                          "SO-CMA 0.5,1.0, HalfCheetah's Hist 0.45,0.55 and SO-CMA 0.5,2.0, "
                                          "the others 0.3,0.7; Swimmer's all 0,0.5) (default, every baseline: "
                                          "0,0.5 Swimmer, 0.5,1.0 Hopper, 0.3,0.7 HalfCheetah)")
    episode_start: str = arg("varied", "robots: where the fine-tuning episodes start: varied (a new "
                             "initial-state noise each generation, shared by its population) or fixed "
                             "(one start state per run, drawn once, as the authors' forked rollouts; "
                             "pre-training stays varied)", choices=["varied", "fixed"])
    tasks: str = arg("drawn", "navigation: the new environments: drawn (M_1 and each change from "
                     "--env-seed) or authors (run r's change k is row r + k - 1 (mod 10) of the "
                     "authors' tasks.npy, M_1 theirs: data/authors-tasks)", choices=["drawn", "authors"])
    torso: str = arg("xipos", "HalfCheetah: the torso position its observation ends with: xipos (the "
                     "torso's centre of mass, as the paper's text) or xpos (its frame origin, as the "
                     "authors' get_body_com)", choices=["xipos", "xpos"])
    puddle_rule: str = arg("segment", "Case III: segment (a move is refused when its segment touches a "
                           "puddle) or point (the authors': only when the new point lies in one)",
                           choices=["segment", "point"])
    discrepancy: bool = arg(False, "Table III (Case I only): the original goal and the "
                            "baselines' training goals in the first quadrant, new goals in the third")
    seed: int = arg(0, "seed of the ES noise and of the initial theta")
    goal_velocities: Optional[str] = field(default=None, metadata={
        "help": "robots: how v_g is chosen: paper (the ten runs the paper's Table VII averages, "
                "run r takes the r-th (mod 10) v_g its authors' aggregation kept: 0.38-0.42 "
                "(Swimmer), 0.80-0.90 (Hopper), 1.4-2.0 (HalfCheetah); M_1 as authors), authors "
                "(as the authors' task files: M_1 at 0.2 / 0.5 / 0.5, new v_g in 0.38-0.42, "
                "0.10-0.20 or 0.80-0.90, 0.1-0.5 or 0.8-2.0) or uniform (M_1 and each new v_g "
                "uniform over the robot's range) (default: paper for the robots; the navigation "
                "cases record uniform)",
        "choices": ["uniform", "authors", "paper"]})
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
    novelty_ref: str = arg("old", "-N and -Mix: whose behaviour eq. (14) measures novelty against: old "
                           "(theta*'s in the environment it learned in, the paper's) or new (theta*'s in "
                           "the new environment: the remedy that lets Case II escape, docs/case2.md)",
                           choices=["old", "new"])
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


DEFAULTS = {f.name: f.default for f in dataclasses.fields(Config)}


# ---------------------------------------------------------------- configuration
PROGRAM = "run.py"          # who fail() speaks for; another command names itself (set_program)


def set_program(name):
    """Make fail()'s lines (and Parser's) start with `name` instead of run.py's; returns the
    name it replaces."""
    global PROGRAM
    old, PROGRAM = PROGRAM, name
    return old


# What argparse takes for a value, not a flag, after a flag that wants one: a negative
# number, -inf and -nan too (argparse's own test knows only -1 and -.5, so `--lr -inf` was
# "expected one argument" instead of reaching the check that names it).
NUMBER = re.compile(r"^-((\d+\.?\d*|\.\d+)(e[-+]?\d+)?|inf|infinity|nan)$", re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, PROGRAM: error: ..., and exit status 2;
    a negative number (-1e-3, -inf) is a value (NUMBER)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NUMBER

    def error(self, message):            # one line and exit status 2, before any work
        fail(message)


def fail(message):
    try:
        print(f"{PROGRAM}: error: {message}", file=sys.stderr)
    except OSError:
        pass
    sys.exit(2)


def parser(description=__doc__):
    """The command line, derived from Config: one flag per field, its help and choices."""
    out = Parser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in dataclasses.fields(Config):
        kind = f.type.__args__[0] if hasattr(f.type, "__args__") else f.type
        help = f.metadata["help"]
        if "default" not in help:
            help += f" (default: {'off' if kind is bool else 'none' if f.default is None else f.default})"
        if kind is bool:
            out.add_argument(flag(f.name), action="store_true", help=help)
        else:
            out.add_argument(flag(f.name), type=kind, default=f.default, help=help,
                             choices=f.metadata.get("choices"))
    return out


def fields_of(argv=None, description=__doc__):
    """{field: value} of the flags a command line gives (bad flags: one line, exit 2)."""
    unset = object()            # argparse leaves a flag that is not given as it finds it
    args = vars(parser(description).parse_args(argv, argparse.Namespace(**{
        f.name: unset for f in dataclasses.fields(Config)})))
    return {name: v for name, v in args.items() if v is not unset}


def parse_config(argv=None, description=__doc__):
    """The Config of a command line (make's checks included; no file or folder is touched)."""
    return make(**fields_of(argv, description))


def make(**given):
    """A Config from the fields given (as a command line gives them: the rest keep their
    defaults, the per-case ones from names.CASE_DEFAULTS), checked (one line, exit 2, on
    anything wrong) and completed (the workers a run can use, the paper's delta rho).
    cfg.given is the set of fields given.  Touches no disk: preflight.check does that."""
    cfg = Config(**given)
    cfg.given = set(given)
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
    if cfg.train_velocities not in (None, "authors"):      # one spelling per range: 0,1 is 0.0,1.0
        cfg.train_velocities = train_text(cfg.train_velocities)
    if cfg.delta_rho_n is None:
        cfg.delta_rho_n = 9 * cfg.rho_n / (cfg.decay_n * cfg.generations)
    if cfg.delta_rho_q is None:
        cfg.delta_rho_q = 9 * cfg.rho_q / (cfg.decay_q * cfg.generations)
    return cfg


def is_protocol(cfg):
    return bool(cfg.table or cfg.figure or cfg.runs or cfg.seeds)


# Flags that apply to some cases only: (name, cases, what the message calls them).
APPLIES = (("goal_velocities", ROBOTS, "the robots"),
           ("episode_start", ROBOTS, "the robots (a navigation episode always starts at one place)"),
           ("tasks", ("1", "2", "3"), "the navigation cases"),
           ("puddle_rule", ("3",), "Case III (the puddles)"),
           ("torso", ("halfcheetah",), "HalfCheetah"))
SEED_LIMIT = 2 ** 63        # seeds are hashed as 64-bit ints (nes.hash_key): larger ones would wrap


def shown(path):
    """`path` for a message: a very long one shortened, with its length."""
    return path if len(path) <= 100 else f"{path[:40]}...{path[-40:]} ({len(path)} characters)"


def flag(name):
    return "--" + name.replace("_", "-")


def check_mode(cfg):
    """Every flag given must apply to the mode chosen: one run's rules here, the protocol's
    in reproduce/protocol.py (check), which run.py calls for a protocol."""
    if not is_protocol(cfg):
        needs = {"universal_seed": (cfg.baseline is not None, "--baseline"),
                 "train_velocities": (cfg.baseline is not None and cfg.case in ROBOTS, "a robot and --baseline"),
                 "universal_generations": (cfg.baseline is not None, "--baseline"),
                 "compare": (cfg.metric in ("n", "qu", "mix") and cfg.baseline is None,
                             "one --metric n, qu or mix and no --baseline"),
                 "on_stale": (cfg.resume, "--resume")}
        for name, (ok, what) in needs.items():
            if name in cfg.given and not ok:
                fail(f"{flag(name)} applies only with {what}")
    one_case = not (cfg.table or cfg.figure)
    for name, cases, what in APPLIES:
        if name in cfg.given and one_case and cfg.case not in cases:
            fail(f"{flag(name)} applies only to {what}, not case {cfg.case}")
    if "tasks" in cfg.given and cfg.discrepancy:
        fail("--tasks applies to the new environments of Tables IV and VI, not --discrepancy's (Table III)")
    if ("novelty_ref" in cfg.given and not (cfg.table or cfg.figure)
            and cfg.metric not in ("n", "mix", "all")):
        fail(f"--novelty-ref applies only to -N and -Mix (--metric n, mix or all), not --metric {cfg.metric}")
    for name in ("delta_rho_n", "delta_rho_q"):
        if name in cfg.given and cfg.schedule != "paper":
            fail(f"{flag(name)} applies only with --schedule paper")
    if "quick" in cfg.given and not is_protocol(cfg):
        fail("--quick does not apply to a single run (no --table, --figure, --runs or --seeds)")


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
    if cfg.universal_generations is not None and cfg.universal_generations < 1:
        fail(f"--universal-generations must be a positive integer, got {cfg.universal_generations}")
    if cfg.train_velocities is not None:
        train_range(cfg.train_velocities)               # fails on anything but LO,HI, 0 <= LO < HI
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


def train_range(text):
    """--train-velocities LO,HI as ((LO,), (HI,)), the box baselines.train_sampler draws from
    ('authors': the name of the authors' per-baseline set, baselines.AUTHORS_TRAIN)."""
    if text == "authors":
        return text
    try:
        lo, hi = velocity_range(text)
    except ValueError:
        fail(f"--train-velocities must be LO,HI (two numbers) or authors, got {text!r}")
    if not (math.isfinite(hi) and 0 <= lo < hi):
        fail(f"--train-velocities must have 0 <= LO < HI, got {text!r}")
    return (lo,), (hi,)


def train_text(text):
    """A range LO,HI as results files record it ('0,1' -> '0.0,1.0'); 'authors' as it is."""
    if text == "authors":
        return text
    train_range(text)                                   # fails on anything but LO,HI, 0 <= LO < HI
    return velocity_text(text)


def methods(metric, compare, baseline, protocol=False):
    """(IW-IES metrics, baselines) that --metric, --compare and --baseline ask for, in the
    order a run runs them (a single run's --compare first; the protocol compares nothing)."""
    metrics = {"all": METRICS, "none": ()}.get(metric, (metric,))
    if compare != "none" and metric in ("n", "qu", "mix") and baseline is None and not protocol:
        metrics = (compare, metric)
    return metrics, {"all": BASELINES, None: ()}.get(baseline, (baseline,))


def curves_label(metric, baseline):
    """The learning curves' label in their PNG's name: 'qu', 'all+baseline-robust', ..."""
    return "+".join([metric] * (metric != "none") + [f"baseline-{baseline}"] * bool(baseline))


def protocol_root(cfg):
    """Where the protocol keeps its results: OUT/protocol, or OUT/quick for --quick."""
    return os.path.abspath(os.path.join(cfg.out, "quick" if cfg.quick else "protocol"))
