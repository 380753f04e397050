"""tables.py: standard errors on hand-made data and a table from real results files."""
import json
import math
import os

import numpy as np
import pytest

from reproduce.reading import claims
from reproduce.reading import resultset, stats, tables


def test_mean_and_standard_error_hand_computed():
    mean, se = stats.mean_se([1.0, 2.0, 3.0, 6.0])       # sd = sqrt(14/3), se = sd / 2
    assert mean == 3.0 and se == pytest.approx(math.sqrt(14 / 3) / 2)
    assert math.isnan(stats.mean_se([4.0])[1])


def test_markdown_table_from_files(tmp_path):
    for seed, avg in enumerate([-10.0, -20.0]):
        _result(tmp_path, "qu", seed, seed, [avg, avg])
    text = tables.markdown([str(tmp_path)])
    row = [line for line in text.splitlines() if line.startswith("| IW-IES-Qu")][0]
    assert "-15.00 +- 5.00 (2x1)" in row and "-9.34" in row


def test_runs_lines_report_escape_and_population_spread(tmp_path):
    pop = dict(novelty_min=[0.5] * 60, novelty_max=[0.6] * 60, max_weight=[2.0] * 60)
    for seed, final in enumerate([-80.0, -10.0]):
        _result(tmp_path, "n", seed, seed, [-90.0, -70.0, final], case="2", population=pop)
    lines = tables.runs([str(tmp_path)]).splitlines()
    assert lines[2].endswith("| -90.00 | -80.00 | -80.00 | - | 0.100 | 2.00 |")
    assert lines[3].endswith("| -90.00 | -56.67 | -10.00 | 3 | 0.100 | 2.00 |")
    assert lines[-1].endswith("| IW-IES-N | 2 | -90.00 | -45.00 | 1 | 3.0 |")
    assert "| 2 | 2.0 |" in tables.runs([str(tmp_path)], level=-75.0).splitlines()[-1]


def test_bootstrap_band_hand_computed():
    # two curves: a resample's mean is 0, 1 or 2 with probabilities 1/4, 1/2, 1/4
    mean, lo, hi = stats.bootstrap_band([[0.0, 5.0], [2.0, 5.0]], n_boot=4000)
    assert list(mean) == [1.0, 5.0] and list(lo) == [0.0, 5.0] and list(hi) == [2.0, 5.0]
    # many curves: the band is close to mean +- 1.96 sd / sqrt(n)
    rng = np.random.default_rng(0)
    x = rng.normal(3.0, 2.0, size=(400, 1))
    mean, lo, hi = stats.bootstrap_band(x)
    half = 1.96 * x.std(ddof=1) / np.sqrt(400)
    assert hi[0] - mean[0] == pytest.approx(half, rel=0.1) and mean[0] - lo[0] == pytest.approx(half, rel=0.1)


def _result(path, metric, env_seed, seed, returns, case="1", horizon=100, population=None, **settings):
    """A results file as run.py writes it (the fields results.read checks)."""
    returns = [float(x) for x in returns]
    s = dict(case=case, discrepancy=False, seed=seed, env_seed=env_seed, pop=16, sigma=0.05,
             horizon=horizon, generations=len(returns), lr=1e-3, pretrain_lr=1e-2, goal_velocities="uniform")
    s.update(settings)
    r = dict(format=2, case=case, metric=metric, seed=seed, change=1, discrepancy=False, settings=s,
             tasks=[[0.0, 0.0], [0.1, 0.1]], returns=returns, average_return=float(np.mean(returns)),
             final_return=returns[-1], seconds=1.0, population=population or {})
    with open(path / f"case{case}_{metric}_change1_seed{seed}.json", "w") as fh:
        json.dump(r, fh)


def test_paper_table_averages_seeds_then_runs_and_bolds_the_best(tmp_path):
    d = tmp_path / "case1"
    d.mkdir()
    for run, (a, b) in enumerate([(-10.0, -20.0), (-30.0, -40.0)]):    # two seeds per run
        _result(d, "mix", run, 1000 * run, [a, a])
        _result(d, "mix", run, 1000 * run + 1, [b, b])
        _result(d, "ca", run, 1000 * run, [-50.0, -60.0])
    text = tables.paper_table(4, str(tmp_path))
    mix = [line for line in text.splitlines() if line.startswith("| IW-IES-Mix")][0]
    assert "**-25.00 +- 10.00** (2x2)" in mix and "-8.65" in mix     # runs -15 and -35
    ca = [line for line in text.splitlines() if line.startswith("| CA |")][0]
    assert "-55.00 +- 0.00 (2x1)" in ca and "**" not in ca
    # adaptation metrics: the best final return is mix's -25, so the level is -27.5
    metrics = stats.adaptation_metrics(resultset.load(str(d)), ["mix", "ca"])
    assert metrics["mix"] == (-25.0, 1, -25.0) and metrics["ca"] == (-50.0, None, -60.0)


def test_paper_figure_has_one_panel_per_case_and_is_a_png(tmp_path):
    for case in ("1", "2"):
        d = tmp_path / f"case{case}"
        d.mkdir()
        for run in range(3):
            _result(d, "mix", run, run, [-50.0 + run, -40.0, -30.0], case=case)
    path = str(tmp_path / "fig.png")
    assert tables.paper_figure(5, str(tmp_path), path) == 2
    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_claims_follow_the_one_rule_on_hand_made_results(tmp_path):
    d1, d2 = tmp_path / "case1", tmp_path / "case2"
    d1.mkdir(), d2.mkdir()
    for run in range(3):
        for metric, avg in [("fs", -40.0), ("ca", -30.0), ("qu", -11.0), ("mix", -10.0)]:
            _result(d1, metric, run, run, [avg + run, avg + run])
    for run in range(10):      # N escapes on 10 of 10 changes, Mix on 8, the others never
        for metric, escaped in [("n", True), ("mix", run > 1), ("ca", False), ("qu", False), ("fs", False)]:
            _result(d2, metric, run, run, [-80.0, -20.0 if escaped else -79.0], case="2")
    text = claims.judge({"1": str(d1), "2": str(d2)})
    assert "- HELD: Case 1: IW-IES-Mix has the best" in text           # +1.00 +- 0.00 over Qu
    assert "- HELD: Case 1: -Qu and -Mix beat CA, which beats FS" in text and "CA - FS +10.00 +- 0.00" in text
    # N averages higher (-50.0 against -55.9), but over 10 changes the paired difference
    # (-5.90 +- 3.93) is within two standard errors
    assert "- UNDECIDED: Case 2: IW-IES-Mix has the best" in text and "IW-IES-Mix - IW-IES-N -5.90 +- 3.93" in text
    # escapes per change: Mix - CA = 0.8 +- 0.13, every novelty-plain pair beyond 2 se
    assert "- HELD: Case 2: the novelty variants escape" in text and "IW-IES-Mix - CA +0.80 +- 0.13" in text
    assert "IW-IES-Mix 8/10 changes (8/10 seeds)" in text and "CA 0/10 changes (0/10 seeds)" in text
    assert "0/10 escaped)" in tables.markdown([str(d2)]) and "8/10 escaped)" in tables.markdown([str(d2)])
    # the paper's numbers: Case 1's Qu (-9.34) lies within -12 +- 2 x 0.58, FS (-49.12) not
    assert "IW-IES-Qu" in text.split("- Case 1: ")[1].split("differ")[0]
    assert "FS +10.12 +- 0.58" in text
    for run in range(10, 14):  # CA now escapes as often as Mix on the new changes: undecided
        for metric, escaped in [("n", True), ("mix", False), ("ca", True), ("qu", False), ("fs", False)]:
            _result(d2, metric, run, run, [-80.0, -20.0 if escaped else -79.0], case="2")
    text = claims.judge({"2": str(d2)})
    assert "- UNDECIDED: Case 2: the novelty variants escape" in text and "IW-IES-Mix - CA +0.29 +- 0.24 (14 changes x 1)" in text
    for run in range(3):                                                 # FS now beats CA
        _result(d1, "fs", run, run, [-20.0 + run, -20.0 + run])
    text = claims.judge({"1": str(d1)})
    assert "- NOT HELD: Case 1: -Qu and -Mix beat CA" in text and "CA - FS -10.00 +- 0.00" in text
    for run in range(3):                          # CA and FS now differ by noise: undecided
        _result(d1, "fs", run, run, [-30.0 + run + (-1) ** run, -30.0 + run + (-1) ** run])
    assert "- UNDECIDED: Case 1: -Qu and -Mix beat CA" in claims.judge({"1": str(d1)})


def test_a_result_set_never_mixes(tmp_path):
    """A copy in a subfolder or a symlink loop counts once; a second version of a run, or
    one method's files of other settings, are refused with the files named."""
    d = tmp_path / "case1"
    d.mkdir()
    for run in range(3):
        _result(d, "ca", run, run, [-10.0 - run, -10.0])
    (d / "copy").mkdir()
    _result(d / "copy", "ca", 0, 0, [-10.0, -10.0])
    os.symlink(".", d / "self")
    assert len(resultset.load(str(d))) == 3 and "(3x1)" in tables.markdown([str(d)])
    _result(d / "copy", "ca", 0, 0, [-11.0, -10.0])
    with pytest.raises(resultset.Refused, match="same run .* other returns"):
        resultset.load(str(d))
    _result(d / "copy", "ca", 5, 5, [-11.0, -10.0, -9.0])    # 3 generations, the others 2
    os.remove(d / "copy" / "case1_ca_change1_seed0.json")
    with pytest.raises(resultset.Refused, match=r"different settings \(generations: 2 vs 3\)"):
        resultset.load(str(d))
    assert len(resultset.load(str(d), changes=range(0, 3))) == 3            # the set of changes 0-2


def test_changes_and_seeds_pick_a_protocol_subset(tmp_path):
    for run in range(4):
        for s in range(3 if run < 2 else 1):             # runs 0-1 x 3 seeds, 2-3 x 1
            _result(tmp_path, "mix", run, run + 1000 * s, [-10.0 * (run + 1) - s, 0.0])
    assert stats.seeds_per_change(resultset.load(str(tmp_path)), "mix") == "1-3"
    text = tables.markdown([str(tmp_path)], changes=range(0, 2))
    assert "(2x3)" in text
    text = tables.markdown([str(tmp_path)], seeds=1)
    assert "(4x1)" in text and "-12.50 +- 3.23 (4x1)" in text     # -5, -10, -15, -20 halved: -10,-20,-30,-40 /2


def test_escape_level_follows_the_horizon(tmp_path):
    _result(tmp_path, "ca", 0, 0, [-18.0, -17.6], case="2", horizon=20)   # stuck: below -0.5 x 20
    _result(tmp_path, "n", 0, 0, [-18.0, -8.0], case="2", horizon=20)
    rs = resultset.load(str(tmp_path))
    assert stats.escapes(rs, "ca") == (0, 1) and stats.escapes(rs, "n") == (1, 1)


def test_the_paper_view_cuts_and_shifts_swimmer_only(tmp_path):
    _result(tmp_path, "ca", 0, 0, [10.0] * 100 + [70.0] * 100, case="swimmer")
    _result(tmp_path, "fs", 0, 0, [10.0] * 200, case="hopper")
    sw, ho = sorted(resultset.load(str(tmp_path)), key=lambda r: r["case"], reverse=True)
    assert stats.value(sw) == 40.0 and stats.value(sw, "paper") == 10.0 - 50.0
    assert stats.value(ho, "paper") == stats.value(ho) == 10.0
    assert stats.views_of("swimmer", [sw]) == ("ours", "paper") and stats.views_of("hopper", [ho]) == ("ours",)
    assert stats.views_of("hopper", [dict(ho, returns=[10.0] * 300)]) == ("ours", "paper")   # longer than 200
    for robot in ("swimmer", "hopper"):
        os.makedirs(tmp_path / f"case{robot}")
    for f in tmp_path.glob("case*_*.json"):
        f.rename(tmp_path / ("caseswimmer" if "swimmer" in f.name else "casehopper") / f.name)
    head = tables.paper_table(7, str(tmp_path)).splitlines()[0]
    assert "| Swimmer | Swimmer as the paper aggregated | paper | Hopper | paper |" in head


def test_protocol_columns_cover_every_table_once():
    columns = tables.protocol_columns()
    tags = [t for t, _ in columns]
    assert len(tags) == len(set(tags))
    merged = dict(columns)
    for n, (cols, methods) in tables.TABLES.items():
        for t in cols:
            assert set(methods) <= set(merged[t]), (n, t)
    assert sorted(merged["1-disc"]) == sorted(tables.BASE + ["mix"])     # Table III only
    assert all(len(ms) == len(set(ms)) for ms in merged.values())


def test_paired_command_prints_hand_computed_differences(tmp_path, capsys):
    main = tmp_path / "main"
    main.mkdir()
    for run, (a, b) in enumerate([(-10.0, -14.0), (-20.0, -30.0)]):
        _result(main, "mix", run, run, [a, a + 2])           # average a + 1, final a + 2
        _result(main, "ca", run, run, [b, b])
    def paired(*argv):                 # python -m reproduce.reading.tables --paired ARGV..., in this process
        capsys.readouterr()
        assert tables.main(["--paired", *argv]) == 0
        return capsys.readouterr().out
    # averages: differences 5 and 11 -> 8 +- 3; finals: 6 and 12 -> 9 +- 3
    assert paired(str(main), "mix:ca") == "IW-IES-Mix - CA: +8.00 +- 3.00 over 2 changes\n"
    assert paired("--final", str(main), "mix:ca") == "IW-IES-Mix - CA: +9.00 +- 3.00 over 2 changes\n"
    other = tmp_path / "other"
    other.mkdir()
    for run, a in enumerate([-11.0, -25.0]):                  # METHOD@DIR: another directory's files
        _result(other, "mix", run, run, [a, a])
    out = paired(str(main), f"mix@{other}:ca")
    assert out == f"IW-IES-Mix ({other}) - CA: +4.00 +- 1.00 over 2 changes\n"       # 3 and 5


def test_a_paired_difference_pairs_only_the_seeds_both_methods_ran(tmp_path):
    for run, (mix, ca) in enumerate([({0: -10.0, 1000: 0.0}, {0: -14.0}), ({1: -20.0, 1001: -30.0}, {1: -30.0, 1001: -36.0})]):
        for seed, a in mix.items():
            _result(tmp_path, "mix", run, seed, [a, a])
        for seed, b in ca.items():
            _result(tmp_path, "ca", run, seed, [b, b])
    rs = resultset.load(str(tmp_path))
    assert stats.paired_difference(rs, "mix", "ca") == (6.0, 2.0, 2)        # run 0: -10 - -14 = 4 (seed 0 only); run 1: -25 - -33 = 8
    assert claims.compare(rs, "mix", "ca", lambda r: r["average_return"]).short == "IW-IES-Mix - CA +6.00 +- 2.00 (2x1-2)"


def test_selection_picks_the_same_best_changes_for_every_method(tmp_path):
    from reproduce.reading import selection
    for run in range(12):                        # -Mix is -10 - run: best on changes 0-9; CA = -Mix - 10
        for metric, avg in [("fs", -50.0), ("ca", -20.0 - run), ("n", -30.0), ("qu", -15.0), ("mix", -10.0 - run)]:
            _result(tmp_path, metric, run, run, [avg, avg])
        _result(tmp_path, "mix", run, run + 1000, [0.0, 0.0])      # seed 1: left out
    lines = selection.selection_table("1", str(tmp_path))
    ca = [line for line in lines if line.startswith("| CA |")][0]
    assert "| -25.50 +- 1.04 | -24.50 +- 0.96 | -37.94 |" in ca     # all 12; changes 0-9
    assert "The 10 changes (env seeds): 0, 1, 2, 3, 4, 5, 6, 7, 8, 9." in lines
    assert "12 changes x seed 0" in lines[0]


def test_runs_lists_a_diverged_file_without_a_traceback(tmp_path):
    _result(tmp_path, "ca", 0, 0, [-3.0, -2.0])
    with open(tmp_path / "case1_ca_change1_seed0.json") as fh:
        r = json.load(fh)
    r.update(returns=[-3.0, None], average_return=None, final_return=None)     # as run.py writes a diverged run
    with open(tmp_path / "case1_ca_change1_seed0.json", "w") as fh:
        json.dump(r, fh)
    lines = tables.runs([str(tmp_path)], level=-50.0).splitlines()
    assert lines[2] == "| case1_ca_change1_seed0.json | -3.00 | diverged | diverged | 1 | - | - |"
    assert lines[-1].endswith("| CA | 1 | -3.00 | diverged | 1 | 1.0 |")


def test_runs_gives_an_escape_generation_by_default_to_case_2_only(tmp_path):
    _result(tmp_path, "ca", 0, 0, [-9.0, -2.0], horizon=10)           # Case I, too short for Case II's level
    _result(tmp_path, "n", 0, 0, [-90.0, -20.0], case="2")
    lines = tables.runs([str(tmp_path)]).splitlines()
    assert "first gen > -0.5 H (Case II)" in lines[0]
    assert lines[2] == "| case1_ca_change1_seed0.json | -9.00 | -5.50 | -2.00 | - | - | - |"
    assert lines[3] == "| case2_n_change1_seed0.json | -90.00 | -55.00 | -20.00 | 2 | - | - |"
    summary = {line.split(" | ")[1]: line for line in lines[6:]}          # the per-method summary
    assert summary["CA"].endswith("| 1 | -9.00 | -2.00 | - | - |")               # no level: not 0
    assert summary["IW-IES-N"].endswith("| 1 | -90.00 | -20.00 | 1 | 2.0 |")


@pytest.mark.parametrize("command, argv, says", [
    ("tables", ["--table", "9"], "invalid choice: 9"),
    ("tables", ["--table", "4", "{d}"], "is not TAG=DIR"),
    ("tables", ["--figure", "5"], "needs OUT.png first"),
    ("tables", ["--paired", "{d}", "mix"], "'mix' is not A:B"),
    ("tables", ["--paired", "{d}", "mix:bogus"], "'bogus' is not a method"),
    ("tables", ["/nonexistent"], "/nonexistent is not a directory"),
    ("tables", ["--changes", "9-2", "{d}"], "need 0 <= A <= B"),
    ("tables", ["--runs", "--changes", "0-9", "{d}"], "do not apply with --runs"),
    ("claims", ["{d}"], "is not TAG=DIR"),
    ("claims", ["table5=/missing", "1={d}"], "/missing is not a directory"),
    ("claims", ["1=/nonexistent"], "/nonexistent is not a directory"),
    ("claims", ["--table", "4", "1={d}"], "takes only --changes"),
])
def test_analysis_commands_check_their_arguments_first(command, argv, says, tmp_path, capsys):
    module = {"tables": tables, "claims": claims}[command]
    with pytest.raises(SystemExit) as stop:
        module.main([a.format(d=tmp_path) for a in argv])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and says in err and len(err.strip().splitlines()) == 1, err


def test_an_empty_set_is_an_error_not_an_empty_table(tmp_path, capsys):
    assert tables.main([str(tmp_path)]) == 2
    assert "no results files" in capsys.readouterr().err


def test_runtime_table_reads_each_worker_count_and_gives_the_speed_up(tmp_path):
    for w, secs in ((1, 8.0), (2, 5.0)):                 # Table V's layout: ROOT/workers{w}/
        d = tmp_path / f"workers{w}"
        d.mkdir()
        _result(d, "mix", 0, 0, [-10.0, -9.0])
        path = d / "case1_mix_change1_seed0.json"
        r = json.loads(path.read_text())
        path.write_text(json.dumps(dict(r, seconds=secs)))
    lines = tables.runtime_table(str(tmp_path)).splitlines()
    assert lines[0] == "| workers | 1 | 2 |"
    assert lines[2] == "| IW-IES-Mix | 8.00 | 5.00 (1.60x) |"


def test_a_claim_of_several_comparisons_is_summed_up_by_the_one_nearest_to_failing():
    held, undecided, failed = (claims.Part(True, "", "a", 5.0), claims.Part(None, "", "b", 1.0),
                               claims.Part(False, "", "c", -3.0))
    assert claims.weakest([held, undecided, failed]).short == "c"
    assert claims.weakest([held, undecided]).short == "b"
    assert claims.weakest([held, claims.Part(True, "", "d", 2.5)]).short == "d"
    nothing = claims.Part(claims.decide(0.0, 0.0), "", "e", claims.distance(0.0, 0.0))   # z = -inf, undecided
    assert claims.weakest([failed, nothing]).short == "c" and claims.weakest([held, nothing]).short == "e"


def test_a_difference_without_spread_is_as_far_from_zero_as_its_sign_says():
    assert claims.distance(1.0, 0.5) == 2.0 and claims.distance(-1.0, 0.25) == -4.0
    assert claims.distance(0.5, 0.0) == float("inf") and claims.distance(-0.5, 0.0) == float("-inf")
    assert claims.distance(0.0, 0.0) == float("-inf") and claims.distance(3.0, float("nan")) == float("-inf")
    assert [claims.decide(d, 0.0) for d in (0.5, -0.5, 0.0)] == [True, False, None]   # as the verdict says


def test_a_baseline_cell_split_by_its_universal_policy_hand_computed(tmp_path):
    """stats.by_universal_seed: each universal seed's mean over changes +- its standard
    error, and how many changes; the cell itself is the mean over changes of the seeds' mean."""
    values = {0: [10.0, 20.0], 1: [40.0, 60.0]}                   # universal seed -> runs 0, 1
    for u, xs in values.items():
        for run, x in enumerate(xs):
            _result(tmp_path, "robust", run, run + 1000 * u, [x, x], universal_seed=u)
    rs = resultset.load(str(tmp_path))
    split = stats.by_universal_seed(rs, "robust")
    assert split == {0: (15.0, 5.0, 2), 1: (50.0, 10.0, 2)}
    assert stats.mean_se(stats.per_run(rs, "robust")[0]) == (32.5, 7.5)     # runs (10+40)/2, (20+60)/2


def test_a_method_s_files_of_two_cases_are_refused_not_averaged():
    """run r of Hopper and run r of HalfCheetah are other environment changes: stats.by_change
    (under every cell) refuses to average them as one."""
    from reproduce.reading import stats

    def f(case, x):
        return dict(case=case, metric="robust", seed=0, change=1, discrepancy=False, average_return=x,
                    settings=dict(case=case, env_seed=0))
    assert stats.per_run([f("hopper", 1.0), f("hopper", 3.0)], "robust")[0] == [2.0]
    with pytest.raises(ValueError, match="2 cases"):
        stats.per_run([f("hopper", 1.0), f("halfcheetah", 3.0)], "robust")
