"""What a result is: the one home of the results file.

A results file is one method's adaptation to one environment change of one run:
OUT/case{C}_{method}_change{k}_seed{s}.json (`name`; C is the case, or 1-disc for Table
III).  This module says everything about it that other modules ask:

- its name (`name`, `path`, `NAME`, `PATTERN`) and its identity, the run it belongs to
  (`tag`, `run_of`, `seed_index`, `identity`, `run_key`);
- its schema (`check`) and format (FORMAT 3: with a `digest` of its numbers and settings,
  checked on read, so an edited file is named like a corrupt one; 2: `settings` without a
  digest; 1: settings derived from `config`); old formats stay readable;
- the settings a file depends on (`settings`, `saved_settings`), which of them define the
  environments (ENVIRONMENT), and what may be compared with what (`differences`,
  `comparable`);
- reading (`read`: regular files only; a FIFO, a directory or a dangling link named like a
  result is named and skipped, a file that fails `check` set aside or skipped) and writing
  (`write`: atomic; a file of other settings already there is set aside as *.stale, never
  silently replaced).
"""
import functools
import hashlib
import json
import math
import os
import re
import stat

import numpy as np

from machinery import store
from machinery.config import DEFAULTS as CONFIG_DEFAULTS
from names import BASELINES, CASE_DEFAULTS, METHOD_NAMES, ROBOTS, TRAIN_VELOCITIES_BEFORE, velocity_text

FORMAT = 3
NAME = "case{tag}_{method}_change{change}_seed{seed}.json"
PATTERN = "case*_change*_seed*.json"
NAME_RE = re.compile(r"case(?P<case>.+?)_(?P<metric>[a-z-]+)_change(?P<change>\d+)_seed(?P<seed>\d+)\.json")


def name(tag, method, change, seed):
    """The file name of a result: NAME's fields filled in."""
    return NAME.format(tag=tag, method=method, change=change, seed=seed)


def path(out, tag, method, change, seed):
    return os.path.join(out, name(tag, method, change, seed))


def curves_name(tag, label, seed):
    """The PNG of a run's learning curves, beside its results files (config.curves_label)."""
    return f"case{tag}_{label}_seed{seed}.png"


# ---------------------------------------------------------------- the settings of a file
COMMON = ("case", "discrepancy", "seed", "env_seed", "pop", "sigma", "horizon", "generations",
          "lr", "pretrain_lr", "goal_velocities")
DEFAULTS = dict(CONFIG_DEFAULTS, goal_velocities="uniform")   # for settings added later; v_g: what every run drew before the flag
IWIES = ("pretrain_generations", "fitness")
WEIGHTED = ("schedule", "mixing", "distance", "rho_n", "rho_q", "decay_n", "decay_q",
            "delta_rho_n", "delta_rho_q")
NOVELTY = ("novelty_ref",)         # -N and -Mix only; added after format 2: a file without it had "old"
LATER_BASELINE = ("train_velocities", "universal_generations")   # the baselines'; a file without them had the defaults
# Added later, for the cases they apply to: a file without them had the defaults.
LATER_CASE = {"episode_start": ROBOTS, "tasks": ("1", "2", "3"), "puddle_rule": ("3",), "torso": ("halfcheetah",)}
SEEDS = ("seed", "env_seed", "universal_seed")      # differ from file to file of one set
# The settings that define the environments a run adapts in (its env seed aside): files
# that differ in one of these are results of other problems, never compared.
ENVIRONMENT = ("case", "discrepancy", "horizon", "goal_velocities", "tasks", "puddle_rule", "episode_start", "torso")


def settings(cfg, method):
    """The settings a results file of `method` depends on, from a configuration (a Config,
    or a results file's saved `config` dict): what a resume compares before reusing it."""
    get = ((lambda key: cfg.get(key, DEFAULTS[key])) if isinstance(cfg, dict)
           else functools.partial(getattr, cfg))
    names = COMMON + (("universal_seed", *LATER_BASELINE) if method in BASELINES else
                      IWIES + (WEIGHTED if method in ("n", "qu", "mix") else ())
                      + (NOVELTY if method in ("n", "mix") else ()))
    names += tuple(key for key, cases in LATER_CASE.items() if get("case") in cases)
    out = {key: get(key) for key in names}
    for key in ("env_seed", "universal_seed"):          # None means: --seed
        if key in out and out[key] is None:
            out[key] = get("seed")
    return with_train_range(out)


def with_train_range(settings):
    """settings with a robot baseline's train_velocities as a range is recorded now: none
    (a file from before the setting) is the range of then, names.TRAIN_VELOCITIES_BEFORE."""
    if "train_velocities" in settings and settings.get("case") in ROBOTS:
        value = settings["train_velocities"]
        if value is None:
            settings["train_velocities"] = TRAIN_VELOCITIES_BEFORE[settings["case"]]
        elif isinstance(value, str) and value != "authors":
            try:                                        # what does not parse stays as it is: unequal
                settings["train_velocities"] = velocity_text(value)
            except ValueError:
                pass
    return settings


def saved_settings(r):
    """A results file's settings: its own (format 2, 3) or derived from its config (format 1)."""
    if not r.get("settings"):
        return settings(r.get("config", {}), r["metric"])
    added = NOVELTY if r["metric"] in ("n", "mix") else LATER_BASELINE if r["metric"] in BASELINES else ()
    added += tuple(key for key, cases in LATER_CASE.items() if r["settings"].get("case") in cases)
    return with_train_range({**{k: DEFAULTS[k] for k in added}, **r["settings"]})


def differences(saved, current, ignore=()):
    """['name: saved -> current', ...] for each setting of `current` (but `ignore`) where they differ."""
    return [f"{k}: {saved.get(k)} -> {v}" for k, v in current.items()
            if saved.get(k) != v and k not in ignore]


def comparable(a, b, only=None, ignore=SEEDS):
    """['name: a vs b', ...] for every setting both results files (or settings dicts) a
    and b have and differ in, seeds aside (`ignore`; a method's own settings, which the
    other has not, are not compared); only: just these names (e.g. ENVIRONMENT).  Empty:
    they may be compared."""
    sa, sb = (saved_settings(x) if "metric" in x else x for x in (a, b))
    keys = sorted((set(sa) & set(sb)) - set(ignore))
    return [f"{k}: {sa[k]} vs {sb[k]}" for k in keys if (only is None or k in only) and sa[k] != sb[k]]


# ---------------------------------------------------------------- identity
def tag(r):
    """A results file's table column: its case, or '1-disc' for the discrepancy study."""
    return r["case"] + ("-disc" if r.get("discrepancy") else "")


def run_of(r):
    """The environment change a results file belongs to: its --env-seed (default --seed)."""
    for where in (r.get("settings") or {}, r.get("config") or {}):
        if where.get("env_seed") is not None:
            return where["env_seed"]
    return r["seed"]


def seed_index(r):
    """The protocol's seed number s of a results file (run r's seed s is r + 1000 s), or
    None for a seed that is not of that form."""
    s, run = divmod(r["seed"] - run_of(r), 1000)
    return s if run == 0 and s >= 0 else None


def identity(r):
    """What a results file is a result of: (case tag, method, change, seed, run)."""
    return tag(r), r["metric"], r.get("change", 1), r["seed"], run_of(r)


def run_key(r):
    """Which run of a set a file belongs to, whatever its method: identity without the
    method (the files of two methods with one run_key are a pair)."""
    return tag(r), r.get("change", 1), r["seed"], run_of(r)


# ---------------------------------------------------------------- the record
SIGNED = ("case", "metric", "seed", "change", "discrepancy", "settings", "tasks", "returns")


def digest(r):
    """The digest a format-3 file carries: of its identity, settings, tasks and returns
    as JSON holds them (so the same numbers give the same digest on any machine)."""
    signed = json.dumps(store.finite({k: r.get(k) for k in SIGNED}), sort_keys=True, allow_nan=False)
    return hashlib.sha256(signed.encode()).hexdigest()[:16]


def record(cfg, method, change, tasks, returns, seconds, population, config):
    """The results file of `method`'s adaptation to change `change` of configuration cfg:
    tasks (M_k's, M_{k+1}'s), returns per generation, seconds, population statistics and
    the recorded configuration; strict JSON (a non-finite number as null), with its digest."""
    r = store.finite(dict(
        format=FORMAT, case=cfg.case, metric=method, seed=cfg.seed, change=change,
        discrepancy=cfg.discrepancy, settings=settings(cfg, method), config=config,
        tasks=[np.asarray(t, dtype=float).tolist() for t in tasks], returns=list(returns),
        average_return=float(np.mean(returns)), final_return=returns[-1], seconds=seconds,
        population=population))
    r["digest"] = digest(r)
    return r


def _number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _numbers_or_null(xs):
    """True when every x of the list xs is a finite number or null (a bool is no number):
    [_number(x) for x in xs], at C speed (a results set holds ~1.6 million returns)."""
    kinds = set(map(type, xs))
    if not kinds <= {float, int, type(None)}:
        return False
    return all(map(math.isfinite, [x for x in xs if x is not None] if type(None) in kinds else xs))


def _count(x):
    return isinstance(x, int) and not isinstance(x, bool) and x >= 0


def _same(a, b):
    """Equal up to rounding (two numbers), or both None."""
    if a is None or b is None:
        return a is None and b is None
    return _number(a) and math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def _shown(x, width=40):
    text = repr(x)
    return text if len(text) <= width else text[:width] + "..."


def check(r, file=None):
    """None when `r` (a results file as parsed) is what `record` makes, else why not (a
    phrase).  What it checks: `metric` is a method of names.METHOD_NAMES, `case` a case,
    `seed` and `change` integers (>= 0, >= 1); `settings` (format 2, 3) or `config`
    (format 1) is an object whose `generations` is the length of `returns`, a list of
    numbers or null (a diverged generation); `average_return` is their mean (null when a
    return is), `final_return` the last; the settings' case, seed and discrepancy are the
    file's; format 3: `digest` is the digest of its numbers.  file: its path; when it is
    named as results are, the case, method, change and seed in the name must be the file's."""
    if not isinstance(r, dict):
        return f"it holds a JSON {type(r).__name__}, not an object"
    for key in ("case", "metric", "seed", "change", "returns", "average_return"):
        if key not in r:
            return f"it has no {key!r}"
    if not isinstance(r["metric"], str) or r["metric"] not in METHOD_NAMES:
        return f"metric {_shown(r['metric'])} is none of {', '.join(METHOD_NAMES)}"
    if not isinstance(r["case"], str) or r["case"] not in CASE_DEFAULTS:
        return f"case {_shown(r['case'])} is none of {', '.join(CASE_DEFAULTS)}"
    if not _count(r["seed"]):
        return f"seed {_shown(r['seed'])} is not an integer >= 0"
    if not (_count(r["change"]) and r["change"] >= 1):
        return f"change {_shown(r['change'])} is not an integer >= 1"
    if not isinstance(r.get("discrepancy", False), bool):
        return f"discrepancy {_shown(r['discrepancy'])} is not true or false"
    fmt = r.get("format", 1)
    if not (_count(fmt) and 1 <= fmt <= FORMAT):
        return f"format {_shown(fmt)} is not one this code reads (1 to {FORMAT})"
    for key in ("settings", "config", "population"):
        if r.get(key) is not None and not isinstance(r[key], dict):
            return f"its {key} {_shown(r[key])} is not an object"
    if fmt >= 2 and not r.get("settings"):
        return f"it is format {fmt} but has no settings"
    source = "settings" if r.get("settings") else "config"
    given = r.get(source) or {}
    generations = given.get("generations")
    if not (_count(generations) and generations >= 1):
        return f"its {source} give no number of generations ({_shown(generations)})"
    for key in ("case", "seed", "discrepancy"):
        if key in given and key in r and given[key] != r[key]:
            return f"its {source} say {key} {_shown(given[key])}, the file {_shown(r[key])}"
    returns = r["returns"]
    if not isinstance(returns, list) or not _numbers_or_null(returns):
        return f"returns {_shown(returns)} is not a list of numbers (null for a diverged one)"
    if len(returns) != generations:
        return f"it has {len(returns)} returns, its {source} {generations} generations"
    diverged = None in returns
    mean = None if diverged else math.fsum(returns) / len(returns)
    if not _same(r["average_return"], mean):
        return (f"average_return {_shown(r['average_return'])} is not the mean of its returns "
                f"({'null: one diverged' if diverged else repr(mean)})")
    if "final_return" in r and not _same(r["final_return"], returns[-1]):
        return f"final_return {_shown(r['final_return'])} is not its last return ({returns[-1]!r})"
    if r.get("seconds") is not None and not (_number(r["seconds"]) and r["seconds"] >= 0):
        return f"seconds {_shown(r['seconds'])} is not a number >= 0"
    if fmt >= 3 and r.get("digest") != digest(r):
        return "its digest is not that of its numbers and settings (an edited or damaged file)"
    named = NAME_RE.fullmatch(os.path.basename(file)) if file else None
    if named:
        own = dict(case=tag(r), metric=r["metric"], change=str(r["change"]), seed=str(r["seed"]))
        for key, value in own.items():
            if named[key] != value:
                return f"its name says {key} {named[key]}, its contents {value}"
    return None


# ---------------------------------------------------------------- reading and writing
def _strict(constant):
    raise ValueError(f"{constant} is not strict JSON")


def not_regular(file):
    """Why `file` is no regular file (a FIFO, a directory, a dangling link, ...), or None."""
    try:
        mode = os.stat(file).st_mode
    except FileNotFoundError:
        return "is a symbolic link to nothing" if os.path.islink(file) else None
    except OSError as exc:
        return f"cannot be looked at ({exc.strerror or exc})"
    if stat.S_ISREG(mode):
        return None
    kinds = {stat.S_ISDIR: "a directory", stat.S_ISFIFO: "a FIFO", stat.S_ISSOCK: "a socket",
             stat.S_ISCHR: "a device", stat.S_ISBLK: "a device"}
    return "is " + next((what for test, what in kinds.items() if test(mode)), "not a regular file")


def read(file, repair=True):
    """A results file as a dict, or None if it is missing, no regular file (named in a
    warning, left alone), cannot be read or fails `check`: then it is set aside as
    FILE.unreadable when `repair` (the run will recompute it), else only named with the
    reason in a one-line warning."""
    odd = not_regular(file)
    if odd:
        store.warn(f"{file} {odd}, not a results file; skipped")
        return None
    if not os.path.exists(file):
        return None
    try:
        with open(file) as fh:
            r = json.load(fh, parse_constant=_strict)
    except (OSError, ValueError, RecursionError) as exc:   # JSONDecodeError, UnicodeDecodeError too
        why = f"cannot be read ({type(exc).__name__}: {exc})"
    else:
        reason = check(r, file)
        if reason is None:
            return r
        why = f"is not a valid results file ({reason})"
    if repair:
        try:
            store.set_aside(file, why)
        except OSError as exc:
            store.warn(f"{file} {why}; it could not be set aside ({exc.strerror or exc}) and is skipped")
    else:
        store.warn(f"{file} {why}; skipped")
    return None


def write(file, r):
    """Write results file r atomically.  A file of other settings already there is set
    aside as FILE.stale (named in a warning), never silently replaced."""
    if os.path.lexists(file) and not not_regular(file):
        try:
            with open(file) as fh:
                old = json.load(fh, parse_constant=_strict)
        except (OSError, ValueError, RecursionError):
            old = None
        if check(old, file) is None:
            diff = differences(saved_settings(old), r["settings"])
            if diff:
                store.set_aside(file, f"was made with other settings ({'; '.join(diff)})", "stale")
    store.write_json(file, r)
