"""2D point navigation in dynamic environments (paper Section IV-B, Figs. 2 and 6).

State (x, y) in [-1, 1]^2; action = velocity, clipped to [-0.1, 0.1]^2; reward per step
-||pos - goal||_2 - 0.05 ||a||^2; the episode ends when |x - gx| < 0.01 and
|y - gy| < 0.01, or after H steps.  A move is refused (the agent stays put) when the
segment from the old to the new position touches an obstacle or puddle (static pymunk
shapes) or leaves [-1, 1]^2, so no step can tunnel through a corner.

  Case I   (GoalNav):     start (0, 0), the goal moves in [-0.5, 0.5]^2.
  Case II  (ObstacleNav): start (0, -0.5), goal (0, 0.5), a 0.6 x 0.6 square moves.
  Case III (PuddleNav):   start (0, 0), three puddles (radii 0.1, 0.15, 0.2) and the
                          goal move in [-0.5, 0.5]^2.

A task is a numpy vector (the environment feature SO-CMA uses): the goal, the square's
centre, or the three puddle centres followed by the goal.  Besides drawing tasks, each
case has the authors' own: their M_1 and the ten new environments of their tasks.npy
(data/authors-tasks, authors_task), and Case III their puddle rule (puddle_rule="point":
only the new point is tested, so a step may cut a puddle's edge).  The behaviour of an episode,
eq. (19), is the (H, 2) trace of positions before each step, start included, padded with
the last position after early termination.
"""
import functools
import math
import os

import gymnasium
import numpy as np
import pymunk

BOUND = 0.1              # action bound
CTRL_COST = 0.05         # weight of ||a||^2 in the reward
GOAL_TOL = 0.01          # |x - gx| < GOAL_TOL and |y - gy| < GOAL_TOL ends the episode
AUTHORS_TASKS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "authors-tasks")


@functools.lru_cache(maxsize=None)
def authors_rows(name):
    """The rows of data/authors-tasks/NAME.txt (the authors' saves/NAME/tasks.npy as text)."""
    return np.loadtxt(os.path.join(AUTHORS_TASKS, f"{name}.txt"), ndmin=2)


class NavEnv(gymnasium.Env):
    """The point agent; subclasses say where the start, goal and shapes are."""

    start = np.zeros(2)
    task_dim = 2
    authors_file = None      # data/authors-tasks/<authors_file>.txt: their new environments
    authors_m1 = None        # their M_1's task
    _filter = pymunk.ShapeFilter()

    def __init__(self, horizon=100):
        self.horizon = horizon
        self.observation_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float64)
        self.action_space = gymnasium.spaces.Box(-BOUND, BOUND, (2,), np.float64)
        self.space = pymunk.Space()
        self.set_task(self.original_task(np.random.default_rng(0)))
        self.reset()

    # ------------------------------------------------------------ tasks
    def original_task(self, rng):
        """The task of the original environment M_1 (drawn from rng where it is random)."""
        return self.sample_task(rng)

    def sample_task(self, rng):
        raise NotImplementedError

    def authors_task(self, i):
        """Row i (mod 10) of the authors' new environments: run r's change k is row r + k - 1."""
        rows = authors_rows(self.authors_file)
        return rows[i % len(rows)].copy()

    def set_task(self, task):
        task = np.array(task, dtype=float)
        if task.shape != (self.task_dim,):
            raise ValueError(f"{type(self).__name__} task must have {self.task_dim} numbers")
        if np.array_equal(task, getattr(self, "task", None)):
            return
        self.task = task
        self.space.remove(*self.space.shapes)
        self._build(task)

    def task_feature(self):
        """The environment feature mu (for SO-CMA): a copy of the task vector."""
        return self.task.copy()

    def _build(self, task):
        """Set self.goal (a tuple of two floats) and add the static shapes of this task to self.space."""
        raise NotImplementedError

    # ------------------------------------------------------------ dynamics
    def blocked(self, x0, y0, x1, y1):
        """True when the move (x0, y0) -> (x1, y1) leaves [-1, 1]^2 or touches a shape."""
        if not (abs(x1) <= 1.0 and abs(y1) <= 1.0):      # also True for NaN
            return True
        return bool(self.space.shapes) and self.space.segment_query_first(
            (x0, y0), (x1, y1), 0.0, self._filter) is not None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.y = float(self.start[0]), float(self.start[1])
        self.t = 0
        self.trace = np.empty((self.horizon, 2))
        return np.array([self.x, self.y]), {}

    def step(self, action):
        # Python floats, not arrays: this runs H times per rollout (NaN passes through).
        ax = min(max(float(action[0]), -BOUND), BOUND)
        ay = min(max(float(action[1]), -BOUND), BOUND)
        self.trace[self.t] = self.x, self.y
        if not self.blocked(self.x, self.y, self.x + ax, self.y + ay):
            self.x, self.y = self.x + ax, self.y + ay
        self.t += 1
        dx, dy = self.x - self.goal[0], self.y - self.goal[1]
        reward = -math.hypot(dx, dy) - CTRL_COST * (ax * ax + ay * ay)
        terminated = abs(dx) < GOAL_TOL and abs(dy) < GOAL_TOL
        truncated = self.t >= self.horizon and not terminated
        if terminated or truncated:
            self.trace[self.t:] = self.x, self.y
        return np.array([self.x, self.y]), reward, terminated, truncated, {}

    def behaviour(self):
        """Eq. (19): the (H, 2) positions before each step of the last episode, padded."""
        return self.trace.copy()


class GoalNav(NavEnv):
    """Case I: the goal moves (the reward function changes)."""

    authors_file, authors_m1 = "navi_v1", np.array([0.25, 0.25])

    def sample_task(self, rng):
        return rng.uniform(-0.5, 0.5, size=2)

    def _build(self, task):
        self.goal = float(task[0]), float(task[1])


class ObstacleNav(NavEnv):
    """Case II: a 0.6 x 0.6 square obstacle moves (the transition function changes)."""

    start = np.array([0.0, -0.5])
    goal_pos = (0.0, 0.5)
    half = 0.3
    authors_file, authors_m1 = "navi_v2", np.array([0.5, 0.5])

    def original_task(self, rng):
        """The authors' original environment: the square off the straight path."""
        return np.array([0.5, 0.5])

    def sample_task(self, rng):
        """New environments: centre within +-0.1 of the origin, blocking the straight path."""
        return rng.uniform(-0.1, 0.1, size=2)

    def _build(self, task):
        self.goal = self.goal_pos
        cx, cy, h = task[0], task[1], self.half
        corners = [(cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h)]
        self.space.add(pymunk.Poly(self.space.static_body, corners))


class PuddleNav(NavEnv):
    """Case III, the complex case: three puddles and the goal move (both functions change)."""

    radii = (0.1, 0.15, 0.2)
    task_dim = 8
    margin = 0.05        # no puddle comes closer than this to the start or the goal
    authors_file = "navi_v3"
    authors_m1 = np.array([-0.25, 0.25, 0.0, -0.25, 0.25, -0.25, 0.5, 0.5])
    PUDDLE_RULES = ("segment", "point")

    def __init__(self, horizon=100, puddle_rule="segment"):
        if puddle_rule not in self.PUDDLE_RULES:
            raise ValueError(f"puddle_rule must be one of {self.PUDDLE_RULES}, got {puddle_rule!r}")
        self.puddle_rule = puddle_rule
        super().__init__(horizon)

    def sample_task(self, rng):
        while True:      # rejection sampling: start and goal stay outside every puddle
            task = rng.uniform(-0.5, 0.5, size=8)
            centres, goal = task[:6].reshape(3, 2), task[6:]
            clear = [np.hypot(*(c - p)) > r + self.margin
                     for c, r in zip(centres, self.radii) for p in (self.start, goal)]
            if all(clear):
                return task

    def _build(self, task):
        self.goal = float(task[6]), float(task[7])
        self.puddles = [(float(c[0]), float(c[1]), r) for c, r in zip(task[:6].reshape(3, 2), self.radii)]
        for cx, cy, r in self.puddles:
            self.space.add(pymunk.Circle(self.space.static_body, r, (cx, cy)))

    def blocked(self, x0, y0, x1, y1):
        """'segment': NavEnv's rule.  'point' (the authors' check_puddle): the move is
        refused when the new point is on or past the box's edge or on or inside a puddle."""
        if self.puddle_rule == "segment":
            return super().blocked(x0, y0, x1, y1)
        if not (-1.0 < x1 < 1.0 and -1.0 < y1 < 1.0):      # also True for NaN
            return True
        return any(math.hypot(x1 - cx, y1 - cy) <= r for cx, cy, r in self.puddles)


ESCAPE_MIN_HORIZON = 20         # shorter episodes have no escape level (escape_level)


def escape_level(horizon):
    """Case II's escape level for episodes of `horizon` steps: -0.5 H (-50 at H = 100).
    A run *escapes* when the return of its unperturbed theta passes it.

    Why it means getting round the square.  The square's lower edge is at c_y - 0.3 <=
    -0.2 (|c_y| <= 0.1), so an agent below it is at least 0.7 from the goal (0, 0.5).  An
    agent that stays at least 0.7 away for the whole episode starts 1.0 away and moves at
    most BOUND = 0.1 in y a step, so its rewards (-distance - CTRL_COST ||a||^2) are at
    most -0.9, -0.8, then -0.7 each: its return is at most -(0.7 H + 0.3) (-70.3 at H =
    100, -14.3 at H = 20), below the level by 0.2 H + 0.3.  Conversely a return above
    -0.5 H means the agent was closer than 0.7 to the goal, level with the square's lower
    edge or past it, for more than 2/7 of the episode (or reached the goal).  The level
    is the -50 this study always used at 100 steps, now scaled with the episode: at H =
    20, a fixed -50 lay below the return of an agent that never moved.

    Reaching it: a route round the square's nearer side (tests/test_escape.py drives one
    through ObstacleNav) reaches the goal within 14 steps, with a return of -8.4 at the
    hardest centre of [-0.1, 0.1]^2, (0, -0.1), whatever H.  Below ESCAPE_MIN_HORIZON = 20
    steps the level (-0.5 H) leaves that route too thin a margin (at 17 steps 0.1; at 16
    it cannot pass), so shorter horizons are refused (ValueError)."""
    if not horizon >= ESCAPE_MIN_HORIZON:
        raise ValueError(f"Case II's escape level needs episodes of at least {ESCAPE_MIN_HORIZON} "
                         f"steps, got {horizon}: a route round the square takes 14 steps and scores "
                         "about -8.4, and -0.5 H must stay clearly below that")
    return -0.5 * horizon


CASES = {1: GoalNav, 2: ObstacleNav, 3: PuddleNav}


def register():
    """Gymnasium ids for the three cases, so that other RL code can make them:
    gymnasium.make("iwies/GoalNav-v0") is GoalNav(), and so on (keywords: horizon, and
    Case III's puddle_rule); set_task(task) then moves to another environment."""
    for cls in CASES.values():
        if f"iwies/{cls.__name__}-v0" not in gymnasium.registry:
            gymnasium.register(f"iwies/{cls.__name__}-v0", entry_point=f"{__name__}:{cls.__name__}")


register()


def make(case, horizon=100, puddle_rule="segment"):
    """The navigation environment of `case` (1, 2 or 3) with horizon H (Case III: and
    PuddleNav's puddle rule)."""
    if case not in CASES:
        raise ValueError(f"unknown navigation case {case!r}; choose from {sorted(CASES)}")
    if case == 3:
        return PuddleNav(horizon, puddle_rule)
    if puddle_rule != "segment":
        raise ValueError(f"puddle_rule is Case III's, not case {case}'s")
    return CASES[case](horizon)
