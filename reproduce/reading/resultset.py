"""A result set: the results files run.py wrote under a directory, read so that nothing
mixes.

Every results file (machinery/results.py's PATTERN) under the directory, each read
through results.read (a file that does not match the format, or a FIFO, directory or
dangling link named like one, is named and skipped), each real file once (a symlink is
followed once, a loop never), each (case, method, change, seed) once: a second file of
the same run with other numbers is an error, as are files of one method and case made
with different settings (seeds aside), files of more than one case (or of another case
than the column asked for), and files whose environments or lengths differ
(results.ENVIRONMENT, generations).  Such a set raises Refused with the files and
settings named; it is never averaged.  A selection keeps environment changes
(--env-seed) in a range and the protocol's first S seeds of each (run r's seed s is r +
1000 s).

Used by tables.py, claims.py and every other command that reads results.
"""
import fnmatch
import os
import re

from machinery import results
from machinery.results import SEEDS, identity, run_key, run_of, seed_index  # noqa: F401 (this module's readers use them)
from names import METHOD_NAMES, case_name


class Refused(Exception):
    """A result set that cannot be reported as one (mixed settings, two versions of a run,
    nothing to read): the message names the files and what differs."""


# What every file of one set shares, whatever its method: the environments and the
# number of generations its average is over.
SHARED = results.ENVIRONMENT + ("generations",)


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
        for name in sorted(fnmatch.filter(names, results.PATTERN)):
            path = os.path.join(root, name)
            if os.path.realpath(path) not in seen:
                seen.add(os.path.realpath(path))
                out.append(path)
    return out


case_key = results.tag     # a results file's table column: its case, or '1-disc' (Table III)


def check_set(files, paths, tag=None):
    """Refuse (Refused) a set that mixes: only files of case tag `tag` when given (a
    column); per case and method, every file's settings but its seeds must be the same,
    and per case across methods the SHARED ones; no two files may be the same run with
    other numbers.  Returns the set with each run once."""
    first, runs, out, shared = {}, {}, [], {}
    for r, path in zip(files, paths):
        if tag is not None and case_key(r) != tag:
            raise Refused(f"{path} is a file of {case_name(case_key(r))}, not of {case_name(tag)}: "
                          "give each column its case's own folder")
        key = identity(r)
        if key in runs:
            other, other_path = runs[key]
            if other["returns"] != r["returns"]:
                raise Refused(f"{other_path} and {path} are the same run ({METHOD_NAMES[key[1]]}, "
                              f"{case_name(key[0])}, change {key[2]}, seed {key[3]}) with other returns")
            continue                    # a copy: counted once
        runs[key] = r, path
        mine = {k: v for k, v in results.saved_settings(r).items() if k not in SEEDS}
        group = key[:2]
        if group not in first:
            first[group] = mine, path
        elif mine != first[group][0]:
            theirs, their_path = first[group]
            diff = [f"{k}: {theirs.get(k)} vs {mine.get(k)}" for k in sorted(set(theirs) | set(mine))
                    if theirs.get(k) != mine.get(k)]
            raise Refused(f"{METHOD_NAMES[key[1]]} on {case_name(key[0])}: {their_path} and {path} were made "
                          f"with different settings ({'; '.join(diff)}); give each set its own directory")
        theirs, their_path = shared.setdefault(key[0], ({k: mine.get(k) for k in SHARED if k in mine}, path))
        if results.comparable(theirs, mine, only=SHARED):
            raise Refused(f"{their_path} and {path} are results of other problems "
                          f"({'; '.join(results.comparable(theirs, mine, only=SHARED))}): "
                          "give each set its own directory")
        out.append(r)
    return out


def load_with_paths(directory, keep=None, changes=None, seeds=None, tag=None, methods=None):
    """[(results file, path)] of the set under `directory`: the files results.read
    accepts (a bad one is named in a warning and skipped), checked as one set (check_set;
    tag: the case column it must be), those for which keep(r) holds, of the environment
    changes in `changes` (a range or set of env seeds) and the first `seeds` protocol
    seeds (see seed_index).  methods: only the files named for these methods are read (by
    file name, results.NAME_RE; then each file's own method must be one of them too), so
    a reader of two columns of a set of nine does not parse the other seven.  Raises Refused."""
    paths = files(directory)
    if methods is not None:
        wanted = set(methods)
        paths = [p for p in paths if (m := results.NAME_RE.fullmatch(os.path.basename(p))) and m["metric"] in wanted]
        keep = (lambda r, keep=keep: r["metric"] in wanted and (keep is None or keep(r)))
    pairs = [(r, p) for r, p in ((results.read(p, repair=False), p) for p in paths) if r]
    pairs = [(r, p) for r, p in pairs if (keep is None or keep(r))
             and (changes is None or run_of(r) in changes)
             and (seeds is None or (seed_index(r) is not None and seed_index(r) < seeds))]
    kept = check_set([r for r, _ in pairs], [p for _, p in pairs], tag)
    ids = {id(r) for r in kept}
    return [(r, p) for r, p in pairs if id(r) in ids]


def load(directory, keep=None, changes=None, seeds=None, tag=None, methods=None):
    """The results files of the set under `directory` (see load_with_paths)."""
    return [r for r, _ in load_with_paths(directory, keep, changes, seeds, tag, methods)]


def runtime(root):
    """Table V's timings under `root`: {worker count: {method: seconds}} from the folders
    workers{w}/ (others are left alone).  Every file of every folder must be made with
    the same settings but its method's own (a timing of 3 generations is not compared with
    one of 40), and hold its seconds, a number > 0.  Raises Refused."""
    secs, first = {}, None
    folders = sorted(d for d in os.listdir(root) if re.fullmatch(r"workers\d+", d)) if os.path.isdir(root) else []
    for name in folders:
        for r, path in load_with_paths(os.path.join(root, name)):
            if not (isinstance(r.get("seconds"), (int, float)) and r["seconds"] > 0):
                raise Refused(f"{path}: its seconds ({r.get('seconds')!r}) are no time: Table V needs a number > 0")
            if first is None:
                first = r, path
            elif results.comparable(first[0], r):
                raise Refused(f"{first[1]} and {path} were timed with other settings "
                              f"({'; '.join(results.comparable(first[0], r))}): Table V compares like with like")
            secs.setdefault(int(name[len("workers"):]), {})[r["metric"]] = r["seconds"]
    return secs


if __name__ == "__main__":
    from machinery import console
    console.library("reproduce.reading.resultset", "its result sets are read by python -m reproduce.reading.tables, "
                    "python -m reproduce.reading.claims and the other commands")
