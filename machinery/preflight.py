"""The checks a run makes on the machine before any work, once: that it can write every
path it will write (--out, --cache: each component and the longest names, probed with
temporary names and removed, so a refused run leaves the disk as it was) and that it fits
in memory.  One line and exit 2 when not.  config.make checks the flags; this checks the disk.
"""
import errno
import os

import nes
from machinery import config, results
from machinery.config import fail, is_protocol, shown
from names import BASELINES, CASE_DEFAULTS, METHOD_NAMES, METRICS, ROBOTS


def check(cfg, root=None):
    """Every check of this module for configuration cfg; root: where its results go
    (default --out; the protocol's OUT/protocol)."""
    check_memory(cfg)
    root = root or cfg.out
    out, cache = longest_paths(cfg)
    writable("--out", root, out)
    writable("--cache" if cfg.cache else "--out", cfg.cache or os.path.join(root, "cache"), cache)


# The longest names a run writes.  store.atomic's temporary files carry the writer's pid
# (Linux's largest, 4194304, has 7 digits) and the extension; store.set_aside's new names
# add .unreadable.N or .stale.N.
TEMPORARY = len(".tmp") + 7                     # + the extension for a PNG or an .npz
ASIDE = len(".unreadable.99")
DIGEST = 16                                     # store.cached's file names: NAME-{digest}.npz


def longest_paths(cfg):
    """([path, ...] under --out, [path, ...] under --cache): the longest paths the run (or
    every job of the protocol) writes there, each as the lengths of its components (the
    sub-directories, then the file): results files with their temporary and set-aside names,
    the curves' PNG, the pre-trained caches.  The protocol's are bounded over its jobs: each
    column directory case{C}, every method, the largest seed r + 1000 s."""
    if is_protocol(cfg):
        R = cfg.runs or (2 if cfg.quick else 10)
        S = cfg.seeds or (1 if cfg.quick else 3)
        seed, changes = R - 1 + 1000 * (S - 1), 1
        if cfg.table or cfg.figure:
            tags = [*CASE_DEFAULTS, "1-disc"]
            runs = [(m, "none", b) for m in (*METRICS, "all", "none")
                    for b in (*BASELINES, "all", None) if (m, b) != ("none", None)]
        else:
            tags = [cfg.case + "-disc" * cfg.discrepancy]
            runs = [(cfg.metric, "none", cfg.baseline)]
        if cfg.table == 5:
            tags, seed, runs = ["1"], 0, [(m, "none", None) for m in METRICS]
    else:
        tags, seed, changes = [cfg.case + "-disc" * cfg.discrepancy], cfg.seed, cfg.changes
        runs = [(cfg.metric, cfg.compare, cfg.baseline)]
    methods = {m for run in runs for m in sum(config.methods(*run), ())}
    longest = max(len(results.name(t, m, changes, seed)) for t in tags for m in methods)
    curves = max(len(results.curves_name(t, config.curves_label(metric, baseline), seed))
                 for t in tags for metric, _, baseline in runs)
    file = max(longest + max(TEMPORARY, ASIDE), curves + TEMPORARY + len(".png"))
    cases = {t.removesuffix("-disc") for t in tags}
    caches = [f"universal-{b}-case{c}" for c in cases for b in methods if b in BASELINES]
    caches += [f"pretrain-case{c}" for c in cases if methods & set(METRICS)]
    cache = max(len(name) for name in caches) + len(f"-{'0' * DIGEST}.npz") + max(TEMPORARY + len(".npz"), ASIDE)
    if not is_protocol(cfg):
        return [(file,)], [(cache,)]
    if cfg.table == 5:                  # OUT/protocol/table5/workers{w}/, and its own cache
        out = [(len("table5"), len(f"workers{os.cpu_count() or 1}"), file)]
        return out + ([] if cfg.cache else [(len("table5"), len("cache"), cache)]), [(cache,)]
    return [(len("case") + max(map(len, tags)), file)], [(cache,)]


def not_a_directory(path):
    """Why `path` cannot be made a directory, if one of its components is a symbolic link
    to nothing, a loop of links or a file (else None: each is a directory or can be made)."""
    parts = path.split(os.sep)
    for i, part in enumerate(parts):
        prefix = os.sep.join(parts[:i + 1]) or os.sep
        if not part or os.path.isdir(prefix):
            continue
        if os.path.islink(prefix):
            try:
                os.stat(prefix)
            except OSError as exc:
                if exc.errno == errno.ELOOP:
                    return f"{shown(prefix)} is a loop of symbolic links"
            return f"{shown(prefix)} is a symbolic link to {shown(os.readlink(prefix))}, which does not exist"
        if os.path.lexists(prefix):
            return f"{shown(prefix)} is a file, not a directory"
        return None                     # from here on, makedirs creates them
    return None


def writable(name, path, longest=((40,),)):
    """Check that the run can create `path` and write there (exit 2 if not), creating
    nothing that stays: under the deepest folder of `path` that exists, for each entry of
    `longest` (component lengths: sub-directories, then a file; see longest_paths), the
    missing components of `path` and those of the entry are made with temporary names of
    the same lengths, then removed."""
    path = os.path.abspath(path)
    why = not_a_directory(path)
    if why:
        fail(f"{name} {shown(path)}: cannot write there ({why})")
    base, missing = path, []
    while not os.path.isdir(base):              # not_a_directory: the rest can be made
        base, part = os.path.split(base)
        missing.insert(0, len(part))
    for parts in longest:
        made, here = [], base
        try:
            for n in missing + list(parts[:-1]):
                here = os.path.join(here, fresh(here, n))
                os.mkdir(here)
                made.append(here)
            probe = os.path.join(here, fresh(here, parts[-1]))
            os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
            os.remove(probe)
        except OSError as exc:
            long = (f": the run writes paths of {len(path) + sum(n + 1 for n in parts)} characters there"
                    if exc.errno == errno.ENAMETOOLONG else "")
            fail(f"{name} {shown(path)}: cannot write there ({exc.strerror or exc}{long})")
        finally:
            for d in reversed(made):
                try:
                    os.rmdir(d)
                except OSError:
                    pass


def fresh(folder, n):
    """A name of n characters that nothing in `folder` has (for a probe)."""
    stem = f".check{os.getpid()}-"
    for c in "qzxjkvwy":
        name = (stem + c * n)[:n] if n > len(stem) else c * n
        if not os.path.lexists(os.path.join(folder, name)):
            return name
    return (stem + "q" * n)[:n]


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
