"""Results and caches on disk, so that none is stale, corrupt or lost.

- Every file is written atomically (a temporary file in the same directory, then a
  rename): a run killed mid-write leaves the old file or none, never half of one.  A
  write that fails (a full disk, `ulimit -f`) removes its temporary file and raises
  WriteError, "cannot write PATH: REASON".
- Results are strict JSON: a non-finite number (a diverged return) is written as null.
- Every results file carries FORMAT and `settings`, the configuration its numbers depend
  on (experiment.settings); a resume compares them with its own before reusing a file.
- One reader, read_result: a file that cannot be read or does not hold what
  experiment.run writes (check_result: the names, the types, as many returns as its
  generations, average_return their mean) is set aside (renamed `*.unreadable`, never
  deleted), named with the reason in one warning line, and treated as missing, so it is
  recomputed.
"""
import hashlib
import json
import math
import os
import re
import sys

import numpy as np

from machinery.config import CASE_DEFAULTS
from names import METHOD_NAMES

FORMAT = 2      # results files: 2 = with `format` and `settings` (1: derived from `config`)


def warn(message):
    try:
        print(f"warning: {message}", file=sys.stderr, flush=True)
    except OSError:                 # stderr itself unwritable: the warning is lost, not the run
        pass


def finite(x):
    """Numbers with every non-finite float replaced by None, through dicts and lists."""
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


# ---------------------------------------------------------------- writing
class WriteError(OSError):
    """A file that could not be written (its temporary file already removed)."""

    def __str__(self):
        return f"cannot write {self.filename}: {self.strerror}"


def atomic(path, write, suffix=""):
    """write(tmp) to a temporary file beside `path` (its name ends with `suffix`), then
    rename it to `path`.  On any failure, an interrupt included, the temporary file is
    removed; an OSError is raised again as WriteError naming `path`."""
    tmp = f"{path}.tmp{os.getpid()}{suffix}"
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.remove(tmp)
        except OSError:                         # never created, or already gone
            pass
        if isinstance(exc, OSError) and not isinstance(exc, WriteError):
            raise WriteError(exc.errno, exc.strerror or str(exc), path) from exc
        raise


def write_text(path, text):
    """A text file, atomically."""
    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)
    atomic(path, write)


def write_json(path, obj, compact=False):
    """Strict JSON (non-finite numbers as null), atomically; compact: on one line."""
    write_text(path, json.dumps(finite(obj), allow_nan=False,
                                **(dict(separators=(",", ":")) if compact else dict(indent=1))))


def save_figure(fig, path, dpi=100, **kwargs):
    """fig.savefig(path), atomically (the temporary file keeps path's extension, which
    tells matplotlib the format); the caller closes the figure."""
    atomic(path, lambda tmp: fig.savefig(tmp, dpi=dpi, **kwargs), suffix=os.path.splitext(path)[1])


def set_aside(path, why, suffix="unreadable"):
    """Rename a file that must not be used to PATH.{suffix} (PATH.{suffix}.1, ... if taken)
    and say why in one line; returns the new name."""
    new, n = f"{path}.{suffix}", 0
    while os.path.exists(new):
        n += 1
        new = f"{path}.{suffix}.{n}"
    os.replace(path, new)
    warn(f"{path} {why}; moved to {new}, it will be recomputed")
    return new


# ---------------------------------------------------------------- reading results
# experiment.result_path's names: case{C}[-disc]_{method}_change{k}_seed{s}.json
RESULT_NAME = re.compile(r"case(?P<case>.+?)_(?P<metric>[a-z-]+)_change(?P<change>\d+)_seed(?P<seed>\d+)\.json")


def _number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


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


def check_result(r, name=None):
    """None when `r` (a results file as parsed) is what experiment.run writes, else why
    not (a phrase).  What it checks: `metric` is a method of names.METHOD_NAMES, `case`
    one of config.CASE_DEFAULTS, `seed` and `change` integers (>= 0, >= 1); `settings`
    (format 2) or `config` (format 1) is an object whose `generations` is the length of
    `returns`, a list of numbers or null (a diverged generation); `average_return` is their
    mean (null when a return is), `final_return` the last; the settings' case, seed and
    discrepancy are the file's.  name: the file's path; when it is named as
    experiment.result_path names results, the case, method, change and seed in the name
    must be the file's."""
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
    if not isinstance(returns, list) or not all(x is None or _number(x) for x in returns):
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
    named = RESULT_NAME.fullmatch(os.path.basename(name)) if name else None
    if named:
        own = dict(case=r["case"] + ("-disc" if r.get("discrepancy") else ""), metric=r["metric"],
                   change=str(r["change"]), seed=str(r["seed"]))
        for key, value in own.items():
            if named[key] != value:
                return f"its name says {key} {named[key]}, its contents {value}"
    return None


def _strict(constant):
    raise ValueError(f"{constant} is not strict JSON")


def read_result(path, repair=True):
    """A results file as a dict, or None if it is missing, cannot be read or fails
    check_result: then it is set aside as PATH.unreadable when `repair` (the run will
    recompute it), else only named with the reason in a one-line warning."""
    if not os.path.exists(path):
        return None
    try:
        with open(path) as fh:
            r = json.load(fh, parse_constant=_strict)
    except (OSError, ValueError, RecursionError) as exc:   # JSONDecodeError, UnicodeDecodeError too
        why = f"cannot be read ({type(exc).__name__}: {exc})"
    else:
        reason = check_result(r, path)
        if reason is None:
            return r
        why = f"is not a valid results file ({reason})"
    if repair:
        try:
            set_aside(path, why)
        except OSError as exc:
            warn(f"{path} {why}; it could not be set aside ({exc.strerror or exc}) and is skipped")
    else:
        warn(f"{path} {why}; skipped")
    return None


def differences(saved, current, ignore=()):
    """['name: saved -> current', ...] for each setting (but `ignore`) where they differ."""
    return [f"{k}: {saved.get(k)} -> {v}" for k, v in current.items()
            if saved.get(k) != v and k not in ignore]


def cached(directory, name, key, compute, log, what):
    """compute() -> {name: array}, saved as DIRECTORY/{name}-{digest}.npz where the digest
    hashes `key` (everything the arrays depend on); loaded instead when present and
    readable (`what` is logged as loaded).  An unreadable cache file is set aside and
    recomputed."""
    digest = hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    path = os.path.join(directory, f"{name}-{digest}.npz")
    if os.path.exists(path):
        try:
            with np.load(path) as z:
                arrays = {k: z[k] for k in z.files if k != "key"}
                if json.loads(str(z["key"])) != json.loads(json.dumps(key)):
                    raise ValueError("its key is another configuration's")
            log(f"{what} loaded from {path}")
            return arrays
        except Exception as exc:                 # BadZipFile, EOFError, ValueError, KeyError, ...
            set_aside(path, f"cannot be read ({type(exc).__name__}: {exc})")
    arrays = compute()
    os.makedirs(directory, exist_ok=True)
    atomic(path, lambda tmp: np.savez(tmp, **arrays, key=json.dumps(key)), suffix=".npz")
    return arrays
