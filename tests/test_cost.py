"""cost.py's measured cost: sums of the protocol's own log lines and results files."""
import os
import subprocess
import sys

import pytest

from machinery import config, results
from reproduce.speed import cost

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _timed(folder, seed, seconds, **fields):
    """A results file of CA on Case I as run.py writes it, `seconds` of adaptation."""
    os.makedirs(folder, exist_ok=True)
    cfg = config.make(case="1", metric="ca", seed=seed, generations=2, **fields)
    results.write(results.path(folder, "1", "ca", 1, seed),
                  results.record(cfg, "ca", 1, [[0.0, 0.0], [0.1, 0.1]], [-1.0, -2.0], seconds, {}, {}))


def test_measured_cost_sums_jobs_per_column_and_wall_clock_per_session(tmp_path, capsys):
    for k, secs in enumerate((30.0, 50.0)):
        _timed(tmp_path / "case1", k, secs)
    (tmp_path / "table4.log").write_text(
        "== Table 4, 2026-12-14T00:00:00Z\n"
        "protocol: 3 jobs, 0 already done, results in x\n"
        "2026-12-14T00:10:00Z [1/3] case1 env-seed 0 seed 0: CA -20.00 (600 s)\n"
        "== Table 4, 2026-12-14T02:00:00Z\n"                     # a new session resumes
        "2026-12-14T02:30:00Z [1/2] case1 env-seed 1 seed 0: CA -20.00 (1200 s, about 0:20 left)\n"
        "2026-12-14T02:36:00Z [2/2] case2 env-seed 1 seed 0: CA -80.00 (1800 s)\n"
        "== Table 4 ended with exit code 0, 2026-12-14T03:00:00Z\n")
    cost.measured(str(tmp_path))
    out = capsys.readouterr().out
    # column 1: 600 + 1200 s = 0.5 h over 2 jobs; wall: 10 min + 60 min (to the 'ended' line)
    assert "| 4 | 1 | 2 | 0.50 | 900 s | 1.17 |" in out
    assert "| 4 | 2 | 1 | 0.50 | 1800 s | |" in out
    assert "| 1 | 0.50 | 0.02 | 2 |" in out             # 80 s of adaptation in 2 files


def test_protocol_cost_formulas():
    P, G, pop = 500, 200, 16
    # ES-MAML meta-trains on m (m + 1) + 1 = 273 readable episodes a generation
    assert cost.method_cpu_seconds("es-maml", P, G, 0.0, 1.0, 0.0, changes=0) == G * 273
    # an IW-IES variant: every (change, seed) job pre-trains its own theta*, then adapts G
    assert cost.method_cpu_seconds("mix", P, G, 1.0, 0.0, 0.0, changes=10) == 10 * (P + G)
    # Hist: the universal policy and each change, every one of m + 1 episodes the LSTM
    assert cost.method_cpu_seconds("hist", P, G, 0.0, 0.0, 1.0, changes=2) == 3 * G * (pop + 1)



def test_bad_arguments_are_one_line_before_any_measurement(tmp_path, capsys):
    (tmp_path / "table4.log").write_text("")
    for argv, says in [(["--estimate", "--generations", "-5"], "--generations must be a positive integer, got -5"),
                       (["--generations", "5"], "--generations applies only with --estimate"),
                       (["--root", str(tmp_path / "none")], f"--root {tmp_path / 'none'}: no such directory"),
                       (["--root", str(tmp_path / "table4.log")], f"--root {tmp_path / 'table4.log'}: is a file, "
                                                                   "not a directory"),
                       (["--root", str(tmp_path / "case1")], f"--root {tmp_path / 'case1'}: no such directory"),
                       (["--root", str(tmp_path.parent)], f"--root {tmp_path.parent}: no protocol log (table*.log) "
                                                          "there to measure")]:
        with pytest.raises(SystemExit) as stop:
            cost.main(argv)
        assert stop.value.code == 2 and capsys.readouterr().err == f"cost.py: error: {says}\n", argv


def _log(root, *lines):
    (root / "table4.log").write_text("\n".join(("== Table 4, 2026-12-14T00:00:00Z",) + lines) + "\n")


def test_a_log_line_without_its_time_stamp_is_named_in_one_line(tmp_path, capsys):
    _log(tmp_path, "2026-12-14T00:10:00Z [1/3] case1 env-seed 0 seed 0: CA -20.00 (600 s)",
         "== Table 4 ended with exit code 0")
    assert cost.main(["--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"cost.py: refused: {tmp_path / 'table4.log'} line 3: '0' is no time stamp")
    assert err.count("\n") == 1, err


def test_odd_results_files_are_named_and_skipped_and_other_settings_refused(tmp_path, capsys):
    _log(tmp_path, "2026-12-14T00:10:00Z [1/1] case1 env-seed 0 seed 0: CA -20.00 (600 s)")
    _timed(tmp_path / "case1", 0, 30.0)
    (tmp_path / "case1" / "case1_ca_change1_seed1.json").write_text("[1, 2]")
    assert cost.main(["--root", str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    assert "| 1 | 0.17 | 0.01 | 1 |" in out, out               # 30 s in the one readable file
    assert err.count("\n") == 1 and "case1_ca_change1_seed1.json is not a valid results file" in err, err
    _timed(tmp_path / "case1", 2, 30.0, horizon=50)              # another problem: not summed with it
    assert cost.main(["--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert err.startswith("cost.py: refused: ") and "horizon: 100 vs 50" in err, err


def test_a_closed_pipe_ends_the_measurement_quietly(tmp_path):
    _log(tmp_path, *(f"2026-12-14T00:10:00Z [{k}/3000] case{k} env-seed 0 seed 0: CA -20.00 (60 s)"
                     for k in range(3000)))                    # 6000 lines: more than a pipe holds
    p = subprocess.run(["bash", "-c", f"{sys.executable} -m reproduce.speed.cost --root {tmp_path} | head -1; "
                        "exit ${PIPESTATUS[0]}"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 141 and p.stdout.count("\n") == 1, (p.returncode, p.stderr)
    assert p.stderr == "", p.stderr
