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
