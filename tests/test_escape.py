"""escape.py and escape_runs.py: escape counting on hand-made curves, the collapse detector
and the remedies' novelty on hand-made populations, bit-identity with nes.iwies, the map
command on a tiny grid, and the command line's checks."""
import glob
import json
import os

import numpy as np
import pytest

import envs_nav
from reproduce.studies.escape import command as escape
from reproduce.studies.escape import runs as escape_runs
from reproduce.studies.escape import tables as escape_tables
from machinery import experiment
import nes
from machinery import pool
from reproduce.studies.escape import remedies
from reproduce.reading import stats
import weights

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# ---------------------------------------------------------------- counting escapes
def test_escape_generation_on_hand_made_curves():
    assert escape_runs.escape_generation([-90.0, -70.0, -49.9, -80.0]) == 3      # 1-based, first pass only
    assert escape_runs.escape_generation([-90.0, -50.0, -60.0]) is None          # -50 itself is not above
    assert escape_runs.escape_generation([None, -10.0]) == 2                     # non-finite never counts
    assert escape_runs.escape_generation([]) is None
    assert escape_runs.escape_generation([-30.0, -20.0], level=-25.0) == 2
    assert escape_runs.count_escapes([[-90, -40], [-90, -90], [-10], [-51]]) == (2, 4)
    # 20-step episodes: the level is -10, so a stuck -17.6 is no escape (the CA)
    assert escape_runs.escape_generation([-17.98, -17.56], horizon=20) is None
    assert escape_runs.escape_generation([-17.98, -9.5], horizon=20) == 2
    assert escape_runs.count_escapes([[-17.6], [-8.4]], horizon=20) == (1, 2)


# ---------------------------------------------------------------- the escape level
def _route(env, waypoints):
    """The return of an agent driven straight at each waypoint in turn (as far as
    BOUND allows a step), on env's episode."""
    env.reset()
    total, points = 0.0, list(waypoints)
    for _ in range(env.horizon):
        here = np.array([env.x, env.y])
        while len(points) > 1 and np.abs(np.asarray(points[0]) - here).max() < 1e-9:
            points.pop(0)
        _, r, terminated, truncated, _ = env.step(np.clip(np.asarray(points[0]) - here, -0.1, 0.1))
        total += r
        if terminated or truncated:
            break
    return total


def _around(env, cx, cy, side, gap=1e-3):
    """The route round the square's side (+1 right, -1 left), to the goal."""
    x = cx + side * (env.half + gap)
    return _route(env, [(x, cy - env.half - gap), (x, cy + env.half + gap), env.goal_pos])


@pytest.mark.parametrize("horizon", [20, 37, 100])
def test_the_escape_level_lies_between_a_stuck_agent_and_a_route_round_the_square(horizon):
    level = envs_nav.escape_level(horizon)
    assert level == -0.5 * horizon
    env = envs_nav.ObstacleNav(horizon)
    for cx in (-0.1, 0.0, 0.1):
        for cy in (-0.1, 0.0, 0.1):
            env.set_task([cx, cy])
            # straight up into the square's lower edge, stuck there to the end: at best -(0.7 H + 0.3)
            stuck = _route(env, [(0.0, 0.5)])
            assert stuck <= -(0.7 * horizon + 0.3) + 1e-9 < level
            # round the nearer side: past the level, the goal reached in 14 steps
            assert max(_around(env, cx, cy, 1), _around(env, cx, cy, -1)) > level + 1.5


def test_horizons_too_short_for_an_escape_level_are_refused():
    assert envs_nav.escape_level(100) == -50.0              # the study's level at 100 steps, as before
    for horizon in (19, 10, 0):
        with pytest.raises(ValueError, match="at least 20 steps"):
            envs_nav.escape_level(horizon)
    env = envs_nav.ObstacleNav(16)
    env.set_task([0.0, -0.1])                              # the hardest centre: the lower edge at -0.4
    assert _around(env, 0.0, -0.1, 1) < -0.5 * 16          # why: at 16 steps the route cannot pass -0.5 H


def test_wilson_interval_solves_the_score_equation():
    # The Wilson bounds are the two p with |k/n - p| = z sqrt(p (1 - p) / n).
    z = 1.96
    for k, n in [(3, 30), (15, 30), (1, 10), (29, 30)]:
        lo, hi = stats.wilson_interval(k, n, z)
        for p in (lo, hi):
            assert abs(k / n - p) == pytest.approx(z * np.sqrt(p * (1 - p) / n), rel=1e-9)
        assert lo < k / n < hi
    assert stats.wilson_interval(0, 10)[0] == 0.0
    assert stats.wilson_interval(0, 10)[1] == pytest.approx(z * z / (10 + z * z))
    assert stats.wilson_interval(10, 10)[1] == 1.0


def test_freeze_step_on_hand_made_traces():
    t = np.zeros((6, 2))
    assert escape_runs.freeze_step(t) == 0                   # never moved
    t[1:] = [0.0, 0.1]
    assert escape_runs.freeze_step(t) == 1                   # one step, then stuck: the first-step trap
    t[2:] = [0.05, 0.2]
    assert escape_runs.freeze_step(t) == 2
    assert escape_runs.freeze_step(np.cumsum(np.ones((6, 2)), axis=0)) == 5     # moving to the end


def test_paper_squares_are_the_same_draws_and_inside_the_box():
    a, b = escape_runs.paper_squares(30), escape_runs.paper_squares(30)
    assert np.array_equal(a, b) and a.shape == (30, 2) and np.abs(a).max() <= 0.1
    assert not np.array_equal(a, escape_runs.paper_squares(30, seed=1))
    cells = escape_runs.grid_squares(3)
    assert len(cells) == 9 and np.allclose(cells[0][2], [-0.1, -0.1]) and np.allclose(cells[-1][2], [0.1, 0.1])


# ---------------------------------------------------------------- collapse detector, remedies
def test_behaviour_spread_on_hand_made_populations():
    same = np.tile(np.array([[0.0, -0.5], [0.0, -0.4], [0.0, -0.4]]), (16, 1, 1))
    assert remedies.behaviour_spread(same) < 1e-15                # 0 up to the mean's rounding
    two = np.zeros((2, 3, 2))
    two[0, :, 0], two[1, :, 0] = 0.3, -0.3              # mean trace at x = 0, each 0.3 from it
    assert remedies.behaviour_spread(two) == pytest.approx(0.3)
    one_moves = np.zeros((4, 2, 2))
    one_moves[0, 1] = [0.4, 0.0]                        # one of 4 moves 0.4 at step 2 of 2
    # mean trace at step 2 is (0.1, 0): distances per step (0, 0.3) and 3 x (0, 0.1) -> mean 0.075
    assert remedies.behaviour_spread(one_moves) == pytest.approx((0.15 + 3 * 0.05) / 4)


def test_knn_novelty_on_a_hand_made_archive():
    archive = np.zeros((3, 2, 2))
    archive[1, :, 0], archive[2, :, 0] = 1.0, 3.0       # references at x = 0, 1, 3
    b = np.zeros((2, 2, 2))
    b[1, :, 0] = 2.0                                    # instances at x = 0 and x = 2
    assert np.allclose(remedies.knn_novelty(b, archive, k=1), [0.0, 1.0])
    assert np.allclose(remedies.knn_novelty(b, archive, k=2), [0.5, 1.0])
    assert np.allclose(remedies.knn_novelty(b, archive, k=10), [4 / 3, 4 / 3])   # k capped at 3
    # one reference: eq. (14) with eq. (20), the paper's novelty
    assert np.allclose(remedies.knn_novelty(b, archive[:1], k=10), weights.novelty(b, archive[0]))


def test_feature_spread_on_hand_made_populations():
    b = np.zeros((4, 3, 2))
    b[::2, :, 0] = 0.2                                  # x: half at 0, half at 0.2 -> sd 0.1; y: all 0
    assert np.allclose(remedies.feature_spread(b), [0.1, 0.0])
    b[:2, 2, 1] = 0.3                                   # y differs at one step of three: sd 0.15 there
    assert np.allclose(remedies.feature_spread(b), [0.1, 0.05])
    assert np.allclose(remedies.feature_spread(np.array([[0.0, 0.0], [2.0, 4.0]])), [1.5])   # (m, H) offsets


def test_diversity_restorer_doubles_while_collapsed_and_halves_back():
    r = remedies.DiversityRestorer(0.05, threshold=1e-3, k_max=3)
    trap, apart = np.zeros((4, 3, 2)), np.zeros((4, 3, 2))
    trap[::2, :, 0] = 0.03                              # x differs, y coincides: collapsed in y
    apart[::2, :, :] = 0.1                              # both features differ
    assert remedies.behaviour_spread(trap) > 1e-3        # whole traces do not coincide
    assert r.sigma(0) == 0.05
    for want in (0.1, 0.2, 0.4, 0.4):                   # doubles, capped at 2^k_max sigma
        r.observe(trap)
        assert r.sigma(1) == pytest.approx(want)
    for want in (0.2, 0.1, 0.05, 0.05):                 # behaviours differ: halves, floor sigma
        r.observe(apart)
        assert r.sigma(1) == pytest.approx(want)
    assert remedies.DiversityRestorer(0.05).k_max == 4


def test_knn_weight_fn_archive_grows_with_theta_behaviours():
    class Sched:
        rho_n, rho_q, schedule, decay_n, decay_q, delta_rho_n, delta_rho_q = 0.01, 20.0, "authors", 1.0, 1.0, 0, 0
        generations = 10                    # decay_n, decay_q: fractions of these

    b_star = np.zeros((3, 2))
    rec = remedies.RecordingEvaluator(None)
    fn = remedies.remedy_weight_fn("n", b_star, Sched(), "knn", evaluator=rec, k=1)
    b = np.zeros((2, 3, 2))
    b[1, :, 1] = 0.2                                     # instance 1 is 0.2 from b*
    w0 = fn(0, np.zeros(2), b)
    assert w0[1] > w0[0] and w0.sum() == pytest.approx(2)
    rec.last_b_theta = b[1].copy()                       # theta now behaves like instance 1
    w1 = fn(1, np.zeros(2), b)
    assert w1 == pytest.approx([1.0, 1.0])               # both now have a neighbour at distance 0


# ---------------------------------------------------------------- adaptation
def _tiny_cfg(**extra):
    return escape_runs.case_config(2, generations=4, horizon=20, **extra)


def test_evolve_constant_sigma_function_is_bit_identical_and_a_varying_one_is_not():
    env = experiment.env_factory("2", 12)
    theta = nes.init_theta(2, 2, np.random.default_rng(0))
    with pool.Evaluator(env, workers=1) as ev:
        base = nes.evolve(ev, theta, np.zeros(2), 3, 5e-3, 0.05, 4, (1, 2, 3))
        same = nes.evolve(ev, theta, np.zeros(2), 3, 5e-3, lambda g: 0.05, 4, (1, 2, 3))
        other = nes.evolve(ev, theta, np.zeros(2), 3, 5e-3, lambda g: 0.2, 4, (1, 2, 3))
    assert np.array_equal(base[0], same[0]) and base[1] == same[1]
    assert not np.array_equal(base[0], other[0])


@pytest.mark.parametrize("metric", ["ca", "n", "mix"])
def test_adapt_without_remedy_is_nes_iwies_bit_for_bit(metric):
    cfg = _tiny_cfg()
    cfg.task_list = [np.array([0.5, 0.5]), np.array([0.02, -0.05])]
    rng = np.random.default_rng(1)
    theta, b_star = nes.init_theta(2, 2, rng), rng.uniform(-0.5, 0.5, (20, 2))
    with pool.Evaluator(experiment.env_factory("2", 20), workers=1) as ev:
        _, _, returns, _ = next(nes.iwies(ev, cfg.task_list, metric, cfg, cfg.seed, (theta, b_star)))
        out = remedies.adapt(cfg, ev, metric, theta, b_star, cfg.task_list[1], (cfg.seed, 1, 1))
        for remedy in ("sigma", "newref", "knn"):       # each remedy runs and records its telemetry
            other = remedies.adapt(cfg, ev, metric, theta, b_star, cfg.task_list[1], (cfg.seed, 1, 1), remedy)
            assert len(other["returns"]) == len(other["spread"]) == len(other["sigma"]) == len(other["start_preact"]) == 4
    assert out["returns"] == returns and out["stopped_early"] is False
    assert len(out["spread"]) == 4 and out["sigma"] == [cfg.sigma] * 4


def test_stop_on_escape_ends_the_run_at_the_escape():
    cfg = _tiny_cfg()
    theta = nes.init_theta(2, 2, np.random.default_rng(2))
    with pool.Evaluator(experiment.env_factory("2", 20), workers=1) as ev:
        out = remedies.adapt(cfg, ev, "n", theta, np.zeros((20, 2)), np.zeros(2), (0, 1, 1),
                           stop_on_escape=True, level=-1e9)      # every return is above -1e9
    assert out["stopped_early"] and out["returns"] and len(out["returns"]) == 1
    assert out["escape_generation"] == 1


def test_map_command_on_a_tiny_grid_resumes_and_draws(tmp_path, monkeypatch, capsys):
    theta_file = tmp_path / "theta.npz"
    np.savez(theta_file, theta=nes.init_theta(2, 2, np.random.default_rng(3)), b_star=np.zeros((20, 2)))
    out = tmp_path / "map"
    cmd = ["map", "--theta", str(theta_file), "--grid", "2", "--seeds", "0",
           "--methods", "ca,n", "--out", str(out), "--cache", str(tmp_path / "cache"), "--generations", "2",
           "--horizon", "20", "--quiet", "--full"]
    monkeypatch.chdir(ROOT)                    # python -m reproduce.studies.escape.command CMD..., in this process
    seen, trapped = {}, escape_runs.trapped    # theta*'s 41 x 41 trap grid, rolled out once for both pictures

    def once(theta, square, horizon=100):
        key = (theta.tobytes(), tuple(np.asarray(square, float)), horizon)
        if key not in seen:
            seen[key] = trapped(theta, square, horizon)
        return seen[key]
    monkeypatch.setattr(escape_runs, "trapped", once)
    assert escape.main(cmd) == 0, capsys.readouterr().err
    cells = sorted(glob.glob(str(out / "cell*_seed0.json")))
    assert len(cells) == 8 and (out / "escape_map.png").stat().st_size > 1000
    r = json.load(open(out / "cell1_0_n_seed0.json"))
    assert r["square"] == [0.1, -0.1] and len(r["returns"]) == 2 and r["theta"] == "theta.npz"
    assert r["horizon"] == 20 and r["escape_level"] == -10.0 and r["kind"] == "escape" and r["pop"] == 16
    assert r["escape_generation"] == escape_runs.escape_generation(r["returns"], horizon=20)
    stamps = [os.path.getmtime(c) for c in cells]
    assert escape.main(cmd) == 0 and [os.path.getmtime(c) for c in cells] == stamps     # skipped
    k = sum(json.load(open(c))["escape_generation"] is not None for c in cells if "_ca_" in c)
    assert f"| CA | {k}/4 |" in escape_tables.summary([str(out)])


def test_newref_weights_measure_novelty_from_the_new_reference():
    class Sched:
        rho_n, rho_q, schedule, decay_n, decay_q, delta_rho_n, delta_rho_q = 0.01, 20.0, "authors", 1.0, 1.0, 0, 0
        generations = 10                    # decay_n, decay_q: fractions of these
        mixing, distance = "product", "mean"

    b_star, b_new = np.zeros((3, 2)), np.full((3, 2), 0.5)     # old trace at 0, theta*'s new one at 0.5
    b = np.stack([np.zeros((3, 2)), np.full((3, 2), 0.5)])     # instance 0 as b*, instance 1 as theta* now
    old = remedies.remedy_weight_fn("n", b_star, Sched(), "none")(0, np.zeros(2), b)
    new = remedies.remedy_weight_fn("n", b_star, Sched(), "newref", b_new=b_new)(0, np.zeros(2), b)
    assert old[1] > old[0] and new[0] > new[1]                 # the reference decides who is novel
    assert np.allclose(new, weights.novelty_weights(weights.novelty(b, b_new), 0.01))


def _cases_run(folder, seed, avg, metric="n", **settings):
    """A `cases` run's file as escape.py writes it (two generations of return `avg`)."""
    os.makedirs(folder, exist_ok=True)
    r = dict(kind="escape", case="1", metric=metric, remedy="none", seed=seed, decay_n=1 / 3, horizon=100,
             generations=2, pop=16, average_return=avg, seconds=1.0, returns=[avg, avg],
             escape_generation=None, stopped_early=False)
    r.update(settings)
    with open(os.path.join(folder, f"case{r['case']}_{metric}_seed{seed}.json"), "w") as fh:
        json.dump(r, fh)


def test_paired_compares_the_same_seeds(tmp_path):
    for name, avgs in [("base", [-10.0, -20.0, -30.0]), ("var", [-11.0, -20.0, -35.0])]:
        for seed, avg in enumerate(avgs):
            _cases_run(tmp_path / name, seed, avg)
    line = escape_tables.paired(str(tmp_path / "base"), [str(tmp_path / "var")]).splitlines()[-1]
    # base -20 +- 5.77 (sd 10 / sqrt 3); differences -1, 0, -5: mean -2, se = sd(-1, 0, -5) / sqrt(3) = 1.53
    assert "| 3 | -20.00 +- 5.77 | -22.00 | -2.00 +- 1.53 | no |" in line


def _refused(capsys, *argv):
    """escape.main(argv)'s exit status 2 and its one line on stderr."""
    assert escape.main(list(argv)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("escape.py: refused: ") and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("text, says", [('{"kind": "escape", "metric": "n", "ret', "cannot be read (JSONDecodeError"),
                                        ("[1, 2, 3]", "it holds a JSON list, not an object"),
                                        ("NaN", "NaN is not strict JSON")])
def test_an_escape_file_that_is_no_escape_file_is_named_in_one_line(text, says, tmp_path, capsys):
    _cases_run(tmp_path, 0, -10.0)
    (tmp_path / "case1_n_seed1.json").write_text(text)
    err = _refused(capsys, "summary", str(tmp_path))
    assert f"{tmp_path / 'case1_n_seed1.json'}" in err and says in err, err


def test_non_finite_numbers_fifos_and_run_py_files_are_refused_by_the_escape_tables(tmp_path, capsys):
    _cases_run(tmp_path / "a", 0, -10.0)
    with open(tmp_path / "a" / "case1_n_seed0.json") as fh:
        text = fh.read().replace('"average_return": -10.0', '"average_return": NaN')
    (tmp_path / "a" / "case1_n_seed0.json").write_text(text)
    assert "NaN is not strict JSON" in _refused(capsys, "paired", str(tmp_path / "a"), str(tmp_path / "a"))
    _cases_run(tmp_path / "b", 0, -10.0)
    os.mkfifo(tmp_path / "b" / "case1_n_seed1.json")
    assert f"{tmp_path / 'b' / 'case1_n_seed1.json'} is a FIFO" in _refused(capsys, "summary", str(tmp_path / "b"))
    _cases_run(tmp_path / "c", 0, -10.0)
    (tmp_path / "c" / "case1_n_change1_seed0.json").write_text(json.dumps(dict(case="1", metric="n", seed=0)))
    err = _refused(capsys, "paired", str(tmp_path / "c"), str(tmp_path / "c"))
    assert "case1_n_change1_seed0.json is not an escape results file (it is run.py's results file" in err, err


def test_runs_of_another_horizon_length_or_population_are_not_paired_or_counted_together(tmp_path, capsys):
    for seed in range(2):
        _cases_run(tmp_path / "base", seed, -10.0)
        _cases_run(tmp_path / "short", seed, -12.0, horizon=50)
        _cases_run(tmp_path / "small", seed, -12.0, pop=4, decay_n=1 / 6)
        _cases_run(tmp_path / "long", seed, -12.0, generations=3, returns=[-12.0] * 3)
    for other, says in (("short", "horizon: 100 vs 50"), ("small", "pop: 16 vs 4"), ("long", "generations: 2 vs 3")):
        for command in ("paired", "summary"):
            err = _refused(capsys, command, str(tmp_path / "base"), str(tmp_path / other))
            assert "are runs of other problems" in err and says in err, err
    _cases_run(tmp_path / "base", 2, -10.0, horizon=50)           # one folder holding both
    assert "horizon: 100 vs 50" in _refused(capsys, "summary", str(tmp_path / "base"))


def test_the_committed_escape_files_stay_readable(capsys):
    """Written before escape files carried their kind: read by their names and keys."""
    d = os.path.join(ROOT, "results", "escape")
    assert escape.main(["summary", f"{d}/draws/seed0/n", f"{d}/draws/seed0/n-newref", f"{d}/map/seed0"]) == 0
    assert escape.main(["paired", f"{d}/case1/none", f"{d}/case1/window166"]) == 0
    assert escape.main(["mechanism", f"{d}/rows/authors"]) == 0
    out = capsys.readouterr().out
    assert "| IW-IES-N | 10 | -23.86 +- 4.65 | -25.73 | -1.87 +- 0.66 | no |" in out, out


# ---------------------------------------------------------------- arguments, before any work
@pytest.mark.parametrize("args, says", [
    (["trap", "--theta", "README.md"], "--theta README.md: not an .npz file holding theta and b_star"),
    (["trap", "--theta", "no-such.npz"], "--theta no-such.npz: no such file"),
    (["draws", "--methods", "n,bogus"], "--methods: 'bogus' is none of fs, ca, n, qu, mix"),
    (["cases", "--seeds", "5-2"], "--seeds 5-2: give seeds >= 0 as FROM-TO"),
    (["map", "--seeds", "x"], "--seeds x:"),
    (["draws", "--horizon", "12"], "--horizon 12: Case II's escape level needs episodes of at least 20 steps"),
    (["draws", "--horizon", "50"], "--theta seed:0 is pre-trained on 100-step episodes"),
    (["draws", "--generations", "0"], "--generations must be a positive integer"),
    (["probe", "--draw", "30"], "--draw must be one of the --n 30 draws"),
    (["map", "--grid", "0"], "--grid must be a positive integer"),
    (["trap", "--generations", "3"], "--generations does not apply to trap"),
    (["summary", "/nonexistent"], "summary: /nonexistent is not a directory"),
    (["paired", "."], "paired needs a base directory and at least one other"),
    (["bogus"], "invalid choice: 'bogus'"),
])
def test_escape_arguments_are_checked_before_any_work(args, says, tmp_path, monkeypatch, capsys):
    def no_work(*a, **kw):
        pytest.fail("pre-training started before the arguments were checked")
    monkeypatch.setattr(escape, "load_theta", no_work)
    monkeypatch.setattr(experiment, "pretrained", no_work)
    monkeypatch.chdir(ROOT)
    with pytest.raises(SystemExit) as stop:
        escape.main([*args, "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache")])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.count("\n") == 1, err
    assert err.startswith("escape.py: error: ") and says in err, err


def test_a_theta_file_of_the_wrong_shape_is_refused(tmp_path, capsys):
    bad = tmp_path / "theta.npz"
    np.savez(bad, theta=np.zeros(5), b_star=np.zeros((100, 2)))
    with pytest.raises(SystemExit):
        escape.main(["draws", "--theta", str(bad), "--out", str(tmp_path / "out"), "--cache", str(tmp_path)])
    assert f"--theta {bad}: theta has shape (5,), the policy 2 -> 128 -> 128 -> 2 has (17154,)" in capsys.readouterr().err
    np.savez(bad, theta=np.zeros(17154), b_star=np.zeros((100, 2)))
    with pytest.raises(SystemExit):
        escape.main(["draws", "--theta", str(bad), "--horizon", "20", "--out", str(tmp_path / "out"),
                     "--cache", str(tmp_path)])
    assert "b_star has shape (100, 2), not (20, 2)" in capsys.readouterr().err
