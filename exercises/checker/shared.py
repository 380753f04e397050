"""What both sides of a check compute alike, and nothing that calls an answer: the
checker's random streams, m * softmax, exercise 3's test functions, exercise 6's weight
functions and real run, and which files are the repository's own code."""
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
EXERCISES = os.path.dirname(HERE)
ROOT = os.path.dirname(EXERCISES)


def streams(seed, k):
    """The checker's random stream k; `seed` selects another set of streams (the tests
    run the checkers on several)."""
    return np.random.default_rng([seed, k])


def m_softmax(score):
    """m * softmax(score): the form of eqs. (15)-(18), computed here independently."""
    score = np.asarray(score, dtype=float)
    z = np.exp(score - np.max(score))
    return len(z) * z / z.sum()


# ---------------------------------------------------------------- exercise 3's test functions
class Quadratic:
    """f(x) = -1/2 sum_j a_j (x_j - c_j)^2 + shift, with f(theta) = at_theta at the test
    point; evaluated on (d,) points or on (n, d) arrays of them."""

    def __init__(self, a, c, theta, sigma, at_theta):
        self.a, self.c = np.asarray(a, dtype=float), np.asarray(c, dtype=float)
        self.theta, self.sigma, self.d = np.asarray(theta, dtype=float), float(sigma), len(a)
        self.shift = at_theta + 0.5 * float(np.sum(self.a * (self.theta - self.c) ** 2))

    def __call__(self, x):
        return -0.5 * (((np.asarray(x, dtype=float) - self.c) ** 2) @ self.a) + self.shift

    def gradient(self):
        return -self.a * (self.theta - self.c)


# "bowl": f(theta) = 0, so that the plain estimate's variance is small, about
# (d + 1) |grad f|^2 / m, and the checks of the mean cannot fail a right answer by chance.
# "tilted": f(theta) = 0.8 in 8 dimensions, so that a baseline changes the estimate and the
# checker can tell eq. (8) from its shaped or baselined variants on the evaluated points.
FUNCTIONS = {
    "bowl": Quadratic([1.0, 2.0, 0.5, 3.0], [0.3, -0.2, 0.1, 0.0], [0.1, 0.4, -0.3, 0.2], 0.05, 0.0),
    "tilted": Quadratic([1.0, 0.5, 2.0, 1.5, 0.8, 1.2, 2.5, 0.7], [0.2, -0.1, 0.3, 0.0, -0.4, 0.1, 0.2, -0.3],
                        [-0.1, 0.3, 0.1, 0.25, -0.2, 0.4, 0.0, 0.1], 0.05, 0.8),
}


# ---------------------------------------------------------------- exercise 6
SWITCH_M = 6


def marked(g, f, b):
    """Weights that say which generation, returns and behaviours they came from."""
    score = (0.3 * (g + 1) * np.arange(len(f)) + 0.01 * np.asarray(f, dtype=float)
             + 0.1 * np.sum(np.asarray(b, dtype=float), axis=(1, 2)))
    return m_softmax(score)


def switch_inputs(seed):
    """Two sets (f, b) of m = 6 returns and (5, 2) behaviours: a generation seen twice
    gets another set the second time."""
    rng = streams(seed, 6)
    return [(-rng.uniform(10, 100, SWITCH_M), rng.normal(size=(SWITCH_M, 5, 2))) for _ in range(2)]


def switch_run_setup():
    """The real run of exercise 6: (make_env, task, theta, weight_fn), the weight_fn's
    temperature changing with g.  Imports the environments only when called."""
    import envs_nav
    import nes
    import weights
    env = envs_nav.make(1, 15)
    b_star = nes.rollout(env, nes.init_theta(2, 2, np.random.default_rng(1)))[1]
    theta = nes.init_theta(2, 2, np.random.default_rng(0))

    def weight_fn(g, f, b):
        return weights.product_mixing_weights(weights.novelty(b, b_star), f, 0.05 * (g + 1), 2.0)
    return make_env, np.array([-0.3, 0.2]), theta, weight_fn


def make_env():
    import envs_nav
    return envs_nav.make(1, 15)


def evolve(weight_fn, theta, task):
    """Three generations of nes.evolve, m = 4, on the exercise 6 set-up."""
    import nes
    from machinery import pool
    with pool.Evaluator(make_env, 1) as ev:
        return nes.evolve(ev, theta, task, 3, 0.05, 0.05, 4, (0, 1), weight_fn=weight_fn)[0]


# ---------------------------------------------------------------- whose code is it
LIBRARY_DIRS = ("machinery", "reproduce", "solutions")
CHECKER_FILES = ("check.py", "lab.py", "__init__.py")


def library_file(path):
    """Whether `path` is one of the repository's own modules: the top-level ones
    (weights.py, nes.py, envs_*.py, ...), machinery/, reproduce/, solutions/."""
    path = os.path.abspath(path)
    folder, name = os.path.split(path)
    if not name.endswith(".py"):
        return False
    return folder == ROOT or any(folder == os.path.join(ROOT, d) for d in LIBRARY_DIRS)


def checker_file(path):
    """Whether `path` is the checker's own code (exercises/checker/, check.py, lab.py)."""
    path = os.path.abspath(path)
    folder, name = os.path.split(path)
    return folder == HERE or (folder == EXERCISES and name in CHECKER_FILES)


def module_name(path):
    """'weights', 'solutions.ex1', 'exercises.checker.shared': the module a file holds."""
    rel = os.path.relpath(os.path.abspath(path), ROOT)
    rel = rel[:-3] if rel.endswith(".py") else rel
    name = rel.replace(os.sep, ".")
    return name[:-9] if name.endswith(".__init__") else name
