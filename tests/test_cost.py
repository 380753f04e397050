"""cost.py's measured cost: sums of the protocol's own log lines and results files."""
import json

import pytest

from reproduce.speed import cost


def test_measured_cost_sums_jobs_per_column_and_wall_clock_per_session(tmp_path, capsys):
    (tmp_path / "case1").mkdir()
    for k, secs in enumerate((30.0, 50.0)):
        (tmp_path / "case1" / f"case1_ca_change1_seed{k}.json").write_text(json.dumps({"seconds": secs}))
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
    for argv, says in [(["--estimate", "--generations", "-5"], "--generations must be a positive integer, got -5"),
                       (["--generations", "5"], "--generations applies only with --estimate"),
                       (["--root", str(tmp_path / "none")], f"--root {tmp_path / 'none'}: no such directory"),
                       (["--root", str(tmp_path)], f"--root {tmp_path}: no protocol log (table*.log) there to measure")]:
        with pytest.raises(SystemExit) as stop:
            cost.main(argv)
        assert stop.value.code == 2 and capsys.readouterr().err == f"cost.py: error: {says}\n"
