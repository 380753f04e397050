"""Results and caches on disk, so that none is stale, corrupt or lost.

- Every file is written atomically (a temporary file in the same directory, then a
  rename): a run killed mid-write leaves the old file or none, never half of one.  A
  write that fails (a full disk, `ulimit -f`) removes its temporary file and raises
  WriteError, "cannot write PATH: REASON".
- Results are strict JSON: a non-finite number (a diverged return) is written as null.
- What a results file is, how it is named, read and checked: machinery/results.py (a
  file that fails its checks is set aside here, set_aside: renamed `*.unreadable`, never
  deleted, named with the reason in one warning line, and recomputed).
- Caches (cached): keyed by everything they depend on, checked on load (key, shapes,
  finite values), set aside and recomputed when they fail.
"""
import hashlib
import json
import math
import os
import sys

import numpy as np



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


# ---------------------------------------------------------------- caches
def cached(directory, name, key, compute, log, what, shapes=None):
    """compute() -> {name: array}, saved as DIRECTORY/{name}-{digest}.npz where the digest
    hashes `key` (everything the arrays depend on); loaded instead when present and
    readable (`what` is logged as loaded).  shapes: {array name: shape} of arrays that must
    be there with that shape and finite values.  A cache file that cannot be read, holds
    another key or fails `shapes` is set aside (*.unreadable, named) and recomputed."""
    digest = hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    path = os.path.join(directory, f"{name}-{digest}.npz")
    if os.path.lexists(path):
        try:
            if not os.path.isfile(path):
                raise ValueError("it is not a regular file")
            with np.load(path) as z:
                arrays = {k: z[k] for k in z.files if k != "key"}
                if json.loads(str(z["key"])) != json.loads(json.dumps(key)):
                    raise ValueError("its key is another configuration's")
            for k, shape in (shapes or {}).items():
                if k not in arrays or arrays[k].shape != tuple(shape):
                    raise ValueError(f"its {k} has shape {arrays[k].shape if k in arrays else 'none'}, "
                                     f"not {tuple(shape)}")
                if not np.all(np.isfinite(arrays[k])):
                    raise ValueError(f"its {k} holds non-finite values")
            log(f"{what} loaded from {path}")
            return arrays
        except Exception as exc:                 # BadZipFile, EOFError, ValueError, KeyError, ...
            set_aside(path, f"cannot be read ({type(exc).__name__}: {exc})")
    arrays = compute()
    os.makedirs(directory, exist_ok=True)
    atomic(path, lambda tmp: np.savez(tmp, **arrays, key=json.dumps(key)), suffix=".npz")
    return arrays
