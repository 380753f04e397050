"""A result set: the results files run.py wrote under a directory, read so that nothing
mixes.

Every `case*_*_change*_seed*.json` (machinery/experiment.py's name) under the directory,
each read through store.read_result (a file that does not match the format is named and
skipped), each real file once (a symlink is followed once, a loop never), each (case,
method, change, seed) once: a second file of the same run with other numbers is an error,
as are files of one method and case made with different settings (seeds aside).  Such a
set raises Refused with the files and settings named; it is never averaged.  A selection
keeps environment changes (--env-seed) in a range and the protocol's first S seeds of
each (run r's seed s is r + 1000 s).

Used by tables.py, claims.py and every other command that reads results.
"""
import fnmatch
import os

from machinery import store
from machinery.experiment import saved_settings
from names import METHOD_NAMES, case_name


class Refused(Exception):
    """A result set that cannot be reported as one (mixed settings, two versions of a run,
    nothing to read): the message names the files and what differs."""


PATTERN = "case*_change*_seed*.json"


SEEDS = ("seed", "env_seed", "universal_seed")      # differ from file to file of one set


def files(directory):
    """Every results file under `directory`, sorted, each real file once: symlinked
    folders are followed once (a loop, or a link back up, is not walked again)."""
    if not os.path.isdir(directory):
        raise Refused(f"{directory}: no such directory")
    seen_dirs, seen, out = set(), set(), []
    for root, dirs, names in os.walk(directory, followlinks=True):
        real = os.path.realpath(root)
        if real in seen_dirs:
            dirs[:] = []
            continue
        seen_dirs.add(real)
        dirs.sort()
        for name in sorted(fnmatch.filter(names, PATTERN)):
            path = os.path.join(root, name)
            if os.path.realpath(path) not in seen:
                seen.add(os.path.realpath(path))
                out.append(path)
    return out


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
    return case_key(r), r["metric"], r.get("change", 1), r["seed"], run_of(r)


def run_key(r):
    """Which run of a set a file belongs to, whatever its method: identity without the
    method (the files of two methods with one run_key are a pair)."""
    return case_key(r), r.get("change", 1), r["seed"], run_of(r)


def case_key(r):
    """A results file's table column: its case, or '1-disc' for the discrepancy study."""
    return r["case"] + ("-disc" if r.get("discrepancy") else "")


def check_set(results, paths):
    """Refuse (Refused) a set that mixes: per case tag and method, every file's settings
    but its seeds must be the same; no two files may be the same run with other numbers.
    Returns the set with each run once."""
    first, runs, out = {}, {}, []
    for r, path in zip(results, paths):
        key = identity(r)
        if key in runs:
            other, other_path = runs[key]
            if other["returns"] != r["returns"]:
                raise Refused(f"{other_path} and {path} are the same run ({METHOD_NAMES[key[1]]}, "
                              f"{case_name(key[0])}, change {key[2]}, seed {key[3]}) with other returns")
            continue                    # a copy: counted once
        runs[key] = r, path
        mine = {k: v for k, v in saved_settings(r).items() if k not in SEEDS}
        group = key[:2]
        if group not in first:
            first[group] = mine, path
        elif mine != first[group][0]:
            theirs, their_path = first[group]
            diff = [f"{k}: {theirs.get(k)} vs {mine.get(k)}" for k in sorted(set(theirs) | set(mine))
                    if theirs.get(k) != mine.get(k)]
            raise Refused(f"{METHOD_NAMES[key[1]]} on {case_name(key[0])}: {their_path} and {path} were made "
                          f"with different settings ({'; '.join(diff)}); give each set its own directory")
        out.append(r)
    return out


def load_with_paths(directory, keep=None, changes=None, seeds=None):
    """[(results file, path)] of the set under `directory`: the files store.read_result
    accepts (a bad one is named in a warning and skipped), checked as one set (check_set),
    those for which keep(r) holds, of the environment changes in `changes` (a range or set
    of env seeds) and the first `seeds` protocol seeds (see seed_index).  Raises Refused."""
    pairs = [(r, p) for r, p in ((store.read_result(p, repair=False), p) for p in files(directory)) if r]
    pairs = [(r, p) for r, p in pairs if (keep is None or keep(r))
             and (changes is None or run_of(r) in changes)
             and (seeds is None or (seed_index(r) is not None and seed_index(r) < seeds))]
    kept = check_set([r for r, _ in pairs], [p for _, p in pairs])
    ids = {id(r) for r in kept}
    return [(r, p) for r, p in pairs if id(r) in ids]


def load(directory, keep=None, changes=None, seeds=None):
    """The results files of the set under `directory` (see load_with_paths)."""
    return [r for r, _ in load_with_paths(directory, keep, changes, seeds)]
