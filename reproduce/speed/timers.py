"""The timers every speed measurement here shares: one generation of nes.evolve on an
open Evaluator, and rounds of several timers interleaved so that their ratios hold on a
noisy machine (benchmark.py, limit.py, against.py).  No timing happens on import."""
import time
import types

import numpy as np

import envs_nav
import nes
from machinery import pool


class Mix:                                      # the temperature settings of Case II
    rho_n, rho_q, schedule, mixing = 0.01, 20.0, "authors", "product"
    decay_n, decay_q, delta_rho_n, delta_rho_q, generations = 1.0, 1.0, 0.0, 0.0, 10 ** 9


def population(case, seed=0, pop=16, sigma=0.05):
    env = envs_nav.make(case)
    rng = np.random.default_rng(seed)
    task = env.sample_task(rng)
    theta = nes.init_theta(2, 2, rng)
    keys = [(seed, 9, 0, 0, k) for k in range(pop // 2)]
    return env, task, theta, keys


class GenerationTimer:
    """An open Evaluator, warmed up, and a call timing `generations` more generations of
    nes.evolve on it: () -> (s per generation, s of it the slowest worker spent evaluating).
    kw: Evaluator's keywords (pool, lockstep).  Close it (or use it as a context manager)."""

    def __init__(self, make_env, task, theta, workers, generations, weight_fn=None, **kw):
        self.ev = pool.Evaluator(make_env, workers, **kw)
        self.task, self.theta, self.generations, self.weight_fn = task, theta, generations, weight_fn
        self._evolve(2)                                                     # warm up

    def _evolve(self, generations):
        nes.evolve(self.ev, self.theta, self.task, generations, 1e-3, 0.05, 16, (0, 1, 0), self.weight_fn)

    def __call__(self):
        self.ev.busy_seconds.clear()
        start = time.perf_counter()
        self._evolve(self.generations)
        elapsed = time.perf_counter() - start
        per = self.generations + 1 / 17  # evolve evaluates the final theta: 1/17 of a generation
        return elapsed / per, sum(self.ev.busy_seconds) / per

    def close(self):
        self.ev.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def interleaved(timers, rounds):
    """Call each timer once per round, in turn, for `rounds` rounds: [[timer's result per
    round] per timer].  A slow spell of this (shared, noisy) machine then hits every timer
    of a round alike, so ratios taken within a round hold where separate runs drift."""
    out = [[] for _ in timers]
    for _ in range(rounds):
        for results, timer in zip(out, timers):
            results.append(timer())
    return out


def speedup(first, last):
    """The median over rounds of first / last (two timers' s/gen, round by round)."""
    return float(np.median(np.asarray(first) / np.asarray(last)))


def timed_rounds(timers, rounds):
    """interleaved(timers, rounds) over GenerationTimers, the timers closed afterwards
    (also on error): [[(s/gen, busy s/gen) per round] per timer]."""
    try:
        return interleaved(timers, rounds)
    finally:
        for timer in timers:
            timer.close()


def seconds_per_generation(timers, rounds):
    """[[s/gen per round] per timer] of timed_rounds."""
    return [[t for t, _ in results] for results in timed_rounds(timers, rounds)]



# ---------------------------------------------------------------- timing inside a call
class Clock:
    """Seconds spent inside the callables it wraps, added up."""

    def __init__(self):
        self.seconds = 0.0

    def wrap(self, fn):
        def timed(*args, **kw):
            start = time.perf_counter()
            try:
                return fn(*args, **kw)
            finally:
                self.seconds += time.perf_counter() - start
        return timed


def timed_module(module, name, clock):
    """A stand-in for `module` whose function `name` (here: mujoco.mj_step) is timed by
    `clock`: a namespace holding the module's attributes, so every other lookup stays a
    plain attribute read (a __getattr__ proxy would add its own call to each step)."""
    stand_in = types.SimpleNamespace(**vars(module))
    setattr(stand_in, name, clock.wrap(getattr(module, name)))
    return stand_in
