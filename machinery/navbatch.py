"""The navigation cases stepped K episodes at a time: the machinery under pool.rollouts,
none of the paper.

envs_nav's `step` is the readable one: one episode, Python floats, pymunk for the
shapes.  A generation runs its m + 1 episodes in lockstep (pool.rollouts), so here one
numpy operation moves every episode of the batch at once.  The numbers are envs_nav's
bit for bit (tests/test_speed.py), by construction:

- the clip, the move, the reward and the goal test are the same IEEE operations on the
  same float64 numbers, elementwise; the distance is `math.hypot` per episode, as in
  `step` (numpy's hypot differs from it in the last bit for about 0.6% of arguments);
- a move is decided here only where it is *surely* free (inside the box by more than
  MARGIN and farther than MARGIN from every shape: the segment's bounding box against
  the square, its start's distance to each puddle's centre against the radius plus the
  move's length) or
  surely refused (out of the box by more than MARGIN).  Every other move, the ones near
  an edge, is asked of the environment itself (env.blocked), so the rule of each case,
  Case III's puddle rule included, stays envs_nav's.
"""
import math

import numpy as np

import envs_nav

MARGIN = 1e-9     # far beyond the rounding of these distances (~1e-16), far below a step (0.1)


def applies(envs):
    """True for envs_nav environments of one class, one horizon and the action bound
    BOUND (this module's batch)."""
    kind = type(envs[0])
    return (kind in envs_nav.CASES.values() and np.all(envs[0].action_space.high == envs_nav.BOUND)
            and all(type(e) is kind and e.horizon == envs[0].horizon for e in envs))


def square_free(envs):
    """Case II: (p, q, rows) -> True where the move p -> q surely misses the square of
    envs[rows]: the segment's bounding box lies more than MARGIN outside it."""
    centres = np.array([env.task for env in envs])
    lo, hi = centres - envs[0].half - MARGIN, centres + envs[0].half + MARGIN

    def free(p, q, rows):
        gap = np.maximum(lo[rows] - np.maximum(p, q), np.minimum(p, q) - hi[rows])   # (k, 2)
        return gap.max(axis=1) > 0
    return free


def puddles_free(envs):
    """Case III: (p, q, rows) -> True where the move p -> q surely keeps farther than MARGIN
    from every puddle of envs[rows] (then its new point does too: either puddle rule).
    Cheap and conservative: the segment stays within |q - p| of p, so p farther than
    r + |q - p| + MARGIN from a centre is clear of that puddle."""
    centres = np.array([env.task[:6].reshape(3, 2) for env in envs])          # (K, 3, 2)
    radii = np.array(envs[0].radii) + MARGIN                                  # (3,)

    def free(p, q, rows):
        d = q - p
        w = centres[rows] - p[:, None]                                        # (k, 3, 2)
        reach = np.sqrt(np.einsum("kj,kj->k", d, d))[:, None] + radii        # (k, 3)
        return np.logical_and.reduce(np.einsum("kcj,kcj->kc", w, w) > reach * reach, axis=1)
    return free


class Batch:
    """K navigation episodes from the start, stepped together (pool.Sequential's
    interface): `step(actions)` moves the episodes still running, `results()` gives
    [(return, behaviour)] as nes.rollout would and leaves each env as its own steps
    would (position, t, trace).  seed: env.reset's, unused (see __init__)."""

    def __init__(self, envs, seed):
        self.envs = envs
        K, H = len(envs), envs[0].horizon
        # env.reset(seed) would also seed gymnasium's np_random, which no navigation case
        # draws from (the start is fixed): 17 generators a generation, 4% of its time.
        self.obs = np.array([env.start for env in envs], dtype=float)    # (k, 2) of the running episodes
        self.rows = np.arange(K)                                 # which envs they are
        self.goal = np.array([env.goal for env in envs])
        self.totals = np.zeros(K)
        self.trace, self.t, self.H = np.empty((H, K, 2)), 0, H   # trace[t, k]: before step t
        self.ends, self.returns, self.final = np.full(K, H), np.zeros(K), np.empty((K, 2))
        self.shapes_free = {envs_nav.ObstacleNav: square_free,
                            envs_nav.PuddleNav: puddles_free}.get(type(envs[0]), lambda _: None)(envs)

    def step(self, actions):
        """The running episodes take actions (k, 2) -> (observations (k, 2), done (k,));
        envs_nav.NavEnv.step for k episodes at once.  The clip is the step's own, a no-op
        on the lockstep's tanh-bounded actions (NaN passes through both).  (C-level numpy
        calls only: ufuncs and their reduce, count_nonzero; an array method such as .all()
        costs a Python call of its own, and this runs H times per generation.)"""
        a = np.minimum(np.maximum(actions, -envs_nav.BOUND), envs_nav.BOUND)
        p, rows = self.obs, self.rows
        k = len(rows)
        if k == len(self.envs):
            self.trace[self.t] = p
        else:
            self.trace[self.t, rows] = p
        q = p + a
        reach = np.maximum.reduce(np.abs(q), axis=1)
        free = reach < 1.0 - MARGIN                             # inside the box (NaN: False)
        if self.shapes_free is not None:
            free &= self.shapes_free(p, q, rows)
        if np.count_nonzero(free) < k:
            # Refused without asking: out of the box by more than MARGIN, or NaN (as step).
            for j in np.flatnonzero(~free & (reach <= 1.0 + MARGIN)).tolist():   # near an edge:
                free[j] = not self.envs[rows[j]].blocked(p[j, 0], p[j, 1], q[j, 0], q[j, 1])  # the env decides
            q = np.where(free[:, None], q, p)
        self.t += 1
        d = q - (self.goal if k == len(self.envs) else self.goal[rows])
        distance = np.fromiter(map(math.hypot, *d.T.tolist()), float, k)
        self.totals -= distance + envs_nav.CTRL_COST * np.add.reduce(a * a, axis=1)   # += -h - c|a|^2, exactly
        done = np.logical_and.reduce(np.abs(d) < envs_nav.GOAL_TOL, axis=1)    # terminated
        if self.t >= self.H:
            done[:] = True
        if np.count_nonzero(done):
            ended = rows[done]
            self.ends[ended], self.returns[ended], self.final[ended] = self.t, self.totals[done], q[done]
            self.trace[self.t:, ended] = q[done]
            keep = ~done
            self.rows, self.totals, q = rows[keep], self.totals[keep], q[keep]
        self.obs = q
        return q, done

    def results(self):
        out = []
        for k, env in enumerate(self.envs):
            env.x, env.y = float(self.final[k, 0]), float(self.final[k, 1])
            env.t, env.trace = int(self.ends[k]), self.trace[:, k]
            out.append((float(self.returns[k]), env.behaviour()))
        return out
