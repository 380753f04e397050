"""Exercise 7, reference answer: the U-shaped wall of the paper's Fig. 1."""
import numpy as np
import pymunk

import envs_nav


class UWallNav(envs_nav.NavEnv):
    """Start (0, -0.5), goal (0, 0.5); task (cx, cy): a three-sided wall on the sides of
    the rectangle [cx - 0.3, cx + 0.3] x [cy - 0.2, cy + 0.2], open towards the start.

    Here the three pieces lie inside the rectangle, 0.04 thick, their outer faces on its
    sides; the top piece runs the whole width, so the corners are closed."""

    start = np.array([0.0, -0.5])
    thickness = 0.04

    def original_task(self, rng):
        """M_1: the U away from the straight path, centred at (0.6, 0.6)."""
        return np.array([0.6, 0.6])

    def sample_task(self, rng):
        """New environments: the centre uniform within +-0.1 of the origin, in the way."""
        return rng.uniform(-0.1, 0.1, size=2)

    def _build(self, task):
        self.goal = (0.0, 0.5)
        cx, cy = float(task[0]), float(task[1])
        left, right, bottom, top = cx - 0.3, cx + 0.3, cy - 0.2, cy + 0.2
        t = self.thickness
        pieces = (pymunk.BB(left, bottom, left + t, top),       # left side
                  pymunk.BB(right - t, bottom, right, top),     # right side
                  pymunk.BB(left, top - t, right, top))         # the closed side, towards the goal
        for bb in pieces:
            self.space.add(pymunk.Poly.create_box_bb(self.space.static_body, bb))
