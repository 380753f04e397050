"""Exercise 1: novelty weights, eqs. (14), (15) and (20).  Check: python -m exercises.check 1"""
import numpy as np


def nav_distance(b, b_star):
    """Eq. (20): b (..., H, 2) traces, b_star (H, 2) -> (...,) distances."""
    raise NotImplementedError


def novelty_weights(N, rho):
    """Eq. (15): N (m,) novelties, rho > 0 -> w (m,)."""
    raise NotImplementedError
