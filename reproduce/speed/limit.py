"""How far one ES generation is from what its arithmetic costs, as ratios measured in one
run (these machines differ by 2x with the same code; a ratio taken in one run holds).

    python -m reproduce.speed.limit                      # Cases I and II, 1 and 2 workers; the robots
    python -m reproduce.speed.limit --cases 1 --robots   # Case I only
    python -m reproduce.speed.limit --rounds 9 --generations 20

For a navigation case it times (a) a generation as run.py evaluates it: nes.evolve with
IW-IES-Mix weights on a pool.Evaluator (m = 16, H = 100, the 2 -> 128 -> 128 -> 2 MLP),
and (b) the bare arithmetic of that generation in one process: the m + 1 policies'
forward passes over H steps as stacked numpy products (one (m+1, 1, fan_in) @ (m+1,
fan_in, fan_out) per layer and step), plus the environment's geometry done by vectorised
numpy at the cheapest (Case I: clip, bounds, distance; Case II also the segment-square
test, a slab test on the whole population at once).  It prints (a) / (b), and for W > 1 workers also
against (c), the same arithmetic split over W processes at once, each its share of the
population (SplitTimer): the most W workers could reach on this machine, whose two
processes slow each other down (shared caches and memory).  For a robot,
(b) is `mujoco.mj_step` alone (frame_skip substeps, no policy) for as many steps as the
generation's m + 1 episodes take (a Hopper episode may end early), so the ratio says what
the policy and the rest of a generation add to the physics.
Every timing is a median over --rounds interleaved rounds (timers.interleaved).
"""
import argparse
import functools
import sys
import time

import numpy as np

import envs_nav
import nes
from machinery import config, console
from reproduce.speed.timers import GenerationTimer, Mix, interleaved
import weights

POP, H = 16, 100


def stacked_layers(K, obs_dim, act_dim, rng):
    """[(W (K, fan_in, fan_out), b (K, 1, fan_out))] of K random MLPs."""
    return [(rng.uniform(-0.1, 0.1, (K, i, o)), rng.uniform(-0.1, 0.1, (K, 1, o)))
            for i, o in nes.layer_shapes(obs_dim, act_dim)]


def square_blocks(p, q, lo, hi):
    """(K,) True where the segment p -> q (K, 2) meets the axis-aligned box [lo, hi] (slab test)."""
    d = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (lo - p) / d, (hi - p) / d
    near = np.where(d == 0, np.where((p >= lo) & (p <= hi), -np.inf, np.inf), np.minimum(t0, t1))
    far = np.where(d == 0, np.where((p >= lo) & (p <= hi), np.inf, -np.inf), np.maximum(t0, t1))
    enter, leave = near.max(axis=1), far.min(axis=1)
    return (enter <= leave) & (leave >= 0) & (enter <= 1)


def bare_generation(case, layers, task, start):
    """The arithmetic of one generation: K = m + 1 episodes of H steps in lockstep."""
    K = layers[0][0].shape[0]
    pos = np.tile(start, (K, 1))
    total = np.zeros(K)
    goal = task if case == 1 else np.array([0.0, 0.5])
    lo, hi = (task - 0.3, task + 0.3) if case == 2 else (None, None)
    for _ in range(H):
        h = pos[:, None, :]
        for W, b in layers[:-1]:
            h = np.maximum(h @ W + b, 0.0)
        W, b = layers[-1]
        a = np.clip(np.tanh(h @ W + b)[:, 0] * envs_nav.BOUND, -envs_nav.BOUND, envs_nav.BOUND)
        new = pos + a
        ok = np.all(np.abs(new) <= 1.0, axis=1)
        if lo is not None:
            ok &= ~square_blocks(pos, new, lo, hi)
        pos = np.where(ok[:, None], new, pos)
        total += -np.hypot(*(pos - goal).T) - envs_nav.CTRL_COST * np.einsum("ij,ij->i", a, a)
    return total


class BareTimer:
    """() -> seconds of `generations` bare generations (bare_generation) per generation,
    of K episodes (m + 1 by default: the whole population in this process)."""

    def __init__(self, case, generations, K=POP + 1):
        rng = np.random.default_rng(0)
        env = envs_nav.make(case)
        self.case, self.generations = case, generations
        self.task, self.start = env.sample_task(rng), env.start
        self.layers = stacked_layers(K, 2, 2, rng)
        bare_generation(case, self.layers, self.task, self.start)          # warm up

    def __call__(self):
        start = time.perf_counter()
        for _ in range(self.generations):
            bare_generation(self.case, self.layers, self.task, self.start)
        return (time.perf_counter() - start) / self.generations, None


def _split_share(case, generations, K, ready, queue):
    """In one of SplitTimer's processes: warm up, wait for the others, time its share."""
    timer = BareTimer(case, generations, K)
    ready.wait()
    queue.put(timer()[0])


class SplitTimer:
    """() -> seconds per generation of the bare arithmetic split over `workers` processes
    at once, each its share of the m + 1 episodes (the largest, ceil((m + 1) / workers),
    in every one): what a generation at that worker count costs with nothing else, the
    slowest process's time.  The processes start anew each call (forked, timed after a
    barrier, so their start is not in the time)."""

    def __init__(self, case, generations, workers):
        self.case, self.generations, self.workers = case, generations, workers
        self.K = -(-(POP + 1) // workers)

    def __call__(self):
        import multiprocessing
        ctx = multiprocessing.get_context("fork")
        ready, queue = ctx.Barrier(self.workers), ctx.Queue()
        procs = [ctx.Process(target=_split_share, args=(self.case, self.generations, self.K, ready, queue))
                 for _ in range(self.workers)]
        for p in procs:
            p.start()
        times = [queue.get(timeout=600) for _ in procs]
        for p in procs:
            p.join()
        return max(times), None


def mix_weights(case):
    """IW-IES-Mix's weight function as a run of `case` makes it (its behaviour reference random)."""
    b = np.random.default_rng(1).uniform(-0.5, 0.5, (H, 2))
    return weights.make_weight_fn("mix", b, Mix)


def medians(make_env, task, theta, workers, generations, rounds, bares, weight_fn=None):
    """([median s per generation at each worker count], [median s of each of `bares`]),
    all interleaved round by round."""
    timers = [GenerationTimer(make_env, task, theta, w, generations, weight_fn) for w in workers]
    try:
        rows = interleaved([*timers, *bares], rounds)
    finally:
        for t in timers:
            t.close()
    med = [float(np.median([s for s, _ in row])) for row in rows]
    return med[:len(timers)], med[len(timers):]


def navigation(cases, workers, generations, rounds):
    print(f"{'case':>4} {'workers':>7} {'s/gen':>8} {'arithmetic':>10} {'ratio':>6} {'split':>8} {'ratio':>6}   "
          f"(arithmetic: in 1 process; split: over the W processes; medians of {rounds} interleaved "
          f"rounds, {generations} generations each)")
    for case in cases:
        env = envs_nav.make(case)
        rng = np.random.default_rng(0)
        task, theta = env.sample_task(rng), nes.init_theta(2, 2, rng)
        bares = [BareTimer(case, generations)] + [SplitTimer(case, generations, w) for w in workers if w > 1]
        times, (bare, *split) = medians(functools.partial(envs_nav.make, case), task, theta, workers, generations,
                                        rounds, bares, mix_weights(case))
        split = iter(split)
        for w, s in zip(workers, times):
            floor = bare if w == 1 else next(split)
            print(f"{case:>4} {w:>7} {s:8.4f} {bare:10.4f} {s / bare:6.2f} {floor:8.4f} {s / floor:6.2f}")


def episode_steps(env, theta, task, keys, seed, sigma=0.05):
    """How many env steps one generation's m + 1 episodes take (a Hopper episode ends early)."""
    env.set_task(task)
    steps = 0
    for x in [theta] + [theta + s * sigma * nes.perturbation(k, theta.size) for k in keys for s in (1, -1)]:
        nes.rollout(env, x, seed)
        steps += env.t
    return steps


def robot_bare(robot, theta):
    """() -> seconds of bare mj_step (frame_skip substeps each) for as many steps as one
    generation's m + 1 episodes of theta take."""
    import mujoco
    import envs_mujoco
    env = envs_mujoco.make(robot)
    steps = episode_steps(env, theta, np.array([0.5]), nes.generation_keys((0, 1, 0), 0, POP),
                          nes.reset_seed((0, 1, 0), 0))
    data = mujoco.MjData(env.model)

    def timer():
        start = time.perf_counter()
        mujoco.mj_resetData(env.model, data)
        for _ in range(steps):
            mujoco.mj_step(env.model, data, nstep=env.frame_skip)
        return time.perf_counter() - start, None
    return timer


def robots(names, workers, generations, rounds):
    import envs_mujoco
    print(f"{'robot':>11} {'workers':>7} {'s/gen':>8} {'mj_step':>8} {'ratio':>6}")
    for robot in names:
        env = envs_mujoco.make(robot)
        theta = nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0], np.random.default_rng(0))
        times, (bare,) = medians(functools.partial(envs_mujoco.make, robot), np.array([0.5]), theta, workers,
                                 generations, rounds, [robot_bare(robot, theta)])
        for w, s in zip(workers, times):
            print(f"{robot:>11} {w:>7} {s:8.4f} {bare:8.4f} {s / bare:6.2f}")


def main(argv=None):
    return console.command(command, argv, "python -m reproduce.speed.limit")


def command(argv):
    p = config.Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", nargs="*", type=int, default=[1, 2], choices=[1, 2])
    p.add_argument("--robots", nargs="*", default=None, choices=["swimmer", "hopper", "halfcheetah"],
                   help="also the robots (none given: all three)")
    p.add_argument("--workers", nargs="+", type=int, default=[1, 2])
    p.add_argument("--generations", type=int, default=10)
    p.add_argument("--rounds", type=int, default=5)
    a = p.parse_args(argv)
    if a.generations < 1 or a.rounds < 1 or min(a.workers) < 1:
        p.error("--generations, --rounds and --workers must be positive")
    if a.cases:
        navigation(a.cases, a.workers, a.generations, a.rounds)
    if a.robots is not None:
        robots(a.robots or ["swimmer", "hopper", "halfcheetah"], a.workers, a.generations, a.rounds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
