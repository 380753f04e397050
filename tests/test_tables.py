"""tables.py: standard errors on hand-made data and a table from real results files."""
import json
import math

import pytest

import tables


def test_mean_and_standard_error_hand_computed():
    mean, se = tables.mean_se([1.0, 2.0, 3.0, 6.0])       # sd = sqrt(14/3), se = sd / 2
    assert mean == 3.0 and se == pytest.approx(math.sqrt(14 / 3) / 2)
    assert math.isnan(tables.mean_se([4.0])[1])


def test_markdown_table_from_files(tmp_path):
    for seed, avg in enumerate([-10.0, -20.0]):
        with open(tmp_path / f"case1_qu_change1_seed{seed}.json", "w") as fh:
            json.dump(dict(case="1", metric="qu", seed=seed, average_return=avg), fh)
    text = tables.markdown([str(tmp_path)])
    row = [line for line in text.splitlines() if line.startswith("| IW-IES-Qu")][0]
    assert "-15.00 +- 5.00 (n=2)" in row and "-9.34" in row


def test_runs_lines_report_escape_and_population_spread(tmp_path):
    pop = dict(novelty_min=[0.5] * 60, novelty_max=[0.6] * 60, max_weight=[2.0] * 60)
    for seed, final in enumerate([-80.0, -10.0]):
        with open(tmp_path / f"case2_n_change1_seed{seed}.json", "w") as fh:
            json.dump(dict(case="2", metric="n", seed=seed, average_return=-60.0, final_return=final,
                           returns=[-90.0, -70.0, final], population=pop), fh)
    lines = tables.runs([str(tmp_path)]).splitlines()
    assert lines[2].endswith("| -90.00 | -60.00 | -80.00 | - | 0.100 | 2.00 |")
    assert lines[3].endswith("| -90.00 | -60.00 | -10.00 | 3 | 0.100 | 2.00 |")
    assert lines[-1].endswith("| IW-IES-N | 2 | -90.00 | -45.00 | 1 | 3.0 |")
    assert "| 2 | 2.0 |" in tables.runs([str(tmp_path)], level=-75.0).splitlines()[-1]
