"""Exercise 1, reference answer: novelty weights, eqs. (14), (15) and (20)."""
import numpy as np


def nav_distance(b, b_star):
    """Eq. (20): b (..., H, 2) traces, b_star (H, 2) -> (...,) distances.

    The Euclidean distance between the two positions at each of the H steps, averaged
    over the steps."""
    gap = np.asarray(b, dtype=float) - np.asarray(b_star, dtype=float)     # (..., H, 2)
    per_step = np.sqrt(gap[..., 0] ** 2 + gap[..., 1] ** 2)                # (..., H)
    return per_step.mean(axis=-1)


def novelty_weights(N, rho):
    """Eq. (15): N (m,) novelties, rho > 0 -> w (m,).

    w_i = m exp(N_i / rho) / sum_j exp(N_j / rho).  Dividing numerator and denominator by
    exp(max N / rho) changes nothing, and afterwards every exponent is <= 0: no term can
    overflow, the largest is exactly 1, so the sum is >= 1 and never 0."""
    N = np.asarray(N, dtype=float)
    shifted = (N - N.max()) / rho            # <= 0; the most novel instance gets 0
    e = np.exp(shifted)                      # in [0, 1]; exp of a very negative number is 0
    return len(N) * e / e.sum()
