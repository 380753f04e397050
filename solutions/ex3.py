"""Exercise 3, reference answer: eq. (8) from eq. (7)."""
import numpy as np


def es_gradient(f, theta, sigma, m, rng):
    """Eq. (8) with m instances: f maps (d,) -> float, theta (d,), rng a
    np.random.Generator (draw all noise from it) -> (d,) estimate of grad f(theta).

    m independent eps_i ~ N(0, I); grad ~ 1 / (m sigma) sum_i f(theta + sigma eps_i) eps_i."""
    theta = np.asarray(theta, dtype=float)
    eps = rng.standard_normal((m, theta.size))
    fit = np.array([f(theta + sigma * e) for e in eps])
    return fit @ eps / (m * sigma)


def es_gradient_antithetic(f, theta, sigma, m, rng):
    """Eq. (8) with m = 2 k instances in k mirrored pairs: eps_j and -eps_j for k draws."""
    theta = np.asarray(theta, dtype=float)
    half = rng.standard_normal((m // 2, theta.size))
    eps = np.concatenate([half, -half])
    fit = np.array([f(theta + sigma * e) for e in eps])
    return fit @ eps / (m * sigma)


def smoothed_gradient_cubic(theta, sigma):
    """For f(x) = x**3: (1 / sigma) E[(theta + sigma eps)^3 eps] with eps ~ N(0, 1).

    Expand the cube; E[eps] = E[eps^3] = 0, E[eps^2] = 1, E[eps^4] = 3:
    (1 / sigma) (3 theta^2 sigma + 3 sigma^3) = 3 theta^2 + 3 sigma^2."""
    return 3 * theta ** 2 + 3 * sigma ** 2
