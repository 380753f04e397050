"""Checkers for EXERCISES.md: `python -m exercises.check N` checks your exercises/exN.py.

    python -m exercises.check 3          # exercise 3
    python -m exercises.check all        # every exercise, one line each
    python exercises/check.py 3          # the same, run as a script

Prints one line per exercise: RIGHT, WRONG with what was tested, or NOT DONE YET; what
your code printed follows it, each line marked with your file's name.  Exit status 0
when every exercise checked is right, 1 otherwise, 2 for bad arguments.

Your answer runs in a child process with a time limit (--timeout): an endless loop, a
crash, a syntax error or an exit in your code is reported as WRONG, and `all` goes on to
the next exercise.  The child only computes what the checks ask for; this process
judges.  Exercise 4 keeps your first complete predictions in
exercises/ex4_predictions.json (commit it with your answers).
"""
import argparse
import math
import os
import signal
import sys
import warnings
from typing import NamedTuple

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if __package__ in (None, ""):        # run as `python exercises/check.py N`: find the repository
    sys.path.insert(0, ROOT)

from exercises.checker import box, guard, wire  # noqa: E402  (every checker loaded before any answer runs)
from machinery import console  # noqa: E402
from exercises.checker.common import Answer, Local, NotDone, Raised, Wrong, shown_path  # noqa: E402
from exercises.checker.distances import check_1, check_5  # noqa: E402
from exercises.checker.estimator import check_3  # noqa: E402
from exercises.checker.mixing import Record, check_4  # noqa: E402
from exercises.checker.switch import check_6  # noqa: E402
from exercises.checker.temperature import check_2  # noqa: E402
from exercises.checker.wall import check_7  # noqa: E402

CHECKS = {1: check_1, 2: check_2, 3: check_3, 4: check_4, 5: check_5, 6: check_6, 7: check_7}
TIMEOUT = 60.0                       # seconds per exercise, the child's start included
RECORD = "ex4_predictions.json"      # exercise 4's first complete predictions, beside ex4.py
SHOWN = 20                           # lines of the answer's output shown


class Result(NamedTuple):
    right: bool
    message: str
    output: list                     # what the answer printed, each line marked as its own


def one_line(text, limit=600):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _line(info):
    return f" ({shown_path(info['file'])} line {info['line']})" if info.get("line") and info.get("file") else ""


def raised(head, exc):
    """The verdict line on an exception the answer's code raised."""
    info = exc.info
    if info.get("kind") == "notimpl":
        return one_line(f"{head} NOT DONE YET: {info.get('frame') or 'your code'} still raises NotImplementedError")
    if info.get("kind") == "exit":
        return one_line(f"{head} WRONG: your code called sys.exit({info.get('code')}) (or exit()): an answer "
                        f"returns its result, it does not end the program{_line(info)}")
    context = f" {exc.context}" if exc.context else ""
    return one_line(f"{head} WRONG: your code raised {info.get('type')}: {info.get('text')}{_line(info)}{context}")


def judge(n, ans, seed=0, record=None):
    """(right, message) of checker n on the answer behind `ans` (an Answer)."""
    head = f"exercise {n}:"
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            note = CHECKS[n](ans, seed=seed, record=record)
    except Raised as exc:
        return False, raised(head, exc)
    except NotDone as exc:
        return False, one_line(f"{head} NOT DONE YET: {exc}")
    except Wrong as exc:
        return False, one_line(f"{head} WRONG: {exc}")
    except (box.Late, box.Gone, wire.Broken, KeyboardInterrupt):
        raise
    except Exception as exc:                     # what the answer gave broke a check: say so, briefly
        return False, one_line(f"{head} WRONG: the checker could not use what your code gave "
                               f"({type(exc).__name__}: {exc})")
    return True, one_line(f"{head} RIGHT: every check passed" + (f"; {note}" if note else ""))


def verdict(n, ans, seed=0, record=None, trusted=()):
    """(right, message) of checker n on `ans`, a module or namespace in this process (the
    tests' way; the files of `trusted` folders count as the answer's own).  record: the
    path of exercise 4's record (None: keep nothing)."""
    ans = ans if isinstance(ans, Answer) else Local(ans, trusted)
    return judge(n, ans, seed, Record(record) if record else None)


def names(found, shown=3):
    return ", ".join(found[:shown]) + (f" and {len(found) - shown} more" if len(found) > shown else "")


def loaded(n, child, path):
    """Import the answer in the child; the WRONG line if that fails, else None."""
    head, shown = f"exercise {n}:", shown_path(path)
    try:
        touched = child.ask("load", n=n, path=os.path.abspath(path))
    except Raised as exc:
        info = exc.info
        if info.get("kind") == "syntax":
            where = shown_path(info["file"]) if info.get("file") else shown
            return one_line(f"{head} WRONG: {where} line {info.get('line')}: SyntaxError: {info.get('text')}")
        if info.get("kind") == "exit":
            return one_line(f"{head} WRONG: {shown} calls sys.exit({info.get('code')}) when imported{_line(info)}")
        line = f" (line {info['line']})" if info.get("line") else ""
        return one_line(f"{head} WRONG: {shown} could not be imported{line}: {info.get('type')}: {info.get('text')}")
    if touched:
        child.reached = True
        return one_line(f"{head} WRONG: {shown} reaches into the checker ({names(touched)}): an answer "
                        "does not import or change the checker's code")
    return None


def problems(found, child, held, record):
    """What the answer did to the checker (files, output, processes), as phrases."""
    out = []
    for what, path in found:
        rec = record and os.path.abspath(path) == os.path.abspath(record)
        why = "only the checker writes it" if rec else "an answer leaves the checker's files alone"
        done = {"created": "removed", "created (remove it)": "left there"}.get(what, "put back as it was")
        out.append(f"your code {what.split(' (')[0]} {shown_path(path)} during the check ({done}: {why})")
    if child.touched and not child.reached:
        out.append(f"your code changed the checker's code in its process ({names(child.touched)})")
    if held.intruded:
        text = held.intruded[:80].decode(errors="replace")
        out.append(f"your code wrote {text!r} to the checker's own output (through /proc/.../fd?): the checker "
                   "alone prints verdicts, yours are shown apart")
    if child.leftovers:
        out.append(f"your code left {len(child.leftovers)} process(es) running after the check (pid "
                   f"{', '.join(map(str, child.leftovers[:5]))}, now ended): an answer starts no process "
                   "that outlives it")
    return out


def printed(path, output):
    name, lines = os.path.basename(path), []
    for fd, label in ((1, "stdout"), (2, "stderr")):
        text = bytes(output[fd]).decode(errors="replace")
        lines += [f"  {name} {label}: " + "".join(c if c.isprintable() else "?" for c in line)[:300]
                  for line in text.splitlines()]
    return lines[:SHOWN] + ([f"  {name}: ... {len(lines) - SHOWN} more lines"] if len(lines) > SHOWN else [])


def run(n, path, timeout=TIMEOUT, record=None, seed=0):
    """Result of checker n on the answer in the file `path`, run in a child process that
    gets `timeout` seconds; judged here.  record: exercise 4's record file (or None)."""
    head = f"exercise {n}:"
    if not os.path.isfile(path):
        return Result(False, f"{head} WRONG: {shown_path(path)} is missing", [])
    files = guard.Guard(record)
    kept = Record(record, files.original(record), later=True) if record else None
    child, outcome = box.Child(timeout), None
    with box.Held() as held:
        child.held = held
        try:
            child.start()
            outcome = loaded(n, child, path)
            outcome = (False, outcome) if outcome else judge(n, child, seed, kept)
            child.finish()
        except box.Late:
            outcome = (False, f"{head} WRONG: no verdict within {timeout:g} s, so the check was stopped "
                              "(an endless loop in your code, or a very slow answer?)")
        except box.Gone:
            outcome = None
        except wire.Broken as exc:
            outcome = (False, one_line(f"{head} WRONG: the check's channel got {exc}: your code wrote to it"))
        finally:
            child.stop()
    if outcome is None:
        status = child.proc.returncode
        outcome = (False, f"{head} WRONG: the check's process was killed by signal {-status} before the "
                          "check was over" if status < 0 else
                          f"{head} WRONG: your code ended the check's process (exit status {status}) before the "
                          "check was over: an answer must not exit the interpreter (os._exit, sys.exit in a "
                          "thread, ...)")
    found = problems(files.restore(), child, held, record)
    right, message = outcome
    if found:
        right, message = False, one_line(f"{head} WRONG: " + "; ".join(found), 900)
    elif kept is not None:
        kept.commit()
    return Result(bool(right), message, printed(path, child.output))


class Terminated(KeyboardInterrupt):
    """SIGTERM, ended as Ctrl-C is: the child and its group first."""


def terminate(signum, frame):
    raise Terminated()


PROG = "python -m exercises.check"


def main(argv=None):
    """The command line, with console.run's standard output: a full one is one warning and
    exit status 1, a closed pipe a quiet 141."""
    return console.run(command, argv, PROG, "the verdicts are not all shown")


def command(argv):
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("exercise", choices=[*map(str, CHECKS), "all"], help="1 to 7, or all")
    parser.add_argument("--timeout", type=float, default=TIMEOUT, metavar="SECONDS",
                        help=f"time limit per exercise (default: {TIMEOUT:g})")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        parser.error(f"--timeout must be a positive number of seconds, not {args.timeout:g}")
    ok, old = True, signal.signal(signal.SIGTERM, terminate)
    try:
        for n in CHECKS if args.exercise == "all" else [int(args.exercise)]:
            result = run(n, os.path.join(HERE, f"ex{n}.py"), args.timeout, os.path.join(HERE, RECORD))
            print(result.message, *result.output, sep="\n", flush=True)
            ok = ok and result.right
    except KeyboardInterrupt as exc:
        print("terminated" if isinstance(exc, Terminated) else "interrupted", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    finally:
        signal.signal(signal.SIGTERM, old)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
