"""Exercise 5: a behaviour of one position.  Check: python -m exercises.check 5
Measure: python -m exercises.lab final-position"""
import numpy as np


def final_position_distance(b, b_star):
    """b (..., H, 2) traces, b_star (H, 2) -> (...,) Euclidean distances between the
    final positions only."""
    raise NotImplementedError
