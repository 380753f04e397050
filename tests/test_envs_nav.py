"""envs_nav.py: the Gymnasium API, the geometry (brute-force checks), rewards, termination."""
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs_nav


@pytest.mark.parametrize("case", [1, 2, 3])
def test_gymnasium_check_env(case):
    env = envs_nav.make(case)
    env.set_task(env.sample_task(np.random.default_rng(0)))
    check_env(env, skip_render_check=True)


def test_unknown_case_and_bad_task():
    with pytest.raises(ValueError, match="unknown navigation case"):
        envs_nav.make(4)
    with pytest.raises(ValueError, match="8 numbers"):
        envs_nav.make(3).set_task(np.zeros(2))


def segment_meets_square(p, q, centre, half):
    """Independent reference: Liang-Barsky clipping of the segment p -> q to the square."""
    t0, t1 = 0.0, 1.0
    d = q - p
    for axis in (0, 1):
        lo, hi = centre[axis] - half, centre[axis] + half
        if d[axis] == 0:
            if not lo <= p[axis] <= hi:
                return False
            continue
        a, b = (lo - p[axis]) / d[axis], (hi - p[axis]) / d[axis]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return t0 <= t1


def segment_meets_circle(p, q, centre, r):
    d = q - p
    t = np.clip((centre - p) @ d / (d @ d), 0, 1)
    return np.hypot(*(p + t * d - centre)) <= r


def test_square_moves_refused_exactly_when_the_segment_meets_the_square():
    env = envs_nav.make(2)
    centre = np.array([0.05, -0.02])
    env.set_task(centre)
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(4000):
        p = rng.uniform(-0.45, 0.45, 2)
        if np.all(np.abs(p - centre) <= 0.3):
            continue                                            # the agent is never inside
        q = p + rng.uniform(-0.1, 0.1, 2)
        expected = segment_meets_square(p, q, centre, 0.3)
        hits += expected
        assert env.blocked(*p, *q) == expected, (p, q)
    assert hits > 200                                           # the test saw many hits


def test_corner_cutting_move_is_refused():
    env = envs_nav.make(2)
    env.set_task(np.zeros(2))
    # both end points lie outside the square; the segment cuts its corner (0.3, 0.3)
    assert env.blocked(0.26, 0.33, 0.33, 0.26)
    assert not env.blocked(0.31, 0.35, 0.35, 0.31)


def test_puddle_moves_refused_exactly_when_the_segment_meets_a_puddle():
    env = envs_nav.make(3)
    task = env.sample_task(np.random.default_rng(3))
    env.set_task(task)
    centres = task[:6].reshape(3, 2)
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(4000):
        p = rng.uniform(-0.7, 0.7, 2)
        if any(np.hypot(*(p - c)) <= r for c, r in zip(centres, env.radii)):
            continue
        q = p + rng.uniform(-0.1, 0.1, 2)
        expected = any(segment_meets_circle(p, q, c, r) for c, r in zip(centres, env.radii))
        hits += expected
        assert env.blocked(*p, *q) == expected, (p, q)
    assert hits > 100


def test_random_walks_never_enter_a_shape_or_leave_the_square():
    rng = np.random.default_rng(0)
    for case in (2, 3):
        env = envs_nav.make(case, horizon=300)
        task = env.sample_task(rng)
        env.set_task(task)
        env.reset()
        for _ in range(300):
            obs, *_ = env.step(rng.uniform(-0.1, 0.1, 2))
            assert np.all(np.abs(obs) <= 1)
            if case == 2:
                assert not np.all(np.abs(obs - task) < 0.3)
            else:
                for c, r in zip(task[:6].reshape(3, 2), env.radii):
                    assert np.hypot(*(obs - c)) >= r


def test_boundary_refuses_moves_out_of_the_unit_square():
    env = envs_nav.make(1)
    env.set_task(np.array([0.5, 0.5]))
    env.reset()
    env.x, env.y = 0.95, 0.0
    obs, *_ = env.step(np.array([0.1, 0.0]))
    np.testing.assert_array_equal(obs, [0.95, 0.0])            # refused: would reach x = 1.05
    obs, *_ = env.step(np.array([0.05, 0.02]))
    np.testing.assert_allclose(obs, [1.0, 0.02])               # x = 1 exactly is allowed


def test_reward_clipping_and_termination():
    env = envs_nav.make(1, horizon=100)
    env.set_task(np.array([0.2, -0.1]))
    env.reset()
    obs, r, term, trunc, _ = env.step(np.array([0.5, -0.03]))  # x clipped to 0.1
    np.testing.assert_allclose(obs, [0.1, -0.03])
    assert r == pytest.approx(-np.hypot(0.1, 0.07) - 0.05 * (0.1 ** 2 + 0.03 ** 2))
    assert not term and not trunc
    obs, r, term, trunc, _ = env.step(np.array([0.095, -0.065]))   # 0.005 from the goal in x and y
    assert term and not trunc
    assert r == pytest.approx(-np.hypot(0.005, 0.005) - 0.05 * (0.095 ** 2 + 0.065 ** 2))


def test_not_terminated_at_just_over_the_tolerance():
    env = envs_nav.make(1)
    env.set_task(np.array([0.0, 0.0]))
    env.reset()
    env.x = 0.0105
    _, _, term, _, _ = env.step(np.zeros(2))
    assert not term


def test_behaviour_is_padded_after_termination_and_truncated_at_h():
    env = envs_nav.make(1, horizon=10)
    env.set_task(np.array([0.2, 0.0]))
    env.reset()
    for _ in range(2):
        _, _, term, _, _ = env.step(np.array([0.1, 0.0]))
    assert term
    b = env.behaviour()
    assert b.shape == (10, 2)
    np.testing.assert_allclose(b[:3], [[0, 0], [0.1, 0], [0.2, 0]])   # start, before step 2, end
    np.testing.assert_allclose(b[3:], np.tile([0.2, 0.0], (7, 1)))
    env.reset()
    for t in range(10):
        _, _, term, trunc, _ = env.step(np.array([0.0, 0.01]))
    assert trunc and not term
    np.testing.assert_allclose(env.behaviour()[:, 1], np.arange(10) * 0.01)


def test_nan_action_gives_nan_reward_and_refused_move():
    env = envs_nav.make(2)
    env.set_task(np.zeros(2))
    env.reset()
    obs, r, *_ = env.step(np.array([np.nan, 0.0]))
    np.testing.assert_array_equal(obs, [0.0, -0.5])
    assert np.isnan(r)


def test_task_distributions():
    rng = np.random.default_rng(0)
    e1, e2, e3 = envs_nav.make(1), envs_nav.make(2), envs_nav.make(3)
    goals = np.array([e1.sample_task(rng) for _ in range(200)])
    assert np.all(np.abs(goals) <= 0.5)
    np.testing.assert_array_equal(e2.original_task(rng), [0.5, 0.5])
    assert np.all(np.abs([e2.sample_task(rng) for _ in range(100)]) <= 0.1)
    for _ in range(50):
        task = e3.sample_task(rng)
        e3.set_task(task)
        np.testing.assert_array_equal(e3.task_feature(), task)
        for c, r in zip(task[:6].reshape(3, 2), e3.radii):
            assert np.hypot(*c) > r and np.hypot(*(c - task[6:])) > r


def test_point_rule_refuses_exactly_the_moves_that_end_in_a_puddle_or_on_the_edge():
    """--puddle-rule point, the authors' check_puddle: only the new point counts, so a step
    may cut a puddle's edge (the segment rule refuses it); the box's edge itself refuses."""
    env = envs_nav.make(3, puddle_rule="point")
    seg = envs_nav.make(3)
    task = env.sample_task(np.random.default_rng(5))
    env.set_task(task)
    seg.set_task(task)
    centres = task[:6].reshape(3, 2)
    rng = np.random.default_rng(2)
    cut = 0
    for _ in range(4000):
        p = rng.uniform(-0.7, 0.7, 2)
        q = p + rng.uniform(-0.1, 0.1, 2)
        inside = any(np.hypot(*(q - c)) <= r for c, r in zip(centres, env.radii))
        assert env.blocked(*p, *q) == inside, (p, q)
        cut += seg.blocked(*p, *q) and not inside
    assert cut > 0                                   # the two rules differ where a step cuts an edge
    assert env.blocked(0.95, 0.0, 1.0, 0.0) and not seg.blocked(0.95, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError):
        envs_nav.make(3, puddle_rule="circle")
    with pytest.raises(ValueError):
        envs_nav.make(1, puddle_rule="point")


def test_authors_tasks_are_their_rows_and_their_m1(tmp_path):
    """data/authors-tasks: ten rows per case, Case III's puddles on the 0.25 grid, and run r's
    change k is row r + k - 1 (mod 10), M_1 theirs (experiment.draw_tasks, --tasks authors)."""
    from machinery import config, experiment
    for case, dim in ((1, 2), (2, 2), (3, 8)):
        rows = envs_nav.authors_rows(envs_nav.CASES[case].authors_file)
        assert rows.shape == (10, dim)
        env = envs_nav.make(case)
        assert np.array_equal(env.authors_task(13), rows[3])
        cfg = config.parse_config(["--case", str(case), "--tasks", "authors", "--env-seed", "8",
                                   "--changes", "3", "--out", str(tmp_path)])
        tasks = experiment.draw_tasks(cfg, env)
        assert np.array_equal(tasks[0], env.authors_m1)
        assert [list(t) for t in tasks[1:]] == [list(rows[8]), list(rows[9]), list(rows[0])]
    grid = envs_nav.authors_rows("navi_v3")
    assert np.all(np.isin(grid[:, :6], (-0.25, 0.0, 0.25))) and np.all(np.isin(grid[:, 6:], (-0.5, 0.0, 0.5)))
    assert list(envs_nav.GoalNav.authors_m1) == [0.25, 0.25]


@pytest.mark.parametrize("case", [1, 2, 3])
def test_gymnasium_make_gives_the_projects_environment(case):
    """Importing envs_nav registers iwies/<Case>-v0: the same environment as make(case), step for step."""
    import gymnasium
    cls = envs_nav.CASES[case]
    made = gymnasium.make(f"iwies/{cls.__name__}-v0", horizon=30)
    check_env(made.unwrapped)
    own = envs_nav.make(case, 30)
    task = own.sample_task(np.random.default_rng(case))
    own.set_task(task)
    made.unwrapped.set_task(task)
    rng = np.random.default_rng(0)
    (a, _), (b, _) = own.reset(seed=1), made.reset(seed=1)
    for _ in range(30):
        assert np.array_equal(a, b)
        action = rng.uniform(-0.1, 0.1, 2)
        (a, ra, ta, ua, _), (b, rb, tb, ub, _) = own.step(action), made.step(action)
        assert (ra, ta, ua) == (rb, tb, ub)
        if ta or ua:
            break
    assert type(made.unwrapped) is cls


def test_the_puddle_rule_is_part_of_the_pre_training_key(tmp_path, run_py):
    """A theta* pre-trained under one puddle rule is never loaded for the other."""
    tiny = ["--case", "3", "--metric", "ca", "--pretrain-generations", "1", "--generations",
            "1", "--pop", "2", "--horizon", "5", "--workers", "1", "--cache", str(tmp_path / "cache")]
    runs = [run_py(*tiny, *extra, "--out", str(tmp_path / o)) for o, extra in
            (("a", []), ("b", ["--puddle-rule", "point"]), ("c", ["--puddle-rule", "point"]))]
    assert [p.returncode for p in runs] == [0, 0, 0], runs[1].stderr
    assert "loaded" not in runs[1].stdout and "loaded" in runs[2].stdout
