"""Exercise 3: eq. (8) from eq. (7).  Check: python -m exercises.check 3"""
import numpy as np


def es_gradient(f, theta, sigma, m, rng):
    """Eq. (8) with m instances: f maps (d,) -> float, theta (d,), rng a
    np.random.Generator (draw all noise from it) -> (d,) estimate of grad f(theta)."""
    raise NotImplementedError


def smoothed_gradient_cubic(theta, sigma):
    """For f(x) = x**3 in one dimension: the exact expectation of the eq. (8) estimate,
    (1 / sigma) E[f(theta + sigma eps) eps], eps ~ N(0, 1), in closed form."""
    raise NotImplementedError


def es_gradient_antithetic(f, theta, sigma, m, rng):
    """The follow-up: eq. (8) with m instances (m even) drawn as m / 2 antithetic pairs,
    eps_j and -eps_j; the same arguments and result as es_gradient."""
    raise NotImplementedError
