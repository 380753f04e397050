"""Speed of one ES generation at the paper's settings, measured in one run (not a test).

    python benchmark.py                 # Cases I and II, --workers 1 and 2
    python benchmark.py --generations 50 --cases 1
    python benchmark.py --robots swimmer hopper halfcheetah --cases
    python benchmark.py --machine --cases   # noise table, parallel slowdown, GIL switch interval

Prints, per case and worker count, seconds per generation of nes.evolve with IW-IES-Mix
weights (m = 16, sigma = 0.05, H = 100, the 17,154-parameter MLP), the speed-up against
the authors' code (measured on this kind of machine at Case I's settings: 0.60 s per
generation with 1 worker, 0.40 s with 2), and the share of a generation spent outside
the rollouts: rebuilding noise, weights, the update and the transfer to and from workers.
"Inside rollouts" is the time the slowest worker of each generation spent evaluating its
share of the population (Evaluator.busy_seconds, measured in the worker); the rest is the
parent's noise, weights and update, the transfer, and waiting.  Two processes on this
machine run each about 25% slower than one alone (shared caches), which no pool can fix.

For the robots it prints the microseconds per environment step against a bare
`mujoco.mj_step` loop with the same frame skip (the ratio is the environment's overhead),
and seconds per generation at each worker count with the speed-up of the last over the
first.
"""
import argparse
import functools
import time

import numpy as np

import envs_nav
import nes
import weights

AUTHORS_S_PER_GEN = {1: 0.60, 2: 0.40}           # their Case I numbers (NOTES.md, issue 2)


class Mix:                                      # the temperature settings of Case II
    rho_n, rho_q, schedule, mixing = 0.01, 20.0, "authors", "product"
    decay_n, decay_q, delta_rho_n, delta_rho_q = 1e9, 1e9, 0.0, 0.0


def population(case, seed=0, pop=16, sigma=0.05):
    env = envs_nav.make(case)
    rng = np.random.default_rng(seed)
    task = env.sample_task(rng)
    theta = nes.init_theta(2, 2, rng)
    keys = [(seed, 9, 0, 0, k) for k in range(pop // 2)]
    return env, task, theta, keys


def time_outside_parts(env, task, theta, keys, sigma=0.05, repeats=20):
    """Seconds of the non-rollout parts done in the parent: noise, weights, update."""
    m = 2 * len(keys)
    f = np.random.default_rng(0).normal(-50, 10, m)
    b = np.random.default_rng(1).uniform(-1, 1, (m, env.horizon, 2))
    b_star = b[0]
    weight_fn = weights.make_weight_fn("mix", b_star, Mix)
    parts = {"noise": 0.0, "weights": 0.0, "update": 0.0}
    for _ in range(repeats):
        t0 = time.perf_counter()
        eps = nes.antithetic(np.array([nes.perturbation(k, theta.size) for k in keys]))
        t1 = time.perf_counter()
        w = weight_fn(0, f, b)
        u = nes.rank_utility(f)
        t2 = time.perf_counter()
        nes.gradient_step(theta, nes.weighted_gradient(eps, u, w, sigma), 1e-3)
        t3 = time.perf_counter()
        parts["noise"] += (t1 - t0) / repeats
        parts["weights"] += (t2 - t1) / repeats
        parts["update"] += (t3 - t2) / repeats
    return parts


def time_generation(make_env, task, theta, workers, generations, weight_fn=None):
    """(seconds per generation, seconds of it the slowest worker spent evaluating)."""
    with nes.Evaluator(make_env, workers) as ev:
        nes.evolve(ev, theta, task, 2, 1e-3, 0.05, 16, (0, 1, 0), weight_fn)       # warm up
        ev.busy_seconds.clear()
        start = time.perf_counter()
        nes.evolve(ev, theta, task, generations, 1e-3, 0.05, 16, (0, 1, 0), weight_fn)
        elapsed = time.perf_counter() - start
    # evolve runs one extra evaluation of theta at the end: 1/17 of a generation
    per = generations + 1 / 17
    return elapsed / per, sum(ev.busy_seconds) / per


def time_robot_steps(robot, steps=2000):
    """(us per env.step, us per bare mj_step of frame_skip substeps), best of 5 blocks."""
    import mujoco
    import envs_mujoco
    env = envs_mujoco.make(robot)
    theta = nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0],
                           np.random.default_rng(0))
    layers = nes.unflatten(theta, env.observation_space.shape[0], env.action_space.shape[0])
    actions = [nes.mlp(layers, env.reset(seed=i)[0], 1.0) for i in range(steps)]
    bare = mujoco.MjData(env.model)
    best_env = best_bare = np.inf
    for _ in range(5):
        env.reset(seed=0)
        start = time.perf_counter()
        for a in actions[:steps // 5]:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset(seed=0)
        best_env = min(best_env, (time.perf_counter() - start) / (steps // 5))
        mujoco.mj_resetData(env.model, bare)
        start = time.perf_counter()
        for a in actions[:steps // 5]:
            bare.ctrl[:] = a
            mujoco.mj_step(env.model, bare, nstep=env.frame_skip)
        best_bare = min(best_bare, (time.perf_counter() - start) / (steps // 5))
    return best_env * 1e6, best_bare * 1e6


def time_robot_generation(robot, workers, generations):
    import envs_mujoco
    env = envs_mujoco.make(robot)
    theta = nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0],
                           np.random.default_rng(0))
    with nes.Evaluator(functools.partial(envs_mujoco.make, robot), workers) as ev:
        nes.evolve(ev, theta, np.array([0.5]), 1, 1e-3, 0.05, 16, (0, 1, 0))      # warm up
        start = time.perf_counter()
        nes.evolve(ev, theta, np.array([0.5]), generations, 1e-3, 0.05, 16, (0, 1, 0))
        return (time.perf_counter() - start) / (generations + 1 / 17)


def robots(names, workers, generations):
    print(f"{'robot':>11} {'us/step':>8} {'bare':>8} {'ratio':>6}   s/gen at workers "
          + ", ".join(map(str, workers)) + "   speed-up")
    for robot in names:
        env_us, bare_us = time_robot_steps(robot)
        per_gen = [time_robot_generation(robot, w, generations) for w in workers]
        gens = ", ".join(f"{t:.4f}" for t in per_gen)
        print(f"{robot:>11} {env_us:8.1f} {bare_us:8.1f} {env_us / bare_us:6.2f}   {gens}"
              f"   {per_gen[0] / per_gen[-1]:.2f}x")


def _rollouts_alone(n):
    """ms per Case I rollout of a fixed theta, n rollouts in this process."""
    env, task, theta, _ = population(1)
    env.set_task(task)
    start = time.perf_counter()
    for _ in range(n):
        nes.rollout(env, theta, 0)
    return (time.perf_counter() - start) / n * 1e3


def machine(repeats=3):
    """The three facts README's Speed section rests on, measured here."""
    import multiprocessing
    import sys
    nes.noise_table()
    n = 2000
    start = time.perf_counter()
    for _ in range(n):
        np.random.default_rng((1, 2, 3, 4, 5)).standard_normal(17154)
    fresh = (time.perf_counter() - start) / n * 1e6
    start = time.perf_counter()
    for _ in range(n):
        nes.perturbation((1, 2, 3, 4, 5), 17154)
    table = (time.perf_counter() - start) / n * 1e6
    print(f"one perturbation (d = 17,154): {fresh:.0f} us of fresh normals, {table:.1f} us from the table")
    alone = _rollouts_alone(200)
    with multiprocessing.get_context("fork").Pool(2) as pool:
        both = pool.map(_rollouts_alone, [200, 200])
    print(f"Case I rollout: {alone:.2f} ms in one process alone, "
          f"{np.mean(both):.2f} ms each in two at once ({np.mean(both) / alone - 1:+.0%})")
    env, task, theta, keys = population(1)
    with nes.Evaluator(functools.partial(envs_nav.make, 1), 2) as ev:   # sets 1 ms itself
        for _ in range(5):
            ev.evaluate(theta, task, keys, 0.05, 0)
        for _ in range(repeats):
            for interval in (0.005, 0.001):
                sys.setswitchinterval(interval)
                ev.busy_seconds.clear()
                start = time.perf_counter()
                for _ in range(60):
                    ev.evaluate(theta, task, keys, 0.05, 0)
                wall = (time.perf_counter() - start) / 60
                print(f"2 workers, GIL switch interval {interval * 1e3:.0f} ms: evaluate "
                      f"{wall * 1e3:.2f} ms, {1 - np.mean(ev.busy_seconds) / wall:.1%} of it "
                      "outside the slowest worker's evaluation")


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--generations", type=int, default=100)
    parser.add_argument("--cases", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--robots", nargs="*", default=[],
                        choices=["swimmer", "hopper", "halfcheetah"])
    parser.add_argument("--machine", action="store_true",
                        help="noise-table cost, two-process slowdown, switch-interval A/B")
    args = parser.parse_args()
    if args.machine:
        machine()
    if args.robots:
        robots(args.robots, args.workers, max(5, args.generations // 5))
    if not args.cases:
        return
    print(f"{'case':>4} {'workers':>7} {'s/gen':>8} {'vs authors':>10} {'outside rollouts':>16}"
          f"   (parent: noise, weights, update, ms)")
    nes.noise_table()                              # built once, outside every timing
    for case in args.cases:
        env, task, theta, keys = population(case)
        weight_fn = weights.make_weight_fn("mix", np.zeros((env.horizon, 2)), Mix)
        parts = time_outside_parts(env, task, theta, keys)
        make_env = functools.partial(envs_nav.make, case)
        for w in args.workers:
            per_gen, inside = time_generation(make_env, task, theta, w, args.generations, weight_fn)
            outside = 1 - inside / per_gen
            ref = AUTHORS_S_PER_GEN.get(w)
            speedup = f"{ref / per_gen:9.1f}x" if ref else f"{'-':>10}"
            ms = ", ".join(f"{v * 1e3:.2f}" for v in parts.values())
            print(f"{case:>4} {w:>7} {per_gen:8.4f} {speedup} {outside:15.1%}   ({ms})")
    print("\nvs authors: their Case I s/gen at the same worker count divided by ours.")


if __name__ == "__main__":
    main()
