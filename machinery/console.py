"""Standard output of the commands, and how a command ends: one line and the right exit
status whatever happens to its output.

- `Console`: standard output that a failed write does not stop.  On a full device or an
  I/O error the command goes on (a run saves everything), the rest of its output is
  dropped, and one warning says so; the command then exits 1 (what was asked for was not
  all printed).  A closed pipe (BrokenPipeError) still stops it, as `| head` expects.
- `install`: puts a Console on sys.stdout.  A standard output closed before the start
  (`>&-`) gets /dev/null on its descriptor, so that no file the command opens later
  takes descriptor 1, and counts as lost from the start (one warning, exit 1).
- `run`: calls a command's main and turns every way it ends into its exit status: its
  own, 2 for bad arguments (config.fail, argparse), 1 when its output was lost, 141 on
  a closed pipe (quiet, as `cat` would), 130 on Ctrl-C (one line, no traceback); each
  warning about a file said once (`warnings_once`).
- `library`: what a module that is no command says when run with `python -m`.
"""
import contextlib
import errno
import os
import sys

from machinery import store

GOING_ON = "the rest of the output is dropped"


class Console:
    """Standard output that a failed write does not stop (see the module docstring).
    program: the name its warning speaks with; then: what the warning says happens next."""

    def __init__(self, stream, program="run.py", then=GOING_ON):
        self.stream, self.program, self.then, self.lost = stream, program, then, None

    def _lose(self, exc):
        self.lost = exc
        try:                              # the unwritten buffer goes nowhere, not to the exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), self.stream.fileno())
        except (OSError, ValueError):
            pass
        try:
            print(f"{self.program}: warning: cannot write to standard output ({exc.strerror or exc}); "
                  f"{self.then}", file=sys.stderr, flush=True)
        except (OSError, ValueError, AttributeError):
            pass

    def write(self, text):
        if self.lost is None:
            try:
                return self.stream.write(text)
            except BrokenPipeError:
                raise
            except OSError as exc:
                self._lose(exc)
        return len(text)

    def flush(self):
        if self.lost is None:
            try:
                self.stream.flush()
            except BrokenPipeError:
                raise
            except OSError as exc:
                self._lose(exc)

    def __getattr__(self, name):
        return getattr(self.stream, name)


def _closed(fd):
    try:
        os.fstat(fd)
        return False
    except OSError:
        return True


def install(program, then=GOING_ON):
    """sys.stdout replaced by a Console (returned; `restore` puts the old one back).  A
    closed standard output is /dev/null from now on and counts as lost (one warning)."""
    stream = sys.stdout
    if stream is None or (_fileno(stream) == 1 and _closed(1)):
        null = os.open(os.devnull, os.O_WRONLY)
        if null != 1:
            os.dup2(null, 1)
            os.close(null)
        console = Console(open(1, "w", closefd=False), program, then)
        console.old = stream
        console._lose(OSError(errno.EBADF, "it is closed"))
    else:
        console = Console(stream, program, then)
        console.old = stream
    sys.stdout = console
    return console


def _fileno(stream):
    try:
        return stream.fileno()
    except (OSError, ValueError, AttributeError):     # pytest's capture, a StringIO: no descriptor
        return None


def restore(console):
    if sys.stdout is console:
        sys.stdout = console.old


def quiet_pipe():
    """After a BrokenPipeError: what is left to write goes to /dev/null, not to the exit."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def say(program, message):
    """One line on standard error, PROGRAM: MESSAGE (lost quietly if stderr is unwritable)."""
    try:
        print(f"{program}: {message}", file=sys.stderr, flush=True)
    except (OSError, ValueError, AttributeError):
        pass


@contextlib.contextmanager
def warnings_once():
    """While inside, each of store.warn's warnings is said once: a command that reads one
    file in several sets (verdicts: the development and held-out sets share folders) names
    a bad file once, not once a read."""
    said, warn = set(), store.warn

    def once(message):
        if message not in said:
            said.add(message)
            warn(message)
    store.warn = once
    try:
        yield
    finally:
        store.warn = warn


def command(main, argv, program):
    """run(main, argv, program) for a command whose errors config.fail reports: they speak
    as `program` meanwhile (config.set_program), and as before after."""
    from machinery import config
    old = config.set_program(program)
    try:
        return run(main, sys.argv[1:] if argv is None else argv, program)
    finally:
        config.set_program(old)


def run(main, argv=None, program="run.py", then=GOING_ON, once=True):
    """main(argv) with a Console on standard output; returns the exit status (see the
    module docstring).  A main may return a status or raise SystemExit (argparse and
    config.fail do, with 2; --help with 0): raised again after the output is flushed, as
    SystemExit(1) when the output was lost.  once: each warning said once (warnings_once)."""
    console, stop = install(program, then), None
    try:
        with warnings_once() if once else contextlib.nullcontext():
            try:
                status = main(argv)
            except SystemExit as exc:
                stop, status = exc, exc.code
        sys.stdout.flush()
    except KeyboardInterrupt:
        say(program, "interrupted")
        return 130
    except BrokenPipeError:               # e.g. ... | head -1: stop quietly, as cat would
        quiet_pipe()
        return 141
    finally:
        restore(console)
    if console.lost is not None and status in (0, None):
        status, stop = 1, stop and SystemExit(1)
    if stop is not None:
        raise stop
    return status


def library(name, what):
    """The one line of a module that is no command, run as `python -m NAME`: exit 2."""
    say(f"python -m {name}", f"error: this module is a library, not a command: {what}")
    sys.exit(2)
