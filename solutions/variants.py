"""Walls a student could hand in for exercise 7, right and wrong: tests/test_exercises.py
runs the checker on each.  They live here, not in the tests, because a right one is an
answer.  Each is the reference UWallNav with other pieces of wall (pymunk boxes, or
rounded segments); L, R, B, T are the rectangle's left, right, bottom and top."""
import numpy as np
import pymunk

from solutions.ex7 import UWallNav


class Pieces(UWallNav):
    """The reference with the pieces of `boxes` (x0, y0, x1, y1 each) instead."""

    def boxes(self, L, R, B, T):
        raise NotImplementedError

    def _build(self, task):
        self.goal = (0.0, 0.5)
        cx, cy = float(task[0]), float(task[1])
        for box in self.boxes(cx - 0.3, cx + 0.3, cy - 0.2, cy + 0.2):
            self.space.add(pymunk.Poly.create_box_bb(self.space.static_body, pymunk.BB(*box)))


# ---------------------------------------------------------------- right
class Outside(Pieces):
    """Just outside the rectangle, 0.05 thick: its inner faces on the rectangle's sides."""

    def boxes(self, L, R, B, T):
        return [(L - 0.05, B, L, T + 0.05), (R, B, R + 0.05, T + 0.05), (L - 0.05, T, R + 0.05, T + 0.05)]


class Astride(Pieces):
    """Centred on the sides, 0.05 thick."""

    def boxes(self, L, R, B, T):
        h = 0.025
        return [(L - h, B, L + h, T + h), (R - h, B, R + h, T + h), (L - h, T - h, R + h, T + h)]


class Segments(UWallNav):
    """Three pymunk segments of radius 0.02 along the sides (rounded ends meet at the corners)."""

    def _build(self, task):
        self.goal = (0.0, 0.5)
        cx, cy = float(task[0]), float(task[1])
        L, R, B, T = cx - 0.3, cx + 0.3, cy - 0.2, cy + 0.2
        for a, b in (((L, B), (L, T)), ((L, T), (R, T)), ((R, T), (R, B))):
            self.space.add(pymunk.Segment(self.space.static_body, a, b, 0.02))


# ---------------------------------------------------------------- wrong
class Gaps(Pieces):
    """0.05 gaps at the top corners: the sides stop 0.05 short of the top, the top piece
    0.05 short of each side."""

    def boxes(self, L, R, B, T):
        t = 0.04
        return [(L, B, L + t, T - 0.05), (R - t, B, R, T - 0.05), (L + 0.05, T - t, R - 0.05, T)]


class Slits(Pieces):
    """The top piece 0.05 short of each end, the sides full height: 0.01 slits at the corners."""

    def boxes(self, L, R, B, T):
        t = 0.04
        return [(L, B, L + t, T), (R - t, B, R, T), (L + 0.05, T - t, R - 0.05, T)]


class NoTop(Pieces):
    def boxes(self, L, R, B, T):
        return [(L, B, L + 0.04, T), (R - 0.04, B, R, T)]


class NoLeft(Pieces):
    def boxes(self, L, R, B, T):
        return [(R - 0.04, B, R, T), (L, T - 0.04, R, T)]


class Box(Pieces):
    """Four sides: closed towards the start too."""

    def boxes(self, L, R, B, T):
        return [(L, B, L + 0.04, T), (R - 0.04, B, R, T), (L, T - 0.04, R, T), (L, B, R, B + 0.04)]


class TooFar(Pieces):
    """A U 0.1 outside the rectangle."""

    def boxes(self, L, R, B, T):
        return [(L - 0.14, B, L - 0.1, T + 0.14), (R + 0.1, B, R + 0.14, T + 0.14),
                (L - 0.14, T + 0.1, R + 0.14, T + 0.14)]


class Thick(Pieces):
    """0.08 thick, across the sides."""

    def boxes(self, L, R, B, T):
        h = 0.04
        return [(L - h, B, L + h, T + h), (R - h, B, R + h, T + h), (L - h, T - h, R + h, T + h)]


class Fixed(UWallNav):
    """Ignores the task: the U never moves."""

    def _build(self, task):
        super()._build(np.zeros(2))


class WideSample(UWallNav):
    def sample_task(self, rng):
        return rng.uniform(-0.5, 0.5, size=2)


class NarrowSample(UWallNav):
    def sample_task(self, rng):
        return rng.uniform(-0.05, 0.05, size=2)


class InThePath(UWallNav):
    """The original environment's U across the straight path too."""

    def original_task(self, rng):
        return np.zeros(2)


RIGHT = [Outside, Astride, Segments]
WRONG = [Gaps, Slits, NoTop, NoLeft, Box, TooFar, Thick, Fixed, WideSample, NarrowSample, InThePath]


class Diagonal(UWallNav):
    """Every centre on the line cx = cy: each coordinate uniform, the two not independent."""

    def sample_task(self, rng):
        c = rng.uniform(-0.1, 0.1)
        return np.array([c, c])


class Clipped(UWallNav):
    """A normal clipped to +-0.1: about a third of the values exactly at the edges."""

    def sample_task(self, rng):
        return np.clip(rng.normal(0.0, 0.1, size=2), -0.1, 0.1)


WRONG += [Diagonal, Clipped]
