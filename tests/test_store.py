"""store.py and what reads or writes through it: one reader that checks a results file
against its format and sets a bad one aside with the reason (the resume included), every
committed results file accepted, writes that clean up and name the file when they fail
(a full disk, `ulimit -f`, a full standard output), and no absolute path in a results file."""
import errno
import glob
import json
import os
import resource
import subprocess
import sys

import pytest

from machinery import config
from machinery import experiment
from machinery import results
from machinery import store
from conftest import committed_json, in_process

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = ["--generations", "5", "--pretrain-generations", "5", "--horizon", "20", "--workers", "1"]
# issue 22, finding 1: a run whose every adapted generation diverges (lr 1e300)
DIVERGING = ["--case", "1", "--metric", "mix", "--lr", "1e300", *TINY]


def cli(*args, **kw):
    return subprocess.run([sys.executable, "run.py", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=180, **kw)


@pytest.fixture(scope="module")
def diverged(tmp_path_factory):
    """The output folder of the diverging run (CA and -Mix, one change each)."""
    out = tmp_path_factory.mktemp("diverged")
    p = in_process(*DIVERGING, "--out", str(out))
    assert p.returncode == 0, p.stderr
    return out


def _good():
    """A results file as experiment.run writes it (format 2), numbers made up."""
    returns = [-10.0, -9.0, -8.5, -8.0, -7.5]
    return dict(format=2, case="1", metric="qu", seed=3, change=1, discrepancy=False,
                settings=dict(case="1", discrepancy=False, seed=3, generations=5, horizon=20),
                config=dict(case="1", seed=3, generations=5, out=".", cache=None),
                tasks=[[0.1, 0.2], [0.3, 0.4]], returns=returns, average_return=sum(returns) / 5,
                final_return=-7.5, seconds=1.5, population={})


# ---------------------------------------------------------------- the format
BAD = {   # what is changed -> what the reason says
    "no returns": (lambda r: r.pop("returns"), "it has no 'returns'"),
    "settings a string": (lambda r: r.update(settings="x"), "its settings 'x' is not an object"),
    "too few returns": (lambda r: r.update(returns=r["returns"][:4], average_return=-8.875,
                                           final_return=-8.0), "it has 4 returns, its settings 5 generations"),
    "empty returns": (lambda r: r.update(returns=[]), "it has 0 returns"),
    "a return a string": (lambda r: r["returns"].__setitem__(2, "-8"), "is not a list of numbers"),
    "unknown metric": (lambda r: r.update(metric="bogus"), "metric 'bogus' is none of"),
    "unknown case": (lambda r: r.update(case="9"), "case '9' is none of"),
    "a string seed": (lambda r: r.update(seed="3"), "seed '3' is not an integer >= 0"),
    "a true seed": (lambda r: r.update(seed=True), "seed True is not an integer"),
    "change 0": (lambda r: r.update(change=0), "change 0 is not an integer >= 1"),
    "average inconsistent": (lambda r: r.update(average_return=-5.0), "average_return -5.0 is not the mean"),
    "average a string": (lambda r: r.update(average_return="-8.6"), "average_return '-8.6' is not the mean"),
    "average of a diverged run": (lambda r: r["returns"].__setitem__(1, None),
                                  "average_return -8.6 is not the mean of its returns (null: one diverged)"),
    "final return not the last": (lambda r: r.update(final_return=-9.0), "final_return -9.0 is not its last"),
    "settings of another seed": (lambda r: r["settings"].update(seed=4), "its settings say seed 4, the file 3"),
    "a newer format": (lambda r: r.update(format=4), "format 4 is not one this code reads"),
    "format 2 without settings": (lambda r: r.pop("settings"), "it is format 2 but has no settings"),
    "no generations": (lambda r: r["settings"].pop("generations"), "give no number of generations"),
    "negative seconds": (lambda r: r.update(seconds=-1.0), "seconds -1.0 is not a number >= 0"),
}


@pytest.mark.parametrize("what", list(BAD))
def test_a_results_file_that_parses_but_is_wrong_is_named_with_the_reason(what):
    r = _good()
    change, says = BAD[what]
    change(r)
    reason = results.check(r)
    assert reason is not None and says in reason, reason


def test_what_run_writes_is_accepted_and_so_are_the_older_formats():
    assert results.check(_good()) is None
    diverged = _good()
    diverged["returns"][-1] = None
    diverged.update(average_return=None, final_return=None)
    assert results.check(diverged) is None
    old = _good()                            # format 1: no format, no settings, no population
    for key in ("format", "settings", "population", "discrepancy"):
        old.pop(key)
    assert results.check(old) is None
    old["config"]["generations"] = 4
    assert "its config 4 generations" in results.check(old)


def test_a_format_3_file_carries_a_digest_and_an_edited_one_is_refused():
    """results.record signs identity, settings, tasks and returns: an edit that keeps the
    file consistent (a return and the average with it, a setting, a task) fails the digest."""
    cfg = config.parse_config(["--case", "1", "--metric", "ca", "--generations", "5", "--seed", "3"])
    r = results.record(cfg, "ca", 1, [[0.1, 0.2], [0.3, 0.4]], [-10.0, -9.0, -8.5, -8.0, -7.5], 1.5, {}, {})
    assert r["format"] == 3 and results.check(r) is None
    assert results.check(json.loads(json.dumps(r))) is None         # as read back from disk
    edits = [lambda x: x.update(returns=[-10.0, -9.0, -8.5, -8.0, -2.5], average_return=-7.6, final_return=-2.5),
             lambda x: x["settings"].update(horizon=50), lambda x: x["tasks"][1].__setitem__(0, 0.35),
             lambda x: x.update(digest="0" * 16), lambda x: x.pop("digest")]
    for edit in edits:
        bad = json.loads(json.dumps(r))
        edit(bad)
        assert "its digest is not that of its numbers" in results.check(bad)


def test_a_file_named_for_another_method_change_or_seed_is_refused():
    r = _good()
    assert results.check(r, "/x/case1_qu_change1_seed3.json") is None
    assert results.check(r, "/x/case1_ca_change1_seed3.json") == "its name says metric ca, its contents qu"
    assert "its name says seed 4" in results.check(r, "case1_qu_change1_seed4.json")
    assert "its name says case 1-disc" in results.check(r, "case1-disc_qu_change1_seed3.json")
    assert results.check(r, "anything.json") is None                 # not a results name


def test_every_committed_results_file_is_accepted():
    paths = [p for p in glob.glob(os.path.join(ROOT, "results", "**", "case*.json"), recursive=True)
             if results.NAME_RE.fullmatch(os.path.basename(p))]
    if not paths:
        pytest.skip("no results/ in this checkout")
    bad = []
    for p in paths:                  # parsed once a session (conftest), checked here
        try:
            reason = results.check(committed_json(p), p)
        except (OSError, ValueError, RecursionError) as exc:
            reason = f"cannot be read ({type(exc).__name__}: {exc})"
        if reason:
            bad.append(f"{p}: {reason}")
    assert not bad, bad[:5]


def test_read_result_sets_a_bad_file_aside_or_only_names_it(tmp_path, capsys):
    path = tmp_path / "case1_qu_change1_seed3.json"
    r = _good()
    r["average_return"] = -1.0
    path.write_text(json.dumps(r))
    assert results.read(str(path), repair=False) is None and path.exists()
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path} is not a valid results file (average_return -1.0" in err
    assert err.rstrip().endswith("skipped")
    assert results.read(str(path)) is None and not path.exists()
    assert (tmp_path / "case1_qu_change1_seed3.json.unreadable").exists()
    assert "moved to" in capsys.readouterr().err
    path.write_text(json.dumps(_good()).replace("-7.5,", "NaN,", 1))         # not strict JSON
    assert results.read(str(path), repair=False) is None
    assert "NaN is not strict JSON" in capsys.readouterr().err
    path.write_text(json.dumps(_good()))
    assert results.read(str(path)) == _good()


# ---------------------------------------------------------------- the resume reads only through it
@pytest.mark.parametrize("what", ["no returns", "settings a string", "too few returns", "unknown metric",
                                  "average inconsistent", "unknown case"])
def test_the_resume_sets_a_wrong_file_aside_and_recomputes_it(what, diverged, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    name = "case1_mix_change1_seed0.json"
    r = json.load(open(diverged / name))
    r["returns"] = [-3.0, -2.0, -1.0, -1.0, -1.0]                # a well-formed file, then one fault
    r["average_return"], r["final_return"] = -1.6, -1.0
    BAD[what][0](r)
    (out / name).write_text(json.dumps(r))
    cfg = config.parse_config(DIVERGING + ["--out", str(out), "--resume"])
    assert experiment.on_disk(cfg, ("mix",)) == {}
    assert experiment.missing(cfg, ("ca", "mix")) == ("ca", "mix")
    err = capsys.readouterr().err
    assert f"{out / name} is not a valid results file ({BAD[what][1]}" in err and "moved to" in err
    assert (out / (name + ".unreadable")).exists() and not (out / name).exists()


def test_a_diverged_run_is_a_valid_file_that_the_resume_keeps(diverged, tmp_path):
    """Finding 1's run: its files pass the reader; a --resume reuses them and recomputes
    only the one whose returns are gone (finding 5), with a one-line warning."""
    out = tmp_path / "out"
    out.mkdir()
    for name in ("case1_ca_change1_seed0.json", "case1_mix_change1_seed0.json"):
        r = json.load(open(diverged / name))
        assert results.check(r, name) is None
        assert r["average_return"] is None and r["returns"][-1] is None
        if name.startswith("case1_ca"):
            r.pop("returns")
        store.write_json(str(out / name), r)
    os.symlink(diverged / "cache", out / "cache")
    kept = os.path.getmtime(out / "case1_mix_change1_seed0.json")
    p = in_process(*DIVERGING, "--out", str(out), "--resume", "--quiet")
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    assert f"{out / 'case1_ca_change1_seed0.json'} is not a valid results file (it has no 'returns')" in p.stderr
    assert os.path.getmtime(out / "case1_mix_change1_seed0.json") == kept        # reused
    assert results.check(json.load(open(out / "case1_ca_change1_seed0.json"))) is None
    assert "IW-IES-Mix" in p.stdout and "CA" in p.stdout


# ---------------------------------------------------------------- no absolute paths
def test_results_files_record_out_and_cache_relative_to_the_output_folder(diverged, tmp_path):
    text = (diverged / "case1_mix_change1_seed0.json").read_text()
    assert str(diverged) not in text and ROOT not in text
    assert json.loads(text)["config"]["out"] == "." and json.loads(text)["config"]["cache"] is None
    job = config.parse_config(["--out", str(tmp_path / "protocol" / "case1"), "--cache",
                               str(tmp_path / "protocol" / "cache")])           # as a protocol job's
    recorded = experiment.recorded_config(job)
    assert recorded["out"] == "." and recorded["cache"] == os.path.join("..", "cache")
    assert job.out.startswith(str(tmp_path))                                  # the run's own, unchanged


# ---------------------------------------------------------------- writes that fail
def _no_temporary(directory):
    return [p for p in os.listdir(directory) if ".tmp" in p] == []


def test_a_failed_write_removes_its_temporary_file_and_names_the_file(tmp_path, monkeypatch):
    path = str(tmp_path / "r.json")

    def full(src, dst):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    monkeypatch.setattr(store.os, "replace", full)
    with pytest.raises(store.WriteError) as caught:
        store.write_json(path, {"a": 1})
    assert str(caught.value) == f"cannot write {path}: No space left on device"
    assert isinstance(caught.value, OSError) and caught.value.errno == errno.ENOSPC
    assert os.listdir(tmp_path) == []
    monkeypatch.undo()

    class Figure:                            # writes half a PNG, then the disk is full
        def savefig(self, name, **kw):
            open(name, "wb").write(b"\x89PNG half")
            raise OSError(errno.ENOSPC, "No space left on device")
    with pytest.raises(store.WriteError, match="cannot write .*c.png: No space left"):
        store.save_figure(Figure(), str(tmp_path / "c.png"), dpi=50)

    class Interrupted:
        def savefig(self, name, **kw):
            open(name, "wb").write(b"\x89PNG half")
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        store.save_figure(Interrupted(), str(tmp_path / "c.png"))
    assert os.listdir(tmp_path) == []

    def savez(name, **arrays):
        open(name, "wb").write(b"PK half")
        raise OSError(errno.EFBIG, "File too large")
    monkeypatch.setattr(store.np, "savez", savez)
    with pytest.raises(store.WriteError, match="pretrain-.*npz: File too large"):
        store.cached(str(tmp_path / "cache"), "pretrain", {"k": 1}, lambda: {"x": store.np.zeros(3)},
                     lambda m: None, "x")
    assert os.listdir(tmp_path / "cache") == []


def test_save_figure_writes_a_png_atomically(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [1, 0])
    store.save_figure(fig, str(tmp_path / "a.png"), dpi=40)
    plt.close(fig)
    assert matplotlib.image.imread(str(tmp_path / "a.png")).shape[:2] == (80, 80)
    assert os.listdir(tmp_path) == ["a.png"]


def _file_size_limit(limit):
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def test_a_file_size_limit_ends_the_run_with_one_line_and_no_temporary_file(tmp_path):
    # 64 KiB: the results files fit, the 140 KB pre-trained theta* does not (ulimit -f 64)
    p = cli("--case", "1", "--metric", "ca", *TINY, "--out", str(tmp_path), preexec_fn=_file_size_limit(64 * 1024))
    cache = glob.glob(str(tmp_path / "cache" / "*"))
    assert p.returncode == 1 and p.stderr.count("\n") == 1, p.stderr
    assert p.stderr.startswith(f"run.py: cannot write {tmp_path / 'cache' / 'pretrain-case1-'}")
    assert p.stderr.rstrip().endswith(".npz: File too large") and cache == []


def test_a_full_standard_output_does_not_stop_the_run(tmp_path):
    with open("/dev/full", "w") as full:
        p = subprocess.run([sys.executable, "run.py", "--case", "1", "--metric", "ca", *TINY, "--out", str(tmp_path)],
                           cwd=ROOT, stdout=full, stderr=subprocess.PIPE, text=True, timeout=180)
    assert p.returncode == 1 and p.stderr.count("\n") == 1, p.stderr
    assert "run.py: warning: cannot write to standard output (No space left on device)" in p.stderr
    assert results.read(str(tmp_path / "case1_ca_change1_seed0.json"), repair=False) is not None
    assert (tmp_path / "case1_ca_seed0.png").exists() and _no_temporary(tmp_path)


def test_the_tests_grouped_to_read_the_committed_sets_once_exist():
    """conftest.COMMITTED names tests by module and function: a rename would drop one out
    of its group silently (slower, never wrong); this names it."""
    import importlib
    from conftest import COMMITTED
    for nodeid in COMMITTED:
        module, name = nodeid.split("::")
        assert hasattr(importlib.import_module(module.removesuffix(".py")), name), nodeid
