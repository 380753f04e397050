"""Who may write into a folder of results: writers of compatible settings at once, never
two of other settings.

A writer holds the folder for its process's life.  The lock file FOLDER/NAME holds what
the writers holding it write (their settings, merged) and their pids; each holds a shared
flock on it, which the kernel drops when the process ends however it ends (so a killed
writer leaves no stale lock).  A writer whose settings conflict with the holders' is
refused (exit 2, one line naming what differs and the pids).  A flock on the folder itself
makes the check and the join one step.

Two kinds use it: the protocol (PROTOCOL: its jobs' settings, which must be equal) and a
single run (RUN: {method: settings}, which conflict only where a method both write differs).
"""
import fcntl
import json
import os

from machinery.config import fail, shown

PROTOCOL, RUN = ".protocol.lock", ".run.lock"


def equal_settings(theirs, mine):
    """The protocol's rule: every setting must be the same ('name: theirs -> mine' for each not)."""
    return [f"{k}: {theirs.get(k, 'default')} -> {mine.get(k, 'default')}"
            for k in sorted(set(theirs) | set(mine)) if theirs.get(k) != mine.get(k)]


def shared_methods(theirs, mine):
    """A single run's rule: a method both runs write must have the same settings."""
    out = []
    for method in sorted(set(theirs) & set(mine)):
        out += [f"{method} {d}" for d in equal_settings(theirs[method], mine[method])]
    return out


# A rule: (conflicts(theirs, mine) -> [difference], what the lock holds once mine joins).
EQUAL = (equal_settings, lambda theirs, mine: theirs)                    # the protocol's
PER_METHOD = (shared_methods, lambda theirs, mine: {**theirs, **mine})   # a single run's


def hold(folder, mine, name=PROTOCOL, rule=EQUAL, who="protocol"):
    """Hold `folder` (returns the lock's file descriptor, for release).  mine: what this
    writer writes (JSON); rule: EQUAL or PER_METHOD; a conflict while the folder is held
    by another is refused naming `who` it is."""
    conflicts, merge = rule
    mine = json.loads(json.dumps(mine))
    os.makedirs(folder, exist_ok=True)
    guard = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(guard, fcntl.LOCK_EX)
        try:
            fd = os.open(os.path.join(folder, name), os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            fail(f"{shown(os.path.join(folder, name))}: cannot use it as the folder's lock "
                 f"({exc.strerror or exc}); remove it")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            held = {"settings": mine, "pids": []}            # nobody holds it: ours now
        except BlockingIOError:
            held = content(fd)
            theirs = held.get("settings")
            what = conflicts(theirs, mine) if isinstance(theirs, dict) else ["settings unknown"]
            if what:
                os.close(fd)
                pids = alive(held.get("pids", []))
                pid = f"pid{'s' * (len(pids) > 1)} {', '.join(map(str, pids))}" if pids else "pid unknown"
                fail(f"--out {shown(os.path.dirname(folder) if who == 'protocol' else folder)}: another "
                     f"{who} ({pid}) is using {os.path.basename(folder) + '/' if who == 'protocol' else 'it'} "
                     f"with other settings ({'; '.join(what)}); wait for it to end or use another --out")
            held["settings"] = merge(theirs, mine)
        held["pids"] = alive(held.get("pids", [])) + [os.getpid()]
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(held) + "\n").encode(), 0)
        fcntl.flock(fd, fcntl.LOCK_SH)      # (from exclusive, or joining other shared holders)
        return fd
    finally:
        fcntl.flock(guard, fcntl.LOCK_UN)
        os.close(guard)


def release(folder, fd):
    """Release hold(folder, ...)'s `fd`, taking this process's pid out of the lock file."""
    guard = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(guard, fcntl.LOCK_EX)
        held = content(fd)
        held["pids"] = [pid for pid in alive(held.get("pids", [])) if pid != os.getpid()]
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(held) + "\n").encode(), 0)
    finally:
        os.close(fd)
        fcntl.flock(guard, fcntl.LOCK_UN)
        os.close(guard)


def content(fd):
    try:
        held = json.loads(os.pread(fd, 1 << 20, 0).decode() or "{}")
        return held if isinstance(held, dict) else {}
    except ValueError:
        return {}


def alive(pids):
    """The pids of `pids` whose process still exists (signal 0 sends nothing)."""
    out = []
    for pid in pids:
        if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        except PermissionError:           # another user's: it exists
            pass
        out.append(pid)
    return out
