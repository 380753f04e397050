"""Checkers for EXERCISES.md: `python -m exercises.check N` checks your exercises/exN.py.

    python -m exercises.check 3          # exercise 3
    python -m exercises.check all        # every exercise, one line each
    python exercises/check.py 3          # the same, run as a script

Prints one line per exercise: RIGHT, WRONG with what was tested, or NOT DONE YET.  Exit
status 0 when every exercise checked is right, 1 otherwise, 2 for bad arguments.

Each answer runs in a child process with a time limit (--timeout): an endless loop, a
crash, a syntax error or an exit in your code is reported as WRONG, and `all` goes on
to the next exercise.  What your code prints is not shown: to debug, call your functions
yourself.  Exercise 4 keeps your first complete predictions in
exercises/ex4_predictions.json (commit it with your answers).
"""
import argparse
import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if __package__ in (None, ""):        # run as `python exercises/check.py N`: find the repository
    sys.path.insert(0, ROOT)

from exercises.checks import CHECKS, NotDone, Wrong, shown_path

TIMEOUT = 60.0                       # seconds per exercise, the child's start included
RECORD = "ex4_predictions.json"      # exercise 4's first complete predictions, beside ex4.py


# ---------------------------------------------------------------- running a checker
def one_line(text, limit=600):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def raised_in(exc, path):
    """' (ex3.py line 12)': the last line of the answer's file in exc's traceback, or ''."""
    if not path:
        return ""
    lines = [fr.lineno for fr in traceback.extract_tb(exc.__traceback__)
             if os.path.abspath(fr.filename) == os.path.abspath(path)]
    return f" ({shown_path(path)} line {lines[-1]})" if lines else ""


def verdict(n, ans, seed=0, record=None):
    """(right, message) of checker n on the answer namespace `ans`, in this process."""
    head = f"exercise {n}:"
    try:
        note = CHECKS[n](ans, seed=seed, record=record)
    except KeyboardInterrupt:
        raise
    except NotImplementedError as exc:
        frames = traceback.extract_tb(exc.__traceback__)
        return False, one_line(f"{head} NOT DONE YET: {frames[-1].name} still raises NotImplementedError")
    except NotDone as exc:
        return False, one_line(f"{head} NOT DONE YET: {exc}")
    except Wrong as exc:
        return False, one_line(f"{head} WRONG: {exc}")
    except SystemExit as exc:
        return False, one_line(f"{head} WRONG: your code called sys.exit({exc.code!r}) (or exit()): an "
                               f"answer returns its result, it does not end the program"
                               f"{raised_in(exc, getattr(ans, '__file__', None))}")
    except BaseException as exc:                 # the answer crashed: say where, briefly
        return False, one_line(f"{head} WRONG: your code raised {type(exc).__name__}: {exc}"
                               f"{raised_in(exc, getattr(ans, '__file__', None))}")
    return True, one_line(f"{head} RIGHT: every check passed" + (f"; {note}" if note else ""))


def load(path, n):
    """The module in the file `path` (exercise n's answer)."""
    default = os.path.abspath(path) == os.path.join(HERE, f"ex{n}.py")
    name = f"exercises.ex{n}" if default else f"answer_ex{n}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def judge(n, path, seed=0, record=None):
    """(right, message) of checker n on the answer in the file `path`, in this process."""
    head, shown = f"exercise {n}:", shown_path(path)
    if not os.path.isfile(path):
        return False, f"{head} WRONG: {shown} is missing"
    try:
        ans = load(path, n)
    except KeyboardInterrupt:
        raise
    except SyntaxError as exc:
        where = shown_path(exc.filename) if exc.filename else shown
        return False, one_line(f"{head} WRONG: {where} line {exc.lineno}: {type(exc).__name__}: {exc.msg}")
    except SystemExit as exc:
        return False, one_line(f"{head} WRONG: {shown} calls sys.exit({exc.code!r}) when imported"
                               f"{raised_in(exc, path)}")
    except BaseException as exc:
        line = raised_in(exc, path).replace(f" ({shown} ", " (")
        return False, one_line(f"{head} WRONG: {shown} could not be imported{line}: "
                               f"{type(exc).__name__}: {exc}")
    return verdict(n, ans, seed, record)


CHILD = "import sys; sys.path.insert(0, sys.argv[1]); from exercises import check; check.child(sys.argv[2:])"


def child(argv):
    """The child process of `run`: judge, write the verdict to a file, end at once."""
    n, path, out, record, seed = int(argv[0]), argv[1], argv[2], argv[3] or None, int(argv[4])
    right, message = judge(n, path, seed, record)
    with open(out + ".part", "w") as fh:
        json.dump(dict(right=bool(right), message=str(message)), fh)
    os.replace(out + ".part", out)
    os._exit(0)                      # no atexit handler or thread of the answer's runs after this


def stop(proc):
    """Kill the child's whole process group (it is its own session), then reap it."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (OSError, AttributeError):
        proc.kill()
    proc.wait()


def run(n, path, timeout=TIMEOUT, record=None, seed=0):
    """(right, message) of checker n on the answer in the file `path`, judged in a child
    process that gets `timeout` seconds.  Right only if the child says so: a child that
    ends, is killed or runs out of time without a verdict is WRONG."""
    head = f"exercise {n}:"
    with tempfile.TemporaryDirectory(prefix="exercise-check-") as tmp:
        out = os.path.join(tmp, "verdict.json")
        cmd = [sys.executable, "-c", CHILD, ROOT, str(n), os.path.abspath(path), out,
               os.path.abspath(record) if record else "", str(seed)]
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
        late = False
        try:
            deadline = time.monotonic() + timeout
            if hasattr(os, "waitid"):            # wait without reaping: the group stays ours to kill
                while os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOWAIT | os.WNOHANG) is None:
                    if time.monotonic() > deadline:
                        late = True
                        break
                    time.sleep(0.02)
            else:
                try:
                    proc.wait(timeout)
                except subprocess.TimeoutExpired:
                    late = True
        finally:
            stop(proc)
        if late:
            return False, (f"{head} WRONG: no verdict within {timeout:g} s, so the check was stopped "
                           "(an endless loop in your code, or a very slow answer?)")
        try:
            with open(out) as fh:
                result = json.load(fh)
            return bool(result["right"]), one_line(result["message"])
        except (OSError, ValueError, KeyError, TypeError):
            pass
    status = proc.returncode
    if status < 0:
        return False, (f"{head} WRONG: the check's process was killed by signal {-status} before it "
                       "gave a verdict")
    return False, (f"{head} WRONG: your code ended the check's process (exit status {status}) before "
                   "it gave a verdict: an answer must not exit the interpreter (os._exit, sys.exit in "
                   "a thread, ...)")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m exercises.check", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("exercise", choices=[*map(str, CHECKS), "all"], help="1 to 7, or all")
    parser.add_argument("--timeout", type=float, default=TIMEOUT, metavar="SECONDS",
                        help=f"time limit per exercise (default: {TIMEOUT:g})")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        parser.error(f"--timeout must be a positive number of seconds, not {args.timeout:g}")
    ok = True
    try:
        for n in CHECKS if args.exercise == "all" else [int(args.exercise)]:
            right, message = run(n, os.path.join(HERE, f"ex{n}.py"), args.timeout,
                                 os.path.join(HERE, RECORD))
            print(message, flush=True)
            ok = ok and right
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
