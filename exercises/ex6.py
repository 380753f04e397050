"""Exercise 6: weighting off after k generations.  Check: python -m exercises.check 6
Measure: python -m exercises.lab switch-off"""
import numpy as np


def switch_off(weight_fn, k):
    """A weight_fn(g, f, b) for nes.evolve that gives weight_fn's weights in generations
    g < k and w = 1 from generation k on."""
    raise NotImplementedError
