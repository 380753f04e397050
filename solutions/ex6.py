"""Exercise 6, reference answer: weighting off after k generations."""
import numpy as np


def switch_off(weight_fn, k):
    """A weight_fn(g, f, b) for nes.evolve that gives weight_fn's weights in generations
    g < k and w = 1 from generation k on."""
    def weights_until_k(g, f, b):
        if g < k:
            return weight_fn(g, f, b)          # the same g, f and b: the temperature schedule runs on
        return np.ones(len(f))
    return weights_until_k
