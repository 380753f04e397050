"""machinery/results.py, lock.py, store.cached: what a result is, who may write it, which
files are read (issue "One home for a result": D1, D5, D7, D8, D9)."""
import json
import os
import subprocess
import sys

import numpy as np

from conftest import in_process
from machinery import config, lock, results, store

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _record(tmp_path, lr=1e-3, seed=0):
    cfg = config.parse_config(["--case", "1", "--metric", "ca", "--generations", "3", "--lr", str(lr),
                               "--seed", str(seed), "--out", str(tmp_path)])
    return cfg, results.record(cfg, "ca", 1, [[0.1, 0.2], [0.3, 0.4]], [-3.0, -2.0, -1.0], 0.5, {}, {})


def test_the_name_is_spelled_once_and_read_back():
    name = results.name("1-disc", "so-cma", 3, 1002)
    m = results.NAME_RE.fullmatch(name)
    assert name == "case1-disc_so-cma_change3_seed1002.json" and m["case"] == "1-disc" and m["metric"] == "so-cma"
    assert results.curves_name("2", "all+baseline-robust", 4) == "case2_all+baseline-robust_seed4.png"


def test_a_file_of_other_settings_is_set_aside_as_stale_not_replaced(tmp_path, capsys):
    """D5: without --resume a run of other settings used to replace the earlier file."""
    path = str(tmp_path / "case1_ca_change1_seed0.json")
    _, first = _record(tmp_path, lr=1e-3)
    results.write(path, first)
    results.write(path, first)                                  # the same settings: replaced quietly
    assert not list(tmp_path.glob("*.stale*")) and capsys.readouterr().err == ""
    _, other = _record(tmp_path, lr=1e-2)
    results.write(path, other)
    err = capsys.readouterr().err
    assert "was made with other settings (lr: 0.001 -> 0.01)" in err and err.count("\n") == 1
    with open(path + ".stale") as fh:
        assert json.load(fh) == first
    assert results.read(path) == other


def test_a_fifo_a_directory_and_a_dangling_link_named_like_results_are_skipped(tmp_path, capsys):
    """D8: a FIFO named like a results file hung the readers; now none is opened."""
    fifo, folder, link = (str(tmp_path / results.name("1", m, 1, 0)) for m in ("ca", "qu", "mix"))
    os.mkfifo(fifo)
    os.mkdir(folder)
    os.symlink(str(tmp_path / "nowhere"), link)
    for path, what in ((fifo, "is a FIFO"), (folder, "is a directory"), (link, "symbolic link to nothing")):
        assert results.read(path) is None
        err = capsys.readouterr().err
        assert what in err and err.count("\n") == 1, err
        assert os.path.lexists(path)                            # named, left alone
    from reproduce.reading import resultset
    assert resultset.load(str(tmp_path)) == []
    _, r = _record(tmp_path)
    results.write(fifo, r)                                      # a run replaces the FIFO with its file
    assert results.read(fifo) == r


def test_two_runs_of_other_settings_on_one_folder_at_once_are_refused(tmp_path):
    """D1: two single runs of other settings on one --out both wrote, each over the other's."""
    out = str(tmp_path / "out")
    hold = ("import sys, time\nfrom machinery import lock\n"
            "lock.hold(sys.argv[1], {'ca': {'generations': 8}}, lock.RUN, lock.PER_METHOD, 'run')\n"
            "print('held', flush=True)\ntime.sleep(120)\n")
    holder = subprocess.Popen([sys.executable, "-c", hold, out], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    tiny = ["--pretrain-generations", "1", "--generations", "1", "--pop", "2", "--horizon", "5", "--workers", "1",
            "--quiet", "--out", out]
    try:
        assert holder.stdout.readline() == "held\n"
        p = in_process("--case", "1", "--metric", "ca", *tiny)              # run.py, in this process
        assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
        assert f"another run (pid {holder.pid}) is using it with other settings (" in p.stderr
        assert "ca generations: 8 -> 1;" in p.stderr
        assert not list(os.scandir(out)) or {e.name for e in os.scandir(out)} == {lock.RUN}
        p = in_process("--case", "1", "--metric", "qu", "--compare", "none", *tiny)
        assert p.returncode == 0, p.stderr                       # another method: no file in common
        assert os.path.exists(os.path.join(out, results.name("1", "qu", 1, 0)))
    finally:
        holder.kill()
        holder.wait()
    fd = lock.hold(out, {"ca": {"generations": 1}}, lock.RUN, lock.PER_METHOD, "run")   # no stale lock
    lock.release(out, fd)


def test_a_cache_of_the_wrong_shape_or_with_nan_is_set_aside_and_recomputed(tmp_path, capsys):
    """D7, D9: a cache under the right key with a misshapen theta made every rerun fail with
    'cannot reshape'; one holding NaN was used as measured."""
    key, calls = dict(case="1", seed=0), []

    def compute():
        calls.append(1)
        return dict(theta=np.arange(4.0), behaviour=np.zeros((3, 2)))
    shapes = dict(theta=(4,), behaviour=(3, 2))
    store.cached(str(tmp_path), "pretrain-case1", key, compute, print, "theta*", shapes)
    (path,) = tmp_path.glob("pretrain-case1-*.npz")
    for bad, says in ((np.arange(5.0), "its theta has shape (5,), not (4,)"),
                      (np.array([0.0, np.nan, 1.0, 2.0]), "its theta holds non-finite values")):
        np.savez(path, theta=bad, behaviour=np.zeros((3, 2)), key=json.dumps(key))
        z = store.cached(str(tmp_path), "pretrain-case1", key, compute, print, "theta*", shapes)
        assert np.array_equal(z["theta"], np.arange(4.0))
        assert says in capsys.readouterr().err
    assert len(calls) == 3 and len(list(tmp_path.glob("*.unreadable*"))) == 2
    store.cached(str(tmp_path), "pretrain-case1", key, compute, print, "theta*", shapes)
    assert len(calls) == 3                                      # the recomputed cache is used


def test_comparable_names_every_shared_setting_that_differs(tmp_path):
    _, a = _record(tmp_path, lr=1e-3, seed=0)
    _, b = _record(tmp_path, lr=1e-2, seed=5)
    assert results.comparable(a, a) == [] and results.comparable(a, b) == ["lr: 0.001 vs 0.01"]   # seeds aside
    assert results.comparable(a, b, only=results.ENVIRONMENT) == []
    assert "horizon" in results.ENVIRONMENT and "generations" not in results.ENVIRONMENT


def test_a_set_read_for_some_methods_parses_only_their_files():
    """resultset.load(methods=...): the files named for those methods only, the same
    results as reading every file and keeping theirs (run.py's summary reads two columns of
    a committed set of nine this way)."""
    from reproduce.reading import resultset
    d = os.path.join(ROOT, "results", "protocol", "case1")
    opened = []
    real = results.read
    try:
        results.read = lambda path, **kw: opened.append(path) or real(path, **kw)
        some = resultset.load(d, changes=range(10), seeds=3, methods=["qu", "ca"])
    finally:
        results.read = real
    every = resultset.load(d, changes=range(10), seeds=3, keep=lambda r: r["metric"] in ("qu", "ca"))
    assert some == every and len(some) == 60 and {r["metric"] for r in some} == {"qu", "ca"}
    assert len(opened) == len(set(opened)) and all(("_qu_" in p or "_ca_" in p) for p in opened)
