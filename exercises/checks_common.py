"""What every checker of exercises/checks.py uses: the verdicts Wrong and NotDone, the
comparisons expect and close, the checker's random streams, and the formatting of
numbers and paths in its messages."""
import os

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))     # for shown_path


class Wrong(Exception):
    """A failed check; the message says what was tested and, where it can, what kind of
    mistake gives that result."""


class NotDone(Exception):
    """The answer is not complete yet (a prediction still None)."""


def expect(condition, message):
    if not condition:
        raise Wrong(message)


def close(a, b, rtol=1e-9, atol=1e-12):
    a = np.asarray(a, dtype=float)
    return a.shape == np.shape(b) and bool(np.allclose(a, b, rtol=rtol, atol=atol))


def streams(seed, k):
    """The checker's random stream k; `seed` selects another set of streams (the tests
    run the checkers on many)."""
    return np.random.default_rng([seed, k])


def m_softmax(score):
    """m * softmax(score): the form of eqs. (15)-(18), computed here independently."""
    z = np.exp(np.asarray(score, dtype=float) - np.max(score))
    return len(z) * z / z.sum()


def fmt(v, digits=3):
    return "(" + ", ".join(f"{x:.{digits}g}" for x in np.ravel(v)) + ")"


def shown_path(path):
    """A path as the user would type it: relative to the repository when inside it."""
    path = os.path.abspath(path)
    rel = os.path.relpath(path, ROOT)
    return path if rel.startswith("..") else rel
