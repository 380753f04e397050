"""baselines.py: the LSTM, SO-CMA's search, ES-MAML's inner step, the task distributions."""
import numpy as np
import pytest

import baselines as B
import envs_nav
import nes
from machinery import pool


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


def test_lstm_against_a_direct_step_by_step_computation():
    obs_dim, act_dim = 3, 2
    rng = np.random.default_rng(0)
    theta = rng.standard_normal(B.hist_num_params(obs_dim, act_dim)) * 0.3
    window = rng.standard_normal((4, obs_dim))
    p = B.unflatten_hist(theta, obs_dim, act_dim)
    h, c = np.zeros(64), np.zeros(64)
    for x in window:                                    # unit by unit, gate by gate
        e = np.array([max(0.0, sum(x[j] * p["We"][j, u] for j in range(obs_dim)) + p["be"][u])
                      for u in range(64)])
        gate = {}
        for q, name in enumerate("ifgo"):
            cols = slice(64 * q, 64 * (q + 1))
            gate[name] = e @ p["Wx"][:, cols] + h @ p["Wh"][:, cols] + p["b"][cols]
        c = _sigmoid(gate["f"]) * c + _sigmoid(gate["i"]) * np.tanh(gate["g"])
        h = _sigmoid(gate["o"]) * np.tanh(c)
    expected = np.tanh(np.maximum(h, 0) @ p["Wo"] + p["bo"]) * np.array([0.1, 2.0])
    np.testing.assert_allclose(B.lstm_forward(p, window, np.array([0.1, 2.0])), expected, rtol=1e-12)


def test_hist_policy_acts_on_the_last_five_observations():
    env = envs_nav.GoalNav(horizon=12)
    theta = B.init_hist(2, 2, np.random.default_rng(1))
    p = B.unflatten_hist(theta, 2, 2)
    assert B.hist_num_params(2, 2) == theta.size == 33346
    act = B.hist_policy(theta, env)
    seen = []
    for t in range(8):
        obs = np.array([0.01 * t, -0.02 * t])
        seen.append(obs)
        a = act(obs)
        np.testing.assert_allclose(a, B.lstm_forward(p, np.array(seen[-5:]), env.action_space.high),
                                   rtol=1e-12)
    # a window of 5 is not the same as a window of 6 (the window really is cut)
    assert not np.allclose(a, B.lstm_forward(p, np.array(seen[-6:]), env.action_space.high))


def test_es_maml_inner_step_equals_one_plain_nes_generation():
    env = envs_nav.GoalNav()
    theta = nes.init_theta(2, 2, np.random.default_rng(2))
    task = np.array([0.3, -0.2])
    inner = B.inner_step(env, theta, task, 0.05, 8, 1e-2, (4, 2))
    with pool.Evaluator(envs_nav.GoalNav, 1) as ev:
        plain = nes.evolve(ev, theta, task, 1, 1e-2, 0.05, 8, (4, 2))[0]
    np.testing.assert_array_equal(inner, plain)
    assert not np.array_equal(inner, theta)


def goal_seeker(k=10.0):
    """A hand-built MLP over [x, y, mu_x, mu_y] that heads for mu: a = 0.1 tanh(k (mu - s))."""
    theta = np.zeros(nes.num_params(4, 2))
    (W1, _), (W2, _), (W3, _) = nes.unflatten(theta, 4, 2)
    for axis in range(2):                  # units 2 axis, 2 axis + 1: relu(+-(mu - s))
        for sign, u in ((1.0, 2 * axis), (-1.0, 2 * axis + 1)):
            W1[axis, u], W1[2 + axis, u] = -sign, sign
            W2[u, u] = 1.0
            W3[u, axis] = sign * k
    return theta


def test_so_cma_finds_the_true_goal_with_a_good_universal_policy():
    make = lambda: B.WithFeature(envs_nav.GoalNav())        # noqa: E731
    goal = np.array([0.31, -0.22])
    with pool.Evaluator(make, 1) as ev:
        ev.env.set_task(goal)
        r_true = nes.rollout(ev.env, goal_seeker())[0]
        returns, mu = B.so_cma_search(ev, goal_seeker(), goal, 40, (-0.5, 0.5), (0, 1, 1))
    assert np.abs(mu - goal).max() < 0.02, mu
    assert returns[-1] > returns[0] and returns[-1] > r_true - 0.5


def test_with_feature_appends_the_true_feature_or_the_candidate():
    env = B.WithFeature(envs_nav.ObstacleNav())
    env.set_task(np.array([0.05, -0.02]))
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs, [0.0, -0.5, 0.05, -0.02])
    env.mu = np.array([0.1, 0.1])
    obs = env.step(np.zeros(2))[0]
    np.testing.assert_array_equal(obs[2:], [0.1, 0.1])
    assert env.observation_space.shape == (4,)


def test_task_streams_repeat_and_follow_their_distribution():
    env = envs_nav.PuddleNav()
    for case, low, high in [("1", -0.5, 0.5), ("2", -0.5, 0.5), ("3", -0.5, 0.5)]:
        tasks = B.task_stream(B.train_sampler(case, env), 8, (0, 10, 0))
        a, b = tasks(3), tasks(3)
        assert len(a) == 5 and all(np.array_equal(x, y) for x, y in zip(a, b))
        assert not np.array_equal(tasks(4)[1], a[1])
        assert all(low <= x.min() and x.max() <= high for x in a)
    quadrant = B.task_stream(B.train_sampler("1", env, discrepancy=True), 8, (0, 10, 0))
    assert all(np.all(t >= 0) for g in range(5) for t in quadrant(g))
    tasks = B.discrepancy_tasks(np.random.default_rng(0), 20)
    assert np.all(tasks[0] >= 0) and all(np.all(t <= 0) for t in tasks[1:])


def test_es_maml_meta_training_is_deterministic_across_worker_counts():
    theta = nes.init_theta(2, 2, np.random.default_rng(3))
    tasks = B.task_stream(B.train_sampler("1", None), 4, (0, 13, 0))
    out = []
    for workers in (1, 2):
        with pool.Evaluator(envs_nav.GoalNav, workers) as ev:
            out.append(B.meta_train(ev, theta, tasks, 2, 1e-2, 0.05, 4, (0, 13, 0)))
    np.testing.assert_array_equal(out[0][0], out[1][0])
    assert out[0][1] == out[1][1]
    assert not np.array_equal(out[0][0], theta)


@pytest.mark.parametrize("name", B.BASELINES)
def test_every_method_pretrains_and_transfers(name):
    class Cfg:
        case, pop, sigma, generations, lr, pretrain_lr = "1", 4, 0.05, 2, 1e-2, 1e-2
    m = B.METHODS[name]
    with pool.Evaluator(m.env_factory(envs_nav.GoalNav), 1, policy=m.policy) as ev:
        theta0 = m.init_theta(ev.env, np.random.default_rng(0))
        theta, pre = m.pretrain(ev, theta0, B.task_stream(B.train_sampler("1", ev.env), 4, (0, 9, 0)),
                                Cfg, (0, 9, 0))
        after = m.transfer(ev, theta, np.array([-0.3, 0.2]), Cfg, (0, 1, 1))
    assert len(pre) == len(after) == 2 and np.all(np.isfinite(pre + after))
    assert not np.array_equal(theta, theta0)
