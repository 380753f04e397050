"""The verdict blocks of README.md and docs/report.md (reproduce.reading.verdicts): what they
say of the committed sets, and of a set in progress."""
import os
import re

from test_tables import _result


def test_the_committed_verdicts_are_what_claims_prints():
    """README.md's and docs/report.md's verdict blocks equal claims.py's output on the
    committed results (bash reproduce/recipes/make_report.sh writes them); outside the block the
    README states no verdict by hand."""
    from reproduce.reading import verdicts
    assert verdicts.main(["--check"]) == 0
    with open(os.path.join(verdicts.ROOT, "README.md")) as fh:
        text = fh.read()
    outside = text.split(verdicts.BEGIN)[0] + text.split(verdicts.END)[1]
    assert not re.findall(r"reproduces|matches the paper|\bholds\b|\bbeats\b", outside)
    block = verdicts.block()
    assert "Development set" in block and "Held-out set" in block and "- HELD: " in block


def test_the_report_table_has_a_row_per_claim_and_the_readme_a_line_per_set():
    from reproduce.reading import verdicts
    text = verdicts.table()
    assert "| claim | development (0-9 x 3) | held-out (10-19 x 3) |" in text
    row = [line for line in text.splitlines() if line.startswith("| Case 1: IW-IES-Mix has the best")][0]
    navigation = [args for _, group, _, args in verdicts.SETS if group == "navigation"]
    cells = [cell.strip() for cell in row.split("|")[2:-1]]
    assert len(cells) == len(navigation)     # a column per navigation set, each a verdict or not run yet
    for cell, args in zip(cells, navigation):
        ran = verdicts.collected(args) is not None
        assert (cell.split(":")[0] in {"HELD", "NOT HELD", "UNDECIDED"}) if ran else cell == verdicts.NOT_RUN, cell
    assert all(cell.split(":")[0] in {"HELD", "NOT HELD", "UNDECIDED"} for cell in cells[:2])   # development, held-out
    lines = [line for line in verdicts.summary().splitlines() if line.startswith("- ")]
    assert len(lines) == len(verdicts.SETS)
    for line in lines:                       # the three counts add up to the claims of the set
        if line.endswith(verdicts.NOT_RUN):
            continue
        m = re.search(r"(\d+) HELD, (\d+) NOT HELD, (\d+) UNDECIDED of (\d+) claims", line)
        assert m and sum(map(int, m.groups()[:3])) == int(m.group(4)), line
    assert "docs/report.md#how-a-verdict-is-decided" in verdicts.summary()


def test_a_set_in_progress_is_named_as_incomplete(tmp_path):
    from reproduce.reading import verdicts
    for run in (0, 1):
        for s in (0, 1):
            _result(tmp_path, "mix", run, run + 1000 * s, [-1.0, -1.0])
    _result(tmp_path, "ca", 0, 0, [-2.0, -2.0])                      # CA: 1 of the 4 runs
    args = ["--changes", "0-1", "--seeds", "2", f"1={tmp_path}"]
    assert verdicts.incomplete(args) == "incomplete (a run in progress?): 1 method columns lack runs, e.g. Case 1 CA 1 of 4"
    assert verdicts.incomplete(["--changes", "0-1", "--seeds", "1", f"1={tmp_path}"]) == "incomplete (a run in progress?): 1 method columns lack runs, e.g. Case 1 CA 1 of 2"
    assert verdicts.incomplete(["--changes", "0-0", "--seeds", "1", f"1={tmp_path}"]) == ""      # change 0, seed 0: all there
    assert verdicts.incomplete([f"1={tmp_path}"]) == ""                                           # no size declared
    missing = ["--changes", "0-0", "--seeds", "1", f"1={tmp_path}", f"3={tmp_path / 'not-yet'}"]   # a column not made yet
    assert verdicts.incomplete(missing) == "incomplete (a run in progress?): Case 3 not run yet"
    missing[1] = "0-1"
    assert verdicts.incomplete(missing) == ("incomplete (a run in progress?): Case 3 not run yet; "
                                            "1 method columns lack runs, e.g. Case 1 CA 1 of 2")
    assert verdicts.incomplete(["--changes", "0-0", "--seeds", "1", f"3={tmp_path / 'not-yet'}"]) == ""   # none run: said as such
