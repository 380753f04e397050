"""Exercise 5, reference answer: a behaviour of one position."""
import numpy as np


def final_position_distance(b, b_star):
    """b (..., H, 2) traces, b_star (H, 2) -> (...,) Euclidean distances between the
    final positions only."""
    last = np.asarray(b, dtype=float)[..., -1, :]            # (..., 2)
    gap = last - np.asarray(b_star, dtype=float)[-1]
    return np.sqrt(np.sum(gap * gap, axis=-1))
