"""Speed of one ES generation at the paper's settings, measured in one run (not a test).

    python -m reproduce.speed.benchmark                 # Cases I and II, --workers 1 and 2, both paths
    python -m reproduce.speed.benchmark --generations 50 --cases 1
    python -m reproduce.speed.benchmark --robots swimmer hopper halfcheetah --cases
    python -m reproduce.speed.benchmark --shares --cases    # where a rollout's time goes, per environment
    python -m reproduce.speed.benchmark --ray halfcheetah --cases   # Ray's Pool against multiprocessing's
    python -m reproduce.speed.benchmark --machine --cases   # noise table, parallel slowdown, GIL switch interval
    python -m reproduce.speed.benchmark --protocol --cases  # CPU-hours of the paper's whole protocol (cost.py)

Prints, per case, worker count and path (lockstep: pool.rollouts, the default; readable:
nes.rollout per episode, Evaluator(lockstep=False)), seconds per generation of nes.evolve
with IW-IES-Mix weights (m = 16, sigma = 0.05, H = 100, the 17,154-parameter MLP), the
speed-up against the authors' code (measured on this kind of machine at Case I's
settings: 0.60 s per generation with 1 worker, 0.40 s with 2, 0.35 s with their default
16), and the share of a generation spent outside the rollouts: rebuilding noise,
weights, the update and the transfer to and from workers.  "Inside rollouts" is the
time the slowest worker of each generation spent evaluating its share of the population
(Evaluator.busy_seconds, measured in the worker); the rest is the parent's noise,
weights and update, the transfer, and waiting.  Two processes on this machine run each
up to 38% slower than one alone (shared caches and host), which no pool can fix.  Every
timing is a median over --rounds interleaved rounds (timers.interleaved).

For the robots it prints the microseconds per environment step against a bare
`mujoco.mj_step` loop with the same frame skip (the ratio is the environment's overhead),
and seconds per generation at each worker count with the speed-up of the last over the
first.  --shares splits the wall time of a worker's share of rollouts (9 episodes) into
the physics (mujoco.mj_step, or pymunk's segment queries for navigation), the rest of
env.step, and the policy (forward pass and loop), by timing wrappers around each.
All times are wall-clock; ratios printed by one run are what holds on a loaded machine.
"""
import argparse
import functools
import importlib.util
import sys
import time

import numpy as np

from reproduce.speed import cost
import envs_nav
import nes
from machinery import config
from machinery import pool
from reproduce.speed.timers import (Clock, GenerationTimer, Mix, interleaved, population,  # noqa: F401
                                   seconds_per_generation, speedup, timed_module, timed_rounds)
import weights

AUTHORS_S_PER_GEN = {1: 0.60, 2: 0.40, 16: 0.35}  # their Case I numbers (docs/paper-notes.md)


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


def robot_timer(robot, workers, generations, **kw):
    """A GenerationTimer of plain NES on `robot` at v_g = 0.5; kw: Evaluator's keywords."""
    import envs_mujoco
    env = envs_mujoco.make(robot)
    theta = nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0],
                           np.random.default_rng(0))
    return GenerationTimer(functools.partial(envs_mujoco.make, robot), np.array([0.5]), theta,
                           workers, generations, **kw)


def robots(names, workers, generations, rounds=5):
    print(f"{'robot':>11} {'us/step':>8} {'bare':>8} {'ratio':>6}   {'path':>8}   s/gen at workers "
          + ", ".join(map(str, workers)) + f"   speed-up   (medians of {rounds} interleaved rounds)")
    for robot in names:
        env_us, bare_us = time_robot_steps(robot)
        for path, lockstep in (("readable", False), ("lockstep", True)):
            per_gen = seconds_per_generation(
                [robot_timer(robot, w, generations, lockstep=lockstep) for w in workers], rounds)
            gens = ", ".join(f"{np.median(t):.4f}" for t in per_gen)
            head = f"{robot:>11} {env_us:8.1f} {bare_us:8.1f} {env_us / bare_us:6.2f}" if lockstep is False \
                else " " * 35
            print(f"{head}   {path:>8}   {gens}   {speedup(per_gen[0], per_gen[-1]):.2f}x")


# ---------------------------------------------------------------- where a rollout's time goes
make_env_of = cost.make_env_of


def rollout_shares(name, lockstep, K=9, repeats=5):
    """(seconds per episode, share in the physics, share in the rest of env.step, share
    in the policy and loop) over `repeats` rounds of K episodes of theta +- sigma eps,
    the share of one of 2 workers at m = 16."""
    make_env = make_env_of(name)
    envs = [make_env() for _ in range(K)]
    od, ad = envs[0].observation_space.shape[0], envs[0].action_space.shape[0]
    theta = nes.init_theta(od, ad, np.random.default_rng(0))
    eps = [nes.perturbation((0, 9, 0, 0, k), theta.size) for k in range(K // 2)]
    thetas = np.array([theta] + [theta + s * 0.05 * e for e in eps for s in (1, -1)])
    task = envs[0].sample_task(np.random.default_rng(1))
    physics, stepping = Clock(), Clock()
    patched = []
    for env in envs:
        env.set_task(task)
        env.step = stepping.wrap(env.step)
        if hasattr(env, "space"):                         # navigation: pymunk's queries
            env.space.segment_query_first = physics.wrap(env.space.segment_query_first)
    if not hasattr(envs[0], "space"):                     # robots: mujoco.mj_step
        import envs_mujoco
        patched = [envs_mujoco, envs_mujoco.mujoco]
        envs_mujoco.mujoco = timed_module(envs_mujoco.mujoco, "mj_step", physics)
    try:
        pool.rollouts(envs, thetas, 0) if lockstep else [nes.rollout(envs[0], t, 0) for t in thetas]
        physics.seconds = stepping.seconds = 0.0                        # after a warm-up
        start = time.perf_counter()
        for r in range(repeats):
            if lockstep:
                pool.rollouts(envs, thetas, r)
            else:
                for t in thetas:
                    nes.rollout(envs[0], t, r)
        total = time.perf_counter() - start
    finally:
        if patched:
            patched[0].mujoco = patched[1]
    return (total / (K * repeats), physics.seconds / total,
            (stepping.seconds - physics.seconds) / total, 1 - stepping.seconds / total)


def shares(names):
    print("share of rollout wall time (9 episodes, one worker's share at m = 16):")
    print(f"{'env':>11} {'path':>8} {'ms/episode':>10} {'physics':>8} {'env rest':>8} {'policy':>8}"
          "   (physics: mj_step, or pymunk segment queries)")
    for name in names:
        for path, lockstep in (("readable", False), ("lockstep", True)):
            per, phys, rest, policy = rollout_shares(name, lockstep)
            label = f"case {name}" if str(name).isdigit() else name
            print(f"{label:>11} {path:>8} {per * 1e3:10.3f} {phys:8.1%} {rest:8.1%} {policy:8.1%}")


# ---------------------------------------------------------------- Ray against multiprocessing
def ray_against_mp(robot, generations, rounds=3):
    """s/gen of `robot` at 2 workers on Ray's Pool and on multiprocessing's, alternating
    (Ray is started once, before the first timing)."""
    import ray
    start = time.perf_counter()
    with pool.Evaluator(make_env_of(robot), 2, pool="ray"):      # starts a local Ray
        pass
    print(f"Ray and a first Pool started in {time.perf_counter() - start:.1f} s")
    mp, on_ray = seconds_per_generation(
        [robot_timer(robot, 2, generations, pool=kind) for kind in ("mp", "ray")], rounds)
    print(f"{robot}, 2 workers, medians of {rounds} interleaved rounds: mp {np.median(mp):.4f} s/gen, "
          f"ray {np.median(on_ray):.4f} s/gen, ray / mp = {speedup(on_ray, mp):.2f}")
    ray.shutdown()


def machine(repeats=3):
    """The three facts docs/speed.md rests on, measured here."""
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
    for name in ("1", "halfcheetah"):
        alone, both = cost.two_process_slowdown(name)
        label = "Case I" if name == "1" else name
        print(f"{label} rollout: {alone:.2f} ms in one process alone, "
              f"{both:.2f} ms each in two at once ({both / alone - 1:+.0%}); at most "
              f"{2 * alone / both:.2f}x from 2 workers")
    env, task, theta, keys = population(1)
    with pool.Evaluator(functools.partial(envs_nav.make, 1), 2) as ev:   # sets 1 ms itself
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


def check(args):
    """Every argument before any timing: one line naming the flag, exit 2."""
    for name in ("generations", "rounds"):
        if getattr(args, name) < 1:
            config.fail(f"--{name} must be a positive integer, got {getattr(args, name)}")
    if min(args.workers) < 1:
        config.fail(f"--workers must be positive integers, got {' '.join(map(str, args.workers))}")
    if args.ray and importlib.util.find_spec("ray") is None:
        config.fail("--ray needs Ray: pip install -r requirements-ray.txt")
    robots = [flag for flag, on in (("--robots", args.robots), ("--ray", args.ray), ("--shares", args.shares)) if on]
    if robots and importlib.util.find_spec("mujoco") is None:
        config.fail(f"{robots[0]} needs mujoco for the robots: pip install -r requirements.txt")


def main(argv=None):
    program = config.set_program("benchmark.py")
    try:
        run(sys.argv[1:] if argv is None else argv)
    finally:
        config.set_program(program)


def run(argv):
    parser = config.Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--generations", type=int, default=100)
    parser.add_argument("--cases", type=int, nargs="*", default=[1, 2], choices=[1, 2, 3])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--rounds", type=int, default=5,
                        help="interleaved rounds per timing (medians printed)")
    parser.add_argument("--robots", nargs="*", default=[],
                        choices=["swimmer", "hopper", "halfcheetah"])
    parser.add_argument("--machine", action="store_true",
                        help="noise-table cost, two-process slowdown, switch-interval A/B")
    parser.add_argument("--shares", action="store_true",
                        help="where rollout time goes: physics, env.step's rest, policy")
    parser.add_argument("--ray", metavar="ROBOT", choices=["swimmer", "hopper", "halfcheetah"],
                        help="Ray's Pool against multiprocessing's on ROBOT")
    parser.add_argument("--protocol", action="store_true",
                        help="CPU-hours of the paper's whole protocol, from measured costs")
    args = parser.parse_args(argv)
    check(args)
    if args.machine:
        machine()
    if args.shares:
        shares(["1", "2", "3", "swimmer", "hopper", "halfcheetah"])
    if args.ray:
        ray_against_mp(args.ray, max(5, args.generations // 5), args.rounds)
    if args.protocol:
        cost.estimate(max(5, args.generations // 5))
    if args.robots:
        robots(args.robots, args.workers, max(5, args.generations // 5), args.rounds)
    if not args.cases:
        return
    print(f"{'case':>4} {'path':>8} {'workers':>7} {'s/gen':>8} {'vs authors':>10} {'outside rollouts':>16}"
          f"   (parent: noise, weights, update, ms; medians of {args.rounds} interleaved rounds)")
    nes.noise_table()                              # built once, outside every timing
    for case in args.cases:
        env, task, theta, keys = population(case)
        weight_fn = weights.make_weight_fn("mix", np.zeros((env.horizon, 2)), Mix)
        parts = time_outside_parts(env, task, theta, keys)
        ms = ", ".join(f"{v * 1e3:.2f}" for v in parts.values())
        make_env = functools.partial(envs_nav.make, case)
        for path, lockstep in (("readable", False), ("lockstep", True)):
            results = timed_rounds([GenerationTimer(make_env, task, theta, w, args.generations, weight_fn,
                                                    lockstep=lockstep) for w in args.workers], args.rounds)
            per = []
            for w, rounds in zip(args.workers, results):
                per_gen = [t for t, _ in rounds]
                outside = np.median([1 - inside / t for t, inside in rounds])
                ref = AUTHORS_S_PER_GEN.get(w)
                vs = f"{ref / np.median(per_gen):9.1f}x" if ref else f"{'-':>10}"
                print(f"{case:>4} {path:>8} {w:>7} {np.median(per_gen):8.4f} {vs} {outside:15.1%}   ({ms})")
                per.append(per_gen)
            print(f"{'':>4} {path:>8} workers {args.workers[-1]} over {args.workers[0]}: "
                  f"{speedup(per[0], per[-1]):.2f}x")
    print("\nvs authors: their Case I s/gen at the same worker count divided by ours "
          f"(theirs at 16 workers: {AUTHORS_S_PER_GEN[16]} s).")


if __name__ == "__main__":
    main()
