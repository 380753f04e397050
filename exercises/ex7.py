"""Exercise 7: the U-shaped wall of the paper's Fig. 1.  Check: python -m exercises.check 7
Measure: python -m exercises.lab uwall"""
import numpy as np
import pymunk

import envs_nav


class UWallNav(envs_nav.NavEnv):
    """Start (0, -0.5), goal (0, 0.5); task (cx, cy): a wall on three sides of the
    rectangle [cx - 0.3, cx + 0.3] x [cy - 0.2, cy + 0.2], its left, right and top sides,
    open at the bottom (towards the start).  Each of the three pieces is at most 0.05
    thick and lies within 0.05 of its side (inside the rectangle, outside it or across its
    edge); the side pieces run the full height and the corners are closed."""

    def original_task(self, rng):
        raise NotImplementedError

    def sample_task(self, rng):
        raise NotImplementedError

    def _build(self, task):
        raise NotImplementedError
