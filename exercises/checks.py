"""The checkers of EXERCISES.md, one per exercise: CHECKS[n](ans, seed=0, record=None).

`ans` is the answer (the module exercises/exN.py, or any namespace with its names).  A
checker returns None or a note when every check passes, raises Wrong with what was
tested when one fails, and NotDone (or the stub's NotImplementedError) when the answer
is not complete yet.  `seed` selects another set of the checker's random streams;
`record` is the file where exercise 4 keeps the first complete predictions (None: keep
nothing).  exercises/check.py runs them: `python -m exercises.check N|all`.

Where exercise N's checker check_N is, all in exercises/:

    checks_weights.py     1  nav_distance, novelty_weights: eqs. (14), (15), (20)
                          2  ess, rho_for_ess: the temperature
                          4  LARGEST, RAISING_W: mixing, eq. (18)
                          5  final_position_distance: eq. (19)
                          6  switch_off: weighting off after k
    checks_estimator.py   3  es_gradient, smoothed_gradient_cubic, es_gradient_antithetic:
                             eq. (8) from eq. (7)
    checks_wall.py        7  UWallNav: the U-shaped wall
    checks_common.py         what they all use: Wrong, NotDone, expect, close, streams,
                             m_softmax, fmt, shown_path
"""
from exercises.checks_common import NotDone, Wrong, close, expect, fmt, m_softmax, shown_path, streams
from exercises.checks_weights import check_1, check_2, check_4, check_5, check_6
from exercises.checks_estimator import check_3, check_estimator
from exercises.checks_wall import check_7, check_wall

__all__ = ["CHECKS", "NotDone", "Wrong", "check_1", "check_2", "check_3", "check_4", "check_5",
           "check_6", "check_7", "check_estimator", "check_wall", "close", "expect", "fmt",
           "m_softmax", "shown_path", "streams"]

CHECKS = {1: check_1, 2: check_2, 3: check_3, 4: check_4, 5: check_5, 6: check_6, 7: check_7}
