"""The fast paths give the readable path's numbers: pool.rollouts (lockstep) against
nes.rollout, the lockstep Evaluator against lockstep=False on any worker count, and
pool='ray' against the multiprocessing pool.  No timings here: benchmark.py measures."""
import functools
import warnings

import numpy as np
import pytest

import baselines
import envs_mujoco
import envs_nav
import nes
from machinery import pool

H = 30                                   # a short horizon keeps these tests fast


def _make(name):
    if name in envs_mujoco.ROBOTS:
        return functools.partial(envs_mujoco.make, name, H)
    return functools.partial(envs_nav.make, name, H)


def _population(make_env, K, sigma, seed=0):
    env = make_env()
    rng = np.random.default_rng(seed)
    theta = nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0], rng)
    return theta + sigma * rng.standard_normal((K, theta.size)), env.sample_task(rng)


@pytest.mark.parametrize("name", [1, 2, 3, "swimmer", "hopper", "halfcheetah"])
def test_lockstep_rollouts_equal_readable_rollouts_bit_for_bit(name):
    make_env = _make(name)
    thetas, task = _population(make_env, 5, sigma=0.5 if name == "hopper" else 0.05)
    envs = [make_env() for _ in thetas]
    for env in envs:
        env.set_task(task)
    fast = pool.rollouts(envs, thetas, seed=7)
    readable, lengths = [], []
    for theta in thetas:
        readable.append(nes.rollout(envs[0], theta, seed=7))
        lengths.append(envs[0].t)
    for (r1, b1), (r2, b2) in zip(fast, readable):
        assert r1 == r2                               # exactly, not approximately
        assert np.array_equal(b1, b2)
    if name == "hopper":                 # some episodes ended early: finished rows are skipped
        assert min(lengths) < H and len(set(lengths)) > 1


@pytest.mark.parametrize("case, rule", [(1, "segment"), (2, "segment"), (3, "segment"), (3, "point")])
def test_navigation_batch_equals_envs_nav_step_at_walls_shapes_goals_and_nan(case, rule):
    """navbatch.Batch (every episode of a batch in one numpy step) against envs_nav's own
    step, bit for bit, where the batch must ask the environment: large perturbations that
    drive the agents into the walls and shapes, a task of its own per episode, episodes
    that reach the goal at once (a zero policy beside the goal) and a NaN policy."""
    make_env = functools.partial(envs_nav.make, case, 60, rule)
    env, rng = make_env(), np.random.default_rng(case)
    theta = nes.init_theta(2, 2, rng)
    thetas = np.vstack([theta + sigma * rng.standard_normal((12, theta.size)) for sigma in (0.05, 1.0, 5.0)]
                       + [np.zeros((2, theta.size)), np.full((1, theta.size), np.nan)])
    tasks = [env.sample_task(rng) for _ in thetas]
    for k in (-3, -2):                                  # the goal within GOAL_TOL of the start
        tasks[k] = np.array([*tasks[k][:-2], *(env.start + [0.004, -0.003])])
        if case == 2:                                   # (Case II's goal is fixed: its square anywhere)
            tasks[k] = np.array([0.6, 0.6])
    envs, asked = [make_env() for _ in thetas], []
    for e, task in zip(envs, tasks):
        e.set_task(task)
        e.blocked = lambda *move, e=e: asked.append(type(e).blocked(e, *move)) or asked[-1]
    assert pool.navbatch.applies(envs)
    fast = pool.rollouts(envs, thetas, seed=3)
    assert False in asked and (True in asked or case == 1)    # moves near an edge went to envs_nav
    for theta, task, e, (r, b) in zip(thetas, tasks, envs, fast):
        env.set_task(task)
        r0, b0 = nes.rollout(env, theta, seed=3)
        assert (r == r0 or (np.isnan(r) and np.isnan(r0))) and np.array_equal(b, b0)
        assert (e.t, e.x, e.y) == (env.t, env.x, env.y)    # each env left as its own steps leave it
    lengths = [e.t for e in envs]
    if case != 2:
        assert min(lengths) < 60 and max(lengths) == 60     # some ended at the goal, others ran on
    assert np.isnan(fast[-1][0])
    positions = np.concatenate([b for _, b in fast[12:36]])
    assert np.abs(positions).max() > 0.9                    # the walls were reached


def _evolve(make_env, workers, policy=nes.mlp_policy, init=None, **kw):
    env = make_env()
    rng = np.random.default_rng(3)
    dims = env.observation_space.shape[0], env.action_space.shape[0]
    theta = (init or nes.init_theta)(*dims, rng)
    tasks = baselines.task_stream(env.sample_task, 8, (0, 5, 0))      # a task per pair
    seen = []
    with pool.Evaluator(make_env, workers, policy=policy, **kw) as ev:
        theta, returns, b = nes.evolve(ev, theta, tasks, 3, 1e-2, 0.05, 8, (0, 1, 0),
                                       hook=lambda g, info: seen.append((info["f"], info["b"])))
        n_envs = len(ev.envs)
    return theta, returns, b, seen, n_envs


def _same(a, b):
    (t1, r1, b1, s1, _), (t2, r2, b2, s2, _) = a, b
    assert np.array_equal(t1, t2) and r1 == r2 and np.array_equal(b1, b2)
    for (f1, bb1), (f2, bb2) in zip(s1, s2):
        assert np.array_equal(f1, f2) and np.array_equal(bb1, bb2)


@pytest.mark.parametrize("name", [2, "hopper"])
def test_lockstep_evaluator_equals_readable_on_any_worker_count(name):
    readable = _evolve(_make(name), 1, lockstep=False)
    assert readable[4] == 1                              # the readable path uses one env
    for workers in (1, 2, 3):
        fast = _evolve(_make(name), workers)
        _same(fast, readable)
    assert _evolve(_make(name), 1)[4] == 8 + 1         # one env per episode, built once, kept


def test_other_policies_take_the_readable_path():
    make_env = _make(1)
    runs = [_evolve(make_env, w, policy=baselines.hist_policy, init=baselines.init_hist,
                    lockstep=lockstep) for w, lockstep in [(1, False), (1, True), (2, True)]]
    assert runs[1][4] == 1                               # no lockstep environments were built
    _same(runs[1], runs[0])
    _same(runs[2], runs[0])


def test_unknown_pool_is_refused():
    with pytest.raises(ValueError, match="pool"):
        pool.Evaluator(_make(1), 2, pool="dask")


def test_ray_pool_equals_the_multiprocessing_pool(ray_session):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)      # Ray's own imports
        on_ray = _evolve(_make("swimmer"), 2, pool="ray")
    _same(on_ray, _evolve(_make("swimmer"), 2, pool="mp"))
