"""Results and caches on disk, so that none is stale, corrupt or lost.

- Every file is written atomically (a temporary file in the same directory, then a
  rename): a run killed mid-write leaves the old file or none, never half of one.
- Results are strict JSON: a non-finite number (a diverged return) is written as null.
- Every results file carries FORMAT and `settings`, the configuration its numbers depend
  on (experiment.settings); a resume compares them with its own before reusing a file.
- A file that cannot be read is set aside (renamed `*.unreadable`, never deleted), named
  in one warning line, and treated as missing, so it is recomputed.
"""
import hashlib
import json
import math
import os
import sys

import numpy as np

FORMAT = 2      # results files: 2 = with `format` and `settings` (1: derived from `config`)


def warn(message):
    print(f"warning: {message}", file=sys.stderr, flush=True)


def finite(x):
    """Numbers with every non-finite float replaced by None, through dicts and lists."""
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def write_json(path, obj, compact=False):
    """Strict JSON (non-finite numbers as null), atomically; compact: on one line."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        json.dump(finite(obj), fh, allow_nan=False,
                  **(dict(separators=(",", ":")) if compact else dict(indent=1)))
    os.replace(tmp, path)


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


def read_result(path, repair=True):
    """A results file as a dict, or None if it is missing or unreadable (then set aside
    when `repair`, else only named in a warning)."""
    if not os.path.exists(path):
        return None
    try:
        with open(path) as fh:
            r = json.load(fh)
        if not isinstance(r, dict) or not {"metric", "average_return"} <= set(r):
            raise ValueError("not a results file")
        return r
    except (OSError, ValueError) as exc:           # JSONDecodeError, UnicodeDecodeError too
        why = f"{type(exc).__name__}: {exc}"
        if repair:
            set_aside(path, f"cannot be read ({why})")
        else:
            warn(f"{path} cannot be read ({why}); skipped")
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
    tmp = f"{path}.tmp{os.getpid()}.npz"
    np.savez(tmp, **arrays, key=json.dumps(key))
    os.replace(tmp, path)
    return arrays
