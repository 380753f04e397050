"""What several test modules share, so that the suite does expensive work once:

- `committed_json(path)`: a committed results file (under results/), parsed once a session;
  `results.read(path, repair=False)` of such a file (what every table, claim and the summary
  after a run read the committed sets with) parses it once too and checks it once per name
  (the committed files do not change while the suite runs; any other file is read as always).
- `run_py`: run.py's `main(argv)` in this process, its exit status and output as a
  subprocess's would be (for checks that do not need a fresh process: bad arguments, what a
  run writes and prints); a test of signals, killed workers or pipes starts the real command.
- `tiny_cache(case, *args)`: the cache folder of one tiny pre-training per case and settings,
  made once a session and copied to each test that uses it (a test may write to its copy).
"""
import json
import os
import shutil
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
    sig = _signature(path)
    assert sig is not None, f"{path} is no committed file"
    if sig not in _parsed:
        try:
            with open(path) as fh:
                _parsed[sig] = json.load(fh, parse_constant=results._strict)
        except (OSError, ValueError, RecursionError) as exc:
            _parsed[sig] = exc
    if isinstance(_parsed[sig], Exception):
        raise _parsed[sig]
    return _parsed[sig]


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


def exit_status(code):
    """The exit status of a SystemExit(code), as the interpreter gives it."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


@pytest.fixture
def run_py(capsys, monkeypatch):
    """cli(*args): run.py ARGS in this process (from the repository root, as the tests'
    subprocesses), returning Ran(returncode, stdout, stderr) of this call only."""
    import run
    monkeypatch.chdir(ROOT)

    def cli(*args, timeout=None):
        capsys.readouterr()
        term = signal.getsignal(signal.SIGTERM)
        try:
            try:
                status = run.main([str(a) for a in args])
            except SystemExit as stop:
                status = exit_status(stop.code)
        finally:
            signal.signal(signal.SIGTERM, term)        # run.py's handler is its process's only
        out, err = capsys.readouterr()
        return Ran(status, out, err)
    return cli


def subprocess_cli(*args, timeout=120):
    """The real command line: python run.py ARGS in a fresh interpreter (the one running the tests)."""
    return subprocess.run([sys.executable, "run.py", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="session")
def _tiny_caches(tmp_path_factory):
    return tmp_path_factory.mktemp("tiny-caches"), {}


@pytest.fixture
def tiny_cache(_tiny_caches, tmp_path):
    """tiny_cache(*args) -> a folder of this test's own holding the pre-trained theta* (and
    universal policies) that `run.py ARGS` makes: computed once a session per ARGS (in this
    process), copied here.  ARGS: a run's flags but --out and --cache."""
    import run
    root, made = _tiny_caches

    def cache(*args):
        key = tuple(str(a) for a in args)
        if key not in made:
            out = root / f"run{len(made)}"
            status = run.main([*key, "--quiet", "--out", str(out), "--cache", str(out / "cache")])
            assert status == 0, key
            made[key] = out / "cache"
        mine = tmp_path / f"cache{len(list(tmp_path.glob('cache*')))}"
        shutil.copytree(made[key], mine)
        return mine
    return cache


def pytest_collection_modifyitems(items):
    """The tests on a Ray pool run last, on one Ray started once (ray_session): no pool is
    forked from this process while Ray's threads run in it."""
    items.sort(key=lambda item: "ray_session" in getattr(item, "fixturenames", ()))


@pytest.fixture(scope="session")
def ray_session():
    """Ray, if installed (else the test is skipped): pool.ray_pool starts it on first use, as
    in a run, and it is shut down after the last test."""
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install -r requirements-ray.txt)")
    yield ray
    if ray.is_initialized():
        ray.shutdown()
