"""nes.py: the policy, eqs. (8) and (13), the rank utility, seeds and the worker pool."""
import functools
import multiprocessing

import numpy as np
import pytest

import envs_nav
import nes
from machinery import pool


def test_navigation_policy_has_17154_parameters():
    assert nes.num_params(2, 2) == 17154
    theta = nes.init_theta(2, 2, np.random.default_rng(0))
    assert theta.shape == (17154,)
    layers = nes.unflatten(theta, 2, 2)
    assert [W.shape for W, _ in layers] == [(2, 128), (128, 128), (128, 2)]
    assert np.shares_memory(layers[1][0], theta)               # views, no copy


def test_mlp_against_a_direct_computation():
    rng = np.random.default_rng(1)
    theta = rng.standard_normal(nes.num_params(3, 2, (4, 5)))
    obs = rng.standard_normal(3)
    k = 0

    def take(n):
        nonlocal k
        k += n
        return theta[k - n:k]
    W1, b1 = take(12).reshape(3, 4), take(4)
    W2, b2 = take(20).reshape(4, 5), take(5)
    W3, b3 = take(10).reshape(5, 2), take(2)
    h1 = [max(0.0, sum(obs[i] * W1[i, j] for i in range(3)) + b1[j]) for j in range(4)]
    h2 = [max(0.0, sum(h1[i] * W2[i, j] for i in range(4)) + b2[j]) for j in range(5)]
    a = [np.tanh(sum(h2[i] * W3[i, j] for i in range(5)) + b3[j]) * 0.1 for j in range(2)]
    np.testing.assert_allclose(nes.mlp(nes.unflatten(theta, 3, 2, (4, 5)), obs, 0.1), a, rtol=1e-12)


def test_rank_utility_hand_computed():
    # m = 4: log2(3) - log2(k) for k = 1, 2 (k >= 3 gives <= 0), normalised, plus 1/4
    raw = np.array([np.log2(3), np.log2(3) - 1, 0, 0])
    expected_by_rank = raw / raw.sum() + 0.25
    u = nes.rank_utility([-5.0, -1.0, -9.0, -3.0])               # ranks 3, 1, 4, 2
    np.testing.assert_allclose(u, expected_by_rank[[2, 0, 3, 1]])
    assert u.sum() == pytest.approx(2.0) and np.all(u > 0)


def test_rank_utility_puts_nan_and_inf_last():
    u = nes.rank_utility([np.nan, -1.0, -np.inf, -2.0, np.inf, -3.0])
    assert np.all(np.isfinite(u))
    assert u[1] > u[3] > u[5] >= u[0] and u[5] >= u[2] and u[5] >= u[4]
    assert u[0] == u[2] == u[4] == u.min()


def test_perturbation_is_a_function_of_its_seed_only():
    a = nes.perturbation((7, 1, 0, 3, 2), 50)
    b = nes.perturbation((7, 1, 0, 3, 2), 50)
    c = nes.perturbation((7, 1, 0, 3, 3), 50)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_perturbations_look_like_independent_standard_normals():
    eps = np.array([nes.perturbation((3, 1, 0, g, k), 17154) for g in range(10) for k in range(8)],
                   dtype=float)                                             # (80, d)
    assert abs(eps.mean()) < 0.01 and abs(eps.std() - 1) < 0.01
    corr = np.corrcoef(eps)[np.triu_indices(80, 1)]
    assert np.abs(corr).max() < 6 / np.sqrt(17154)                          # ~ independent


def test_weighted_estimator_hand_computed():
    eps = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    f, w, sigma = np.array([1.0, 2.0, 3.0]), np.array([0.5, 1.0, 1.5]), 0.5
    # 1/(m sigma) sum w_i f_i eps_i = 1/1.5 * ([0.5, 0] + [0, 4] + [4.5, 4.5])
    np.testing.assert_allclose(nes.weighted_gradient(eps, f, w, sigma), np.array([5.0, 8.5]) / 1.5)
    np.testing.assert_allclose(nes.weighted_gradient(eps, f, np.ones(3), sigma),
                               f @ eps / (3 * sigma))                   # eq. (8)


def test_estimator_matches_the_analytic_gradient_of_a_quadratic():
    """Eq. (8) with raw fitness f(z) = -||z - c||^2 has expectation -2 (theta - c)."""
    rng = np.random.default_rng(0)
    d, m, sigma = 5, 40000, 0.1
    theta, c = rng.standard_normal(d), rng.standard_normal(d)
    eps = nes.antithetic(rng.standard_normal((m // 2, d)))
    f = -(((theta + sigma * eps) - c) ** 2).sum(axis=1)
    grad = nes.weighted_gradient(eps, f, np.ones(m), sigma)
    exact = -2 * (theta - c)
    assert np.linalg.norm(grad - exact) < 0.05 * np.linalg.norm(exact)


def test_antithetic_pairs():
    half = np.arange(6.0).reshape(3, 2)
    full = nes.antithetic(half)
    np.testing.assert_array_equal(full[0::2], half)
    np.testing.assert_array_equal(full[1::2], -half)


def _evolve(workers, start_method=None, generations=3):
    make_env = envs_nav.GoalNav                       # case 1, picklable
    with pool.Evaluator(make_env, workers, start_method) as ev:
        theta = nes.init_theta(2, 2, np.random.default_rng(0))
        return nes.evolve(ev, theta, np.array([0.3, -0.2]), generations, 1e-2, 0.05, 8, (5, 0, 0))


def test_results_do_not_depend_on_worker_count_or_start_method():
    theta1, r1, b1 = _evolve(1)
    for workers, method in [(2, None), (3, "spawn"), (2, "forkserver")]:
        theta2, r2, b2 = _evolve(workers, method)
        np.testing.assert_array_equal(theta1, theta2)
        assert r1 == r2
        np.testing.assert_array_equal(b1, b2)
    assert multiprocessing.active_children() == []            # no process left behind


def test_a_worker_that_raises_stops_the_run_with_its_message():
    with pytest.raises(ValueError, match="task must have 2 numbers"):
        with pool.Evaluator(envs_nav.GoalNav, 2) as ev:
            ev.evaluate(np.zeros(nes.num_params(2, 2)), np.zeros(3), [(0, 0)], 0.05)
    assert multiprocessing.active_children() == []


class NaNEnv(envs_nav.GoalNav):
    """Case I, but every policy whose first action is positive in x gets a NaN return."""

    def step(self, action):
        obs, r, term, trunc, info = super().step(action)
        return obs, (np.nan if action[0] > 0 and self.t == 1 else r), term, trunc, info


def test_nan_returns_are_ranked_worst_and_theta_stays_finite():
    with pool.Evaluator(NaNEnv, 1) as ev:
        theta = nes.init_theta(2, 2, np.random.default_rng(0))
        with pytest.warns(RuntimeWarning, match="non-finite"):
            theta, returns, _ = nes.evolve(ev, theta, np.array([0.3, 0.3]), 3, 1e-2, 0.05, 8, (1, 0, 0))
    assert np.all(np.isfinite(theta))


def test_evolve_rejects_odd_population():
    with pool.Evaluator(envs_nav.GoalNav, 1) as ev, pytest.raises(ValueError, match="even"):
        nes.evolve(ev, np.zeros(nes.num_params(2, 2)), np.zeros(2), 1, 1e-2, 0.05, 7, (0,))


def test_busy_seconds_one_entry_per_evaluation_within_its_wall_time():
    import time
    theta = nes.init_theta(2, 2, np.random.default_rng(0))
    keys = [(0, 1, 0, 0, k) for k in range(4)]
    for workers in (1, 2):
        with pool.Evaluator(envs_nav.GoalNav, workers) as ev:
            start = time.perf_counter()
            ev.evaluate(theta, np.array([0.3, 0.3]), keys, 0.05, 0)
            wall = time.perf_counter() - start
            assert len(ev.busy_seconds) == 1 and 0 < ev.busy_seconds[0] <= wall


def test_hook_sees_the_gradient_that_moves_theta():
    seen = []
    w = np.array([2.0, 0, 0, 0, 1, 1, 3, 1])
    with pool.Evaluator(envs_nav.GoalNav, 1) as ev:
        theta0 = nes.init_theta(2, 2, np.random.default_rng(0))
        theta, _, _ = nes.evolve(ev, theta0, np.array([0.3, 0.3]), 2, 1e-2, 0.05, 8, (1, 0, 0),
                                 weight_fn=lambda g, f, b: w,
                                 hook=lambda g, info: seen.append(info))
    assert len(seen) == 2
    np.testing.assert_array_equal(seen[0]["theta"], theta0)
    np.testing.assert_allclose(seen[1]["theta"], theta0 + 1e-2 * seen[0]["grad"])
    np.testing.assert_allclose(theta, seen[1]["theta"] + 1e-2 * seen[1]["grad"])
    info = seen[0]
    np.testing.assert_array_equal(info["w"], w)
    plain = nes.weighted_gradient(info["eps"], info["u"], np.ones(8), info["sigma"])
    assert not np.allclose(info["grad"], plain)                    # the weights changed it
    np.testing.assert_array_equal(info["eps"], nes.generation_eps(nes.generation_keys((1, 0, 0), 0, 8), theta0.size))
    np.testing.assert_array_equal(info["u"], nes.rank_utility(info["f"]))
    assert info["b"].shape == (8, 100, 2)


def _square_plus_x(env, shared, item):            # module level: it pickles by name
    return item * item + shared


def test_map_keeps_item_order_on_any_worker_count():
    for workers in (1, 2, 3):
        with pool.Evaluator(envs_nav.GoalNav, workers) as ev:
            assert ev.map(_square_plus_x, 10, list(range(7))) == [k * k + 10 for k in range(7)]
            assert ev.map(_square_plus_x, 0, [3]) == [9]


def test_one_task_per_pair_equals_evaluating_each_pair_on_its_own_task():
    theta = nes.init_theta(2, 2, np.random.default_rng(0))
    keys = [(0, 9, k) for k in range(3)]
    tasks = [np.array([0.1 * k, -0.2]) for k in range(4)]
    with pool.Evaluator(envs_nav.GoalNav, 2) as ev:
        r_theta, _, f, _ = ev.evaluate(theta, tasks, keys, 0.05, 0)
        assert r_theta == ev.evaluate(theta, tasks[0], [], 0.05, 0)[0]
        for k, key in enumerate(keys):
            np.testing.assert_array_equal(f[2 * k:2 * k + 2], ev.evaluate(theta, tasks[k + 1], [key], 0.05, 0)[2])
        assert len(set(f[::2])) == 3                   # the tasks differ, so do the returns
        with pytest.raises(ValueError, match="4 tasks for 2 pairs"):
            ev.evaluate(theta, tasks, keys[:2], 0.05, 0)


class _HP:                                         # the settings nes.iwies reads
    pop, sigma, fitness = 4, 0.05, "utility"
    pretrain_generations, pretrain_lr, generations, lr = 3, 1e-2, 2, 1e-2


def test_algorithm_2_chains_theta_star_and_its_behaviour_through_the_changes():
    """Change k starts from theta*_k and weights by b(pi_theta*_k), both from change k - 1
    (t = 1: pre-training); FS starts each change from a fresh random theta instead."""
    tasks = [np.array([0.2, 0.2]), np.array([-0.3, 0.1]), np.array([0.1, -0.4])]
    seen, behaviours = [], []

    def make_weight_fn(metric, b_star, hp):
        behaviours.append(b_star)
        return lambda g, f, b: np.ones(len(f))

    with pool.Evaluator(lambda: envs_nav.make(1, 10), 1) as ev:
        theta1, b1, _ = nes.pretrain(ev, tasks[0], _HP, 7)
        out = list(nes.iwies(ev, tasks, "n", _HP, 7, hook=lambda k: (lambda g, info: seen.append(info)) if k else None,
                             make_weight_fn=make_weight_fn))
        fs = list(nes.iwies(ev, tasks, "fs", _HP, 7, start=(theta1, b1), hook=lambda k: lambda g, i: seen.append(i)))
    assert [k for k, *_ in out] == [1, 2] and [k for k, *_ in fs] == [1, 2]
    np.testing.assert_array_equal(seen[0]["theta"], theta1)            # change 1 from theta*_1
    np.testing.assert_array_equal(behaviours[0], b1)                    # weighted by b(pi_theta*_1)
    np.testing.assert_array_equal(seen[2]["theta"], out[0][1])         # change 2 from theta*_2
    np.testing.assert_array_equal(behaviours[1], out[0][3])
    assert not np.array_equal(seen[4]["theta"], theta1)                 # FS: from scratch
    assert not np.array_equal(seen[6]["theta"], seen[4]["theta"])       # a new one per change
    assert len(out[0][2]) == _HP.generations


def test_novelty_reference_new_is_theta_stars_behaviour_in_the_new_environment():
    """--novelty-ref new (-N and -Mix): eq. (14)'s reference is theta*'s own episode in M_2
    from generation 0's start; 'old' (the paper's) is b(pi_theta*_1); other metrics ignore it."""
    tasks = [np.array([0.5, 0.5]), np.array([0.0, -0.1])]     # Case II: the square moves onto the start
    refs = {}

    def make_weight_fn(metric, b_star, hp):
        refs[(metric, getattr(hp, "novelty_ref", "old"))] = b_star
        return None

    class HP(_HP):
        novelty_ref = "new"
    with pool.Evaluator(functools.partial(envs_nav.make, 2, 20), 1) as ev:
        theta1, b1, _ = nes.pretrain(ev, tasks[0], _HP, 7)
        for hp, metric in ((HP, "n"), (HP, "qu"), (_HP, "n")):
            list(nes.iwies(ev, tasks, metric, hp, 7, start=(theta1, b1), make_weight_fn=make_weight_fn))
        env = envs_nav.make(2, 20)
        env.set_task(tasks[1])
        _, b_new = nes.rollout(env, theta1, seed=nes.reset_seed((7, 1, 1), 0))
    np.testing.assert_array_equal(refs[("n", "new")], b_new)
    assert not np.allclose(b_new, b1)                  # the square stops theta* in M_2, ...
    np.testing.assert_array_equal(refs[("qu", "new")], b1)   # ... qu has no novelty to refer
    np.testing.assert_array_equal(refs[("n", "old")], b1)         # hp without novelty_ref: the paper's
    with pytest.raises(ValueError, match="novelty reference"):
        nes.novelty_reference(None, theta1, b1, tasks[1], (7, 1, 1), "newest")
