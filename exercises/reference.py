"""Reference answers to EXERCISES.md (the teacher's copy; CI checks them with every checker).

Students: this file is the answer key.  Try exercises/exN.py first, then
`python -m exercises.check N`.
"""
import numpy as np
import pymunk

import envs_nav
import weights

# ---------------------------------------------------------------- exercise 1
nav_distance = weights.nav_distance                  # eq. (20)
novelty_weights = weights.novelty_weights            # eq. (15)


# ---------------------------------------------------------------- exercise 2
def ess(w):
    w = np.asarray(w, dtype=float)
    return w.sum() ** 2 / (w ** 2).sum()


def rho_for_ess(N, target):
    """Bisection on log rho: the ESS of m softmax(N / rho) grows with rho."""
    lo, hi = -20.0, 20.0
    for _ in range(200):
        mid = (lo + hi) / 2
        if ess(weights.novelty_weights(N, np.exp(mid))) < target:
            lo = mid
        else:
            hi = mid
    return float(np.exp((lo + hi) / 2))


# ---------------------------------------------------------------- exercise 3
def es_gradient(f, theta, sigma, m, rng):
    """Eq. (8) with m/2 antithetic pairs."""
    eps = rng.standard_normal((m // 2, len(theta)))
    eps = np.concatenate([eps, -eps])
    fs = np.array([f(theta + sigma * e) for e in eps])
    return fs @ eps / (m * sigma)


def smoothed_gradient_cubic(theta, sigma):
    return 3 * theta ** 2 + 3 * sigma ** 2


# ---------------------------------------------------------------- exercise 4
LARGEST = dict(novelty=2, quality=0, literal=0, product=1)
RAISING_W = dict(raw_return="away", rank_utility="towards")


# ---------------------------------------------------------------- exercise 5
def final_position_distance(b, b_star):
    return np.sqrt(((np.asarray(b)[..., -1, :] - b_star[-1]) ** 2).sum(axis=-1))


# ---------------------------------------------------------------- exercise 6
def switch_off(weight_fn, k):
    def switched(g, f, b):
        return weight_fn(g, f, b) if g < k else np.ones(len(f))
    return switched


# ---------------------------------------------------------------- exercise 7
class UWallNav(envs_nav.ObstacleNav):
    """A three-sided wall, open towards the start, in [cx +- 0.3] x [cy +- 0.2]."""

    thick = 0.04

    def original_task(self, rng):
        return np.array([0.6, 0.6])

    def _build(self, task):
        self.goal = self.goal_pos
        cx, cy, t = task[0], task[1], self.thick
        x0, x1, y0, y1 = cx - 0.3, cx + 0.3, cy - 0.2, cy + 0.2
        for a, b, c, d in ((x0, x0 + t, y0, y1), (x1 - t, x1, y0, y1), (x0, x1, y1 - t, y1)):
            self.space.add(pymunk.Poly(self.space.static_body, [(a, c), (b, c), (b, d), (a, d)]))
