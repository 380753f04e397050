"""Real faults, injected here: a worker killed, the parent terminated or killed, result and
cache files truncated or garbled, settings changed before a resume, a diverged return."""
import glob
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import envs_nav
from machinery import config
from machinery import preflight
from machinery import experiment
from machinery import store
from reproduce.reading import tables
from conftest import subprocess_cli

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = ["--generations", "5", "--pretrain-generations", "5", "--horizon", "20"]
LONG = ["--generations", "100000", "--pretrain-generations", "3", "--horizon", "20"]




def _ctrl_c_as_a_terminal_gives_it():
    """A shell's background job (CI's may be one) starts with SIGINT ignored, and Python then
    keeps ignoring it; a run started from a terminal has it, as these tests assume."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def start():
    """Start run.py with these arguments; whatever happens, kill it and its children at the end."""
    started = []

    def start(*args):
        started.append(subprocess.Popen([sys.executable, "run.py", *args], cwd=ROOT, text=True,
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        preexec_fn=_ctrl_c_as_a_terminal_gives_it))
        return started[-1]
    yield start
    for p in started:
        for child in children(p.pid):
            os.kill(child, signal.SIGKILL)
        p.kill()
        p.communicate()


def children(pid):
    """The pids of the processes whose parent is `pid` (from /proc)."""
    out = []
    for stat in glob.glob("/proc/[0-9]*/stat"):
        try:
            with open(stat) as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.split("/")[2]))
    return out


def alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def wait_for(condition, seconds):
    end = time.time() + seconds
    while time.time() < end:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def pretrained(out):
    """The pre-trained theta* cached under the output folder `out` (a run's, or a protocol's
    jobs'): what a run writes when its pre-training is done and its adaptation begins."""
    return glob.glob(os.path.join(out, "**", "pretrain-case*-" + "[0-9a-f]" * 16 + ".npz"), recursive=True)


def started_pool(p, n, out):
    """Wait until the run `p` (writing to `out`) has n pool processes and has begun adapting
    (its pre-training cached); their pids."""
    assert wait_for(lambda: len(children(p.pid)) >= n, 60), "the pool did not start"
    assert wait_for(lambda: pretrained(out), 60), "the pre-training did not finish"
    time.sleep(0.1)
    return children(p.pid)


# ---------------------------------------------------------------- processes
@pytest.mark.parametrize("protocol", [False, True])
def test_a_killed_worker_ends_the_run_with_a_message(tmp_path, protocol, start):
    args = (["--runs", "3", "--case", "1", "--metric", "ca"] if protocol
            else ["--case", "1", "--metric", "ca"])
    p = start(*args, *LONG, "--workers", "2", "--out", str(tmp_path))
    worker = started_pool(p, 1, tmp_path)[0]
    os.kill(worker, signal.SIGKILL)                     # as the out-of-memory killer would
    t = time.time()
    _, err = p.communicate(timeout=10)
    assert time.time() - t < 10
    assert p.returncode == 1
    assert "WorkerDied" in err and f"worker process {worker} died (killed by SIGKILL" in err, err
    assert err.count("\n") <= 2


@pytest.mark.parametrize("protocol", [False, True])
def test_sigterm_stops_cleanly_and_leaves_no_process(tmp_path, protocol, start):
    args = (["--runs", "3", "--case", "1", "--metric", "ca"] if protocol
            else ["--case", "1", "--metric", "ca"])
    p = start(*args, *LONG, "--workers", "2", "--out", str(tmp_path))
    workers = started_pool(p, 1, tmp_path)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=10)
    assert p.returncode == 143 and "terminated: finished results are saved" in err, err
    assert wait_for(lambda: not any(alive(w) for w in workers), 5)


def test_workers_do_not_outlive_a_killed_parent(tmp_path, start):
    p = start("--runs", "3", "--case", "1", "--metric", "ca", *LONG, "--workers", "2",
              "--out", str(tmp_path))
    workers = started_pool(p, 2, tmp_path)
    p.kill()
    p.communicate(timeout=10)
    assert wait_for(lambda: not any(alive(w) for w in workers), 5)
    assert not glob.glob(str(tmp_path / "protocol" / "case1" / "*.json"))


# ---------------------------------------------------------------- files
def test_a_truncated_result_and_a_garbled_cache_are_set_aside_and_recomputed(tmp_path, run_py):
    out = str(tmp_path)
    assert run_py("--case", "1", "--metric", "all", *TINY, "--out", out, "--workers", "1").returncode == 0
    result = os.path.join(out, "case1_qu_change1_seed0.json")
    good = json.load(open(result))
    with open(result, "r+") as fh:
        fh.truncate(os.path.getsize(result) // 2)
    cache = glob.glob(os.path.join(out, "cache", "*.npz"))[0]
    data = bytearray(open(cache, "rb").read())
    data[len(data) // 2] ^= 0xFF
    open(cache, "wb").write(bytes(data))
    p = run_py("--case", "1", "--metric", "all", *TINY, "--out", out, "--workers", "1", "--resume")
    assert p.returncode == 0, p.stderr
    assert f"{result} cannot be read" in p.stderr and f"{cache} cannot be read" in p.stderr
    assert os.path.exists(result + ".unreadable") and os.path.exists(cache + ".unreadable")
    assert json.load(open(result))["returns"] == good["returns"]        # recomputed, the same
    assert "IW-IES-Qu" in p.stdout and "FS " in p.stdout                  # the table from disk


def test_tables_name_and_skip_an_unreadable_file(tmp_path, run_py, capsys):
    assert run_py("--case", "1", "--metric", "ca", *TINY, "--out", str(tmp_path), "--workers", "1").returncode == 0
    with open(tmp_path / "case1_qu_change1_seed3.json", "w") as fh:
        fh.write("{\"metric\": \"qu\", \"ret")
    capsys.readouterr()
    assert tables.main([str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    assert "| CA |" in out and "case1_qu_change1_seed3.json cannot be read" in err and "Traceback" not in err


def test_a_resume_with_other_settings_stops_and_names_what_differs(tmp_path, run_py):
    out = str(tmp_path)
    assert run_py("--case", "1", "--metric", "ca", *TINY, "--out", out, "--workers", "1").returncode == 0
    p = run_py("--case", "1", "--metric", "ca", *TINY, "--horizon", "30", "--out", out, "--resume")
    assert p.returncode == 2 and p.stderr.count("\n") == 1
    assert "case1_ca_change1_seed0.json (horizon: 20 -> 30)" in p.stderr


def test_the_protocol_recomputes_results_of_other_settings(tmp_path, run_py):
    proto = ["--runs", "2", "--seeds", "1", "--case", "1", "--metric", "ca", "--out", str(tmp_path), "--workers", "1"]
    assert run_py(*proto, *TINY).returncode == 0
    files = sorted(glob.glob(str(tmp_path / "protocol" / "case1" / "*.json")))
    assert len(files) == 2
    p = run_py(*proto, *TINY, "--generations", "8")
    assert p.returncode == 0 and "2 jobs, 0 already done" in p.stdout, p.stdout
    assert all(len(json.load(open(f))["returns"]) == 8 for f in files)
    assert all(os.path.exists(f + ".stale") for f in files)              # the old ones kept aside
    assert run_py(*proto, *TINY, "--generations", "8").stdout.count("2 already done") == 1


def test_curves_are_drawn_from_every_result_on_disk(tmp_path, run_py):
    import matplotlib.image
    out = str(tmp_path)
    assert run_py("--case", "1", "--metric", "all", *TINY, "--out", out, "--workers", "1").returncode == 0
    os.remove(os.path.join(out, "case1_fs_change1_seed0.json"))
    cfg = config.parse_config(["--case", "1", "--metric", "all", *TINY, "--out", out, "--resume"])
    table, saved = experiment.run(cfg, log=lambda m: None)
    assert list(table) == ["fs", "ca", "n", "qu", "mix"]                  # FS recomputed, all drawn
    assert matplotlib.image.imread(saved[-1]).shape[0] > 100


class _Diverging(envs_nav.GoalNav):
    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, (float("nan") if self.t >= 3 else reward), terminated, truncated, info


def _diverging(horizon):
    return lambda: _Diverging(horizon=horizon)


def test_a_diverged_return_is_strict_json_and_counted_in_tables(tmp_path, monkeypatch):
    monkeypatch.setattr(experiment, "env_factory", lambda case, horizon, *rest: _diverging(horizon))
    cfg = config.parse_config(["--case", "1", "--metric", "ca", *TINY, "--out", str(tmp_path),
                                   "--workers", "1"])
    with pytest.warns(RuntimeWarning, match="non-finite"):
        experiment.run(cfg, log=lambda m: None)
    text = open(tmp_path / "case1_ca_change1_seed0.json").read()
    assert "NaN" not in text and "Infinity" not in text
    r = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    assert r["average_return"] is None and r["returns"][0] is None
    assert "diverged (1)" in tables.paper_table(4, {"1": str(tmp_path)})
    assert "diverged (1)" in tables.markdown([str(tmp_path)])
    assert store.finite({"a": [1.0, float("-inf"), np.float64("nan")], "b": 2}) == {"a": [1.0, None, None], "b": 2}


# ---------------------------------------------------------------- input
@pytest.mark.parametrize("args, says", [
    (["--figure", "3", "--table", "4"], "--table and --figure"),
    (["--table", "4", "--case", "1"], "--case does not apply to --table 4"),
    (["--table", "3", "--metric", "qu"], "--metric does not apply to --table 3"),
    (["--quick"], "--quick does not apply to a single run"),
    (["--runs", "2", "--seed", "4"], "--seed does not apply to --runs/--seeds"),
    (["--universal-seed", "-1", "--baseline", "robust"], "--universal-seed must be in 0 .. 2**63 - 1"),
    (["--universal-seed", "3"], "--universal-seed applies only with --baseline"),
    (["--seed", str(2 ** 70)], "--seed must be in 0 .. 2**63 - 1"),
    (["--seed", str(2 ** 64)], "--seed must be in"),
    (["--pop", "1000000"], "need about"),
    (["--changes", "100000000"], "need about"),
    (["--out", "/proc/iwies"], "--out /proc/iwies: cannot write there"),
    (["--cache", "/proc/iwies"], "--cache /proc/iwies: cannot write there"),
    (["--delta-rho-n", "0.1"], "applies only with --schedule paper"),
])
def test_flags_that_cannot_work_are_one_line_and_exit_2(args, says, tmp_path, run_py):
    cannot_work(run_py(*args, *(["--out", str(tmp_path / "o")] if "--out" not in args else [])), says)


def cannot_work(p, says):
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and says in p.stderr, p.stderr
    assert p.stdout == ""


def test_a_flag_that_cannot_work_on_the_real_command_line(tmp_path):
    """The cases above run run.main in the test's process; this one, python run.py itself."""
    cannot_work(subprocess_cli("--pop", "1000000", "--out", str(tmp_path / "o"), timeout=30), "need about")


def test_an_out_that_cannot_be_a_directory_or_is_too_long_is_refused_at_once(tmp_path, capsys):
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling")
    os.symlink("loop", tmp_path / "loop")
    (tmp_path / "file").write_text("")
    deep = str(tmp_path)                      # 4041 characters, each component under 255
    while len(deep) < 4041 - 201:
        deep = os.path.join(deep, "d" * 200)
    deep = os.path.join(deep, "e" * (4041 - len(deep) - 1))
    assert len(deep) == 4041
    for out, says in [(tmp_path / "dangling", f"{tmp_path / 'dangling'} is a symbolic link to "
                                              f"{tmp_path / 'nowhere'}, which does not exist"),
                      (tmp_path / "dangling" / "sub", f"{tmp_path / 'dangling'} is a symbolic link to"),
                      (tmp_path / "loop", f"{tmp_path / 'loop'} is a loop of symbolic links"),
                      (tmp_path / "file" / "x", f"{tmp_path / 'file'} is a file, not a directory"),
                      (deep, "(4047 characters): cannot write there (File name too long: the run writes "
                             "paths of 4098 characters there)")]:
        cfg = config.parse_config(["--case", "1", "--metric", "ca", "--out", str(out)])    # no disk yet
        with pytest.raises(SystemExit) as stop:
            preflight.check(cfg)
        err = capsys.readouterr().err
        assert stop.value.code == 2 and err.count("\n") == 1 and err.startswith("run.py: error: --out ")
        assert says in err and "File exists" not in err, err
    assert not glob.glob(str(tmp_path / "**" / ".check*"), recursive=True)     # the probes removed
    assert sorted(os.listdir(tmp_path)) == ["dangling", "file", "loop"]        # nothing made: not deep's folders
    assert preflight.longest_paths(config.parse_config(["--case", "1", "--metric", "ca", "--out", str(tmp_path)])) == \
        ([(len("case1_ca_change1_seed0.json.unreadable.99"),)],
         [(len("pretrain-case1-0123456789abcdef.npz.tmp4194304.npz"),)])


def test_pool_ray_without_ray_says_how_to_install(tmp_path):
    pytest.importorskip("importlib").util.find_spec("ray") is None or pytest.skip("Ray is installed")
    p = subprocess_cli("--pool", "ray", "--out", str(tmp_path), timeout=30)
    assert p.returncode == 2 and "pip install -r requirements-ray.txt" in p.stderr


def test_protocol_workers_are_capped_at_the_cores():
    cfg = config.parse_config(["--table", "4", "--quick", "--workers", "500"])
    assert cfg.workers == (os.cpu_count() or 1)


def test_a_closed_pipe_ends_quietly(tmp_path):
    p = subprocess.run(f"{sys.executable} run.py --case 1 --metric ca {' '.join(TINY)} --workers 1 "
                       f"--out {tmp_path} | head -1", shell=True, cwd=ROOT, capture_output=True, text=True,
                       timeout=60)
    assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr, p.stderr


def test_ctrl_c_keeps_the_finished_changes_and_draws_their_curve(tmp_path, start):
    p = start("--case", "1", "--metric", "ca", "--changes", "100", "--generations", "20",
              "--pretrain-generations", "3", "--horizon", "20", "--workers", "1", "--out", str(tmp_path),
              "--log-every", "1000000")
    first = tmp_path / "case1_ca_change1_seed0.json"
    assert wait_for(first.exists, 100)
    p.send_signal(signal.SIGINT)
    t = time.time()
    _, err = p.communicate(timeout=60)
    print(f"stopped {time.time() - t:.1f} s after SIGINT")
    assert p.returncode == 130 and "interrupted: finished results are saved" in err
    assert (tmp_path / "case1_ca_seed0.png").stat().st_size > 1000
    assert not (tmp_path / "case1_ca_change100_seed0.json").exists()
