"""Exercise 7: the U-shaped wall of the paper's Fig. 1.  Check: python -m exercises.check 7
Measure: python -m exercises.lab uwall"""
import numpy as np
import pymunk

import envs_nav


class UWallNav(envs_nav.NavEnv):
    """Start (0, -0.5), goal (0, 0.5); task (cx, cy): a three-sided wall on the sides of
    the rectangle [cx - 0.3, cx + 0.3] x [cy - 0.2, cy + 0.2], open towards the start."""

    def original_task(self, rng):
        raise NotImplementedError

    def sample_task(self, rng):
        raise NotImplementedError

    def _build(self, task):
        raise NotImplementedError
