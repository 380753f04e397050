"""What several test modules share, so that the suite does expensive work once:

- `committed_json(path)`: a committed results file (under results/), parsed once a session;
  `results.read(path, repair=False)` of such a file (what every table, claim and the summary
  after a run read the committed sets with) parses it once too and checks it once per name
  (the committed files do not change while the suite runs; any other file is read as always).
- `in_process(*args)` and the fixture `run_py`: run.py's `main(argv)` in this process, its
  exit status and output as a subprocess's would be (for checks that do not need a fresh
  process: bad arguments, what a run writes and prints); a test of signals, killed workers,
  pipes or standard output starts the real command (`subprocess_cli`).
- `ray_session`: one Ray for the tests on a Ray pool, which run last.
"""
import contextlib
import io
import json
import os
import signal
import stat
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "results") + os.sep

_parsed = {}          # (realpath, size, mtime_ns) -> parsed JSON, or the exception parsing raised
_checked = {}         # (path as given, signature) -> results.check's verdict


def _signature(path):
    """(realpath, size, mtime_ns) of a committed regular file, else None (read as always)."""
    real = os.path.realpath(path)
    if not real.startswith(RESULTS):
        return None
    try:
        st = os.stat(real)
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode):
        return None
    return real, st.st_size, st.st_mtime_ns


def committed_json(path):
    """The committed results file `path` parsed as results.read parses it (strict JSON: no
    NaN), once a session; raises what parsing raises."""
    from machinery import results
    sig = _signature(path) or (path, None, None)       # no committed file: parsed, not kept
    if sig not in _parsed:
        try:
            with open(path) as fh:
                _parsed[sig] = json.load(fh, parse_constant=results._strict)
        except (OSError, ValueError, RecursionError) as exc:
            _parsed[sig] = exc
    parsed = _parsed[sig] if sig[1] is not None else _parsed.pop(sig)
    if isinstance(parsed, Exception):
        raise parsed
    return parsed


@pytest.fixture(autouse=True, scope="session")
def committed_files_read_once():
    from machinery import results
    real_read = results.read

    def read(file, repair=True):
        sig = None if repair else _signature(file)
        if sig is None:
            return real_read(file, repair)
        try:
            r = committed_json(file)
        except (OSError, ValueError, RecursionError):
            return real_read(file, repair)          # its warning, as always
        key = (file, sig)
        if key not in _checked:
            _checked[key] = results.check(r, file)
        return r if _checked[key] is None else real_read(file, repair)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(results, "read", read)
        yield


class Ran:
    """What a finished command gave: returncode, stdout, stderr (as subprocess.run's)."""

    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


@pytest.fixture(autouse=True)
def signal_handlers_restored():
    """A test that calls run.main (or another command's main) in this process leaves its
    SIGTERM handler behind (raise KeyboardInterrupt): every test starts with the handlers
    the one before it found, so one test's handler cannot end another's test process."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)


def exit_status(code):
    """The exit status of a SystemExit(code), as the interpreter gives it."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


def in_process(*args):
    """run.py ARGS in this process, from the repository root as the tests' subprocesses:
    Ran(its exit status, what it printed on standard output and error)."""
    import run
    out, err, cwd = io.StringIO(), io.StringIO(), os.getcwd()
    term = signal.getsignal(signal.SIGTERM)
    try:
        os.chdir(ROOT)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = run.main([str(a) for a in args])
            except SystemExit as stop:
                status = exit_status(stop.code)
    finally:
        signal.signal(signal.SIGTERM, term)        # run.py's handler is its process's only
        os.chdir(cwd)
    return Ran(status, out.getvalue(), err.getvalue())


@pytest.fixture
def run_py():
    """cli(*args): in_process(*args) (timeout, as subprocess.run's, is not needed here)."""
    def cli(*args, timeout=None):
        return in_process(*args)
    return cli


def subprocess_cli(*args, timeout=120):
    """The real command line: python run.py ARGS in a fresh interpreter (the one running the tests)."""
    return subprocess.run([sys.executable, "run.py", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


# Tests that read the committed results sets through results.read (parsed once a session,
# above) and reproduce.reading.verdicts (its claims computed once a process): under
# pytest-xdist one worker runs them all, so the sets are parsed and judged once, not twice.
COMMITTED = ("test_store.py::test_every_committed_results_file_is_accepted",
             "test_verdicts.py::test_the_committed_verdicts_are_what_claims_prints",
             "test_verdicts.py::test_the_report_table_has_a_row_per_claim_and_the_readme_a_line_per_set",
             "test_escape.py::test_the_committed_escape_files_stay_readable")


def pytest_collection_modifyitems(items):
    """The tests on a Ray pool run last, on one Ray started once (ray_session): no pool is
    forked from this process while Ray's threads run in it.  Under pytest-xdist they are
    one group (--dist loadgroup, pytest.ini), so one worker starts Ray for both; the
    COMMITTED tests are another group."""
    for item in items:
        if "ray_session" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("ray"))
        elif item.nodeid.split("/")[-1] in COMMITTED:
            item.add_marker(pytest.mark.xdist_group("committed"))
    items.sort(key=lambda item: "ray_session" in getattr(item, "fixturenames", ()))


@pytest.fixture(scope="session")
def ray_session():
    """Ray, if installed (else the test is skipped): pool.ray_pool starts it on first use, as
    in a run, and it is shut down after the last test."""
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install -r requirements-ray.txt)")
    yield ray
    if ray.is_initialized():
        ray.shutdown()
