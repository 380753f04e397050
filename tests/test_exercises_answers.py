"""Right and wrong answers per exercise, judged by the checkers in this process, each on
several of the checkers' random streams.

Answers that a class hands in and that are right, or one mistake away from right, are in
solutions/classroom.py and solutions/variants.py (they are answers; those tests skip when
a teacher has withheld the folder).  Here: wrong answers that are no answer at all (the
repository's own functions, shapes and types), and the reference with one mistake put in.
Every wrong one must be WRONG with a message that names its mistake.
"""
import functools
import importlib
import os
import types

import numpy as np
import pytest

import envs_nav
import weights
from exercises import check

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOLUTIONS = os.path.join(ROOT, "solutions")
HAVE_SOLUTIONS = os.path.isfile(os.path.join(SOLUTIONS, "__init__.py"))
needs_solutions = pytest.mark.skipif(not HAVE_SOLUTIONS, reason="solutions/ withheld by the teacher")
if HAVE_SOLUTIONS:
    from solutions import classroom, variants
    SOL = {n: importlib.import_module(f"solutions.ex{n}") for n in check.CHECKS}
SEEDS = (0, 1, 2)


def verdict(n, ans, seed=0):
    """check.verdict, the files of solutions/ counted as the answer's own (answers are built from them)."""
    return check.verdict(n, ans, seed=seed, trusted=[SOLUTIONS])


def expect_wrong(n, ans, says, seeds=SEEDS):
    for seed in seeds:
        right, message = verdict(n, ans, seed)
        assert not right and message.startswith(f"exercise {n}: WRONG: ") and says in message, (seed, message)
        assert "\n" not in message


def answer(n, **names):
    """The reference answer to exercise n with some names replaced."""
    ref = SOL[n]
    return types.SimpleNamespace(**{**{k: getattr(ref, k) for k in dir(ref) if not k.startswith("_")}, **names})


# ---------------------------------------------------------------- right
def right_answers():
    if not HAVE_SOLUTIONS:
        return []
    out = [pytest.param(n, a, id=f"{n}-{i}") for n, answers in classroom.RIGHT.items() for i, a in enumerate(answers)]
    return out + [pytest.param(7, types.SimpleNamespace(UWallNav=cls), id=f"7-{cls.__name__}") for cls in variants.RIGHT]


@needs_solutions
@pytest.mark.parametrize("n, ans", right_answers())
def test_right_answers_pass_on_several_streams(n, ans):
    """Exercise 3's extra evaluations of f (at theta, or twice at a point) and its
    antithetic pair written as (f+ - f0) - (f- - f0) among them; exercises 3 and 7, the
    slow ones, on one stream (their references run on more in test_exercises.py)."""
    for seed in SEEDS if n not in (3, 7) else SEEDS[:1]:
        right, message = verdict(n, ans, seed)
        assert right, (seed, message)


# ---------------------------------------------------------------- wrong, from solutions/
def wrong_answers():
    if not HAVE_SOLUTIONS:
        return []
    return [pytest.param(n, ans, says, id=f"{n}-{label}") for n, answers in classroom.WRONG.items()
            for label, ans, says in answers]


@needs_solutions
@pytest.mark.parametrize("n, ans, says", wrong_answers())
def test_answers_one_mistake_from_right_fail_naming_it(n, ans, says):
    expect_wrong(n, ans, says)


WALLS = {"Gaps": "top corner", "Slits": "top corner", "NoTop": "through its top side",
         "NoLeft": "through its left side", "Box": "the side facing the start is open",
         "TooFar": "only further out", "Thick": "at most 0.05 thick",
         "Fixed": "straight path to the goal should be free", "WideSample": "within +-0.1",
         "NarrowSample": "do not look uniform on [-0.1, 0.1]", "InThePath": "U at (0.6, 0.6)",
         "Diagonal": "their cx and cy are correlated (r = 1.00)",
         "Clipped": "exactly at -0.1 or 0.1: a clipped distribution"}


@needs_solutions
@pytest.mark.parametrize("wall", sorted(WALLS))
def test_exercise7_walls_that_break_the_text_fail(wall):
    assert getattr(variants, wall) in variants.WRONG
    expect_wrong(7, types.SimpleNamespace(UWallNav=getattr(variants, wall)), WALLS[wall], seeds=(0, 1))


# ---------------------------------------------------------------- wrong, no answer at all
def ns(**names):
    return types.SimpleNamespace(**names)


def own_weights(N, rho):
    return weights.softmax_weights(-np.asarray(N), rho)


NO_ANSWER = [  # (exercise, names, what the message must say)
    (1, ns(nav_distance=weights.nav_distance, novelty_weights=weights.novelty_weights), "is weights.nav_distance"),
    (1, ns(nav_distance=lambda b, s: 5.0, novelty_weights=own_weights), "expected (0.5)"),
    (1, ns(nav_distance=weights.trace_l2_distance, novelty_weights=own_weights), "is weights.trace_l2_distance"),
    (1, ns(nav_distance=lambda b, s: [1, 2], novelty_weights=own_weights), "gave shape (2,), not ()"),
    (1, ns(nav_distance=lambda b, s: "five", novelty_weights=own_weights), "returned 'five', not numbers"),
    (1, ns(nav_distance=functools.partial(weights.nav_distance), novelty_weights=own_weights),
     "is weights.nav_distance, the repository's own"),
    (2, ns(ess=lambda w: np.sum(np.square(w)) / np.sum(w) ** 2, rho_for_ess=lambda N, t: 1.0), "which is 1 / ESS"),
    (2, ns(ess=lambda w: float(len(w)), rho_for_ess=lambda N, t: 1.0), "ess((16, 0, 0"),
    (2, ns(ess=lambda w: np.sum(w) ** 2 / np.sum(np.square(w)), rho_for_ess=lambda N, t: 1.0), "whose weights have ESS"),
    (2, ns(ess=lambda w: np.sum(w) ** 2 / np.sum(np.square(w)), rho_for_ess=lambda N, t: np.array([1.0])),
     "should give one number"),
    (2, ns(ess=lambda w: np.sum(w) ** 2 / np.sum(np.square(w)), rho_for_ess=lambda N, t: -1.0),
     "a temperature is a number > 0"),
    (3, ns(es_gradient=lambda f, th, s, m, rng: np.zeros(2), smoothed_gradient_cubic=None,
           es_gradient_antithetic=None), "shape (2,)"),
    (3, ns(es_gradient=lambda f, th, s, m, rng: np.zeros(len(th)), smoothed_gradient_cubic=None,
           es_gradient_antithetic=None), "never evaluated f"),
    (3, ns(es_gradient=lambda f, th, s, m, rng: f(th + s * rng.standard_normal((m, len(th)))),
           smoothed_gradient_cubic=None, es_gradient_antithetic=None), "f was called on an array of shape (10, 8)"),
    (4, ns(LARGEST=dict(novelty=3, quality=0, literal=0, product=0), RAISING_W=dict(raw_return="away",
           rank_utility="away")), "LARGEST['novelty'] is 3: an instance index is 0, 1 or 2"),
    (4, ns(LARGEST=dict(novelty=True, quality=0, literal=0, product=0), RAISING_W=dict(raw_return="away",
           rank_utility="away")), "an instance index is 0, 1 or 2"),
    (4, ns(LARGEST=dict(novelty=1, quality=0, literal=0, product=0), RAISING_W=dict(raw_return="up",
           rank_utility=None)), 'write "towards" or "away"'),
    (4, ns(LARGEST=dict(novelty=1, quality=0, literal=0), RAISING_W=dict(raw_return="away",
           rank_utility="away")), "LARGEST should be a dict with the keys"),
    (5, ns(final_position_distance=weights.nav_distance), "is weights.nav_distance"),
    (5, ns(final_position_distance=lambda b, s: weights.nav_distance(np.asarray(b)[..., -1:, :], s[-1:])),
     "calls weights.nav_distance"),
    (6, ns(switch_off=lambda fn, k: fn), "every weight is 1"),
    (7, ns(UWallNav=envs_nav.ObstacleNav), "is envs_nav.ObstacleNav, the repository's own"),
    (7, ns(UWallNav=type("UWallNav", (envs_nav.ObstacleNav,), {})), "UWallNav's original_task is envs_nav.ObstacleNav.original_task"),
    (7, ns(UWallNav=dict), "subclass envs_nav.NavEnv"),
]


@pytest.mark.parametrize("n, ans, says", NO_ANSWER, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(NO_ANSWER)])
def test_wrong_answers_that_are_no_answer_fail_naming_it(n, ans, says):
    for seed in SEEDS:
        right, message = check.verdict(n, ans, seed=seed)
        assert not right and message.startswith(f"exercise {n}: WRONG: ") and says in message, (seed, message)


@needs_solutions
def test_the_reference_handed_in_by_import_is_not_the_students_work():
    """`from solutions.ex1 import ...` (a teacher's clone): the checker does not trust solutions/."""
    for n, name in ((1, "nav_distance"), (4, "LARGEST"), (6, "switch_off")):
        right, message = check.verdict(n, SOL[n])            # a namespace of its names, from elsewhere
        assert right, message                                 # its own file: its own work
        right, message = check.verdict(n, answer(n))
        assert not right and f"is solutions.ex{n}.{name}, the repository's own" in message, message


# ---------------------------------------------------------------- wrong, the reference with one mistake
class Draws:
    """An rng for the reference estimator whose standard normal draws are replaced."""

    def __init__(self, rng, how):
        self.rng, self.how = rng, how

    def standard_normal(self, size):
        return self.how(self.rng, size)


def with_draws(how, est="es_gradient"):
    return lambda f, th, s, m, rng: getattr(SOL[3], est)(f, th, s, m, Draws(rng, how))


def scaled(factor, est="es_gradient"):
    return lambda f, th, s, m, rng: getattr(SOL[3], est)(f, th, s, m, rng) * factor(m, s)


def one_eps(rng, size):                  # one eps for every instance
    return np.repeat(rng.standard_normal((1, size[1])), size[0], axis=0)


def flip_one(largest, key):
    return {**largest, key: (largest[key] + 1) % 3}


FROM_REFERENCE = [
    (2, lambda: dict(rho_for_ess=lambda N, t: SOL[2].rho_for_ess(N, t) * 1.5), "whose weights have ESS"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: m / (m - 1))), "eq. (8) divides by m sigma, not (m - 1) sigma"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: 1.04)), "is 1.04 times eq. (8)"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: s)), "is sigma times eq. (8)"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: -1.0)), "the sign is flipped"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: 1 / s)), "divides by sigma once, not twice"),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: r.uniform(-3 ** 0.5, 3 ** 0.5, size))),
     "do not look normal (fourth moment 1."),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: 1.3 * r.standard_normal(size))), "have variance 1.6"),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: r.standard_normal(size) + 0.2)), "have mean 0."),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: np.random.default_rng(0).standard_normal(size))),
     "two different rng streams"),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: np.random.default_rng().standard_normal(size))),
     "the same rng stream gave two different estimates"),
    (3, lambda: dict(es_gradient=with_draws(one_eps)), "evaluated f at 1 points"),
    (3, lambda: dict(smoothed_gradient_cubic=lambda th, s: 3 * th ** 2 + s ** 2), "3 theta^2 + 1 sigma^2"),
    (3, lambda: dict(es_gradient_antithetic=SOL[3].es_gradient), "no mirror image"),
    (3, lambda: dict(es_gradient_antithetic=scaled(lambda m, s: 2.0, "es_gradient_antithetic")), "is 2 times eq. (8)"),
    (4, lambda: dict(LARGEST=flip_one(SOL[4].LARGEST, "literal")), "1 of the 6 predictions wrong"),
    (4, lambda: dict(RAISING_W={"raw_return": "towards", "rank_utility": "towards"}), "1 of the 6"),
    (5, lambda: dict(final_position_distance=lambda b, s: SOL[5].final_position_distance(
        np.asarray(b)[..., ::-1, :], s[::-1])), "0.3 right and 0.4 up"),
    (5, lambda: dict(final_position_distance=lambda b, s: SOL[5].final_position_distance(b, s) ** 2),
     "the squared distance"),
    (6, lambda: dict(switch_off=lambda fn, k: SOL[6].switch_off(lambda g, f, b: fn(0, f, b), k)),
     "weights of generation 0"),
    (6, lambda: dict(switch_off=lambda fn, k: SOL[6].switch_off(lambda g, f, b: fn(g + 1, f, b), k)),
     "call weight_fn with the generation g"),
    (6, lambda: dict(switch_off=lambda fn, k: SOL[6].switch_off(fn, k + 1)), "from generation k on every weight is 1"),
    (6, lambda: dict(switch_off=lambda fn, k: lambda g, f, b: SOL[6].switch_off(fn, k)(g, f, b) * (g < k)),
     "every weight is 1"),
    (6, lambda: dict(switch_off=lambda fn, k: SOL[6].switch_off(lambda g, f, b: fn(g, -np.asarray(f), b), k)),
     "pass g, f and b through unchanged"),
]


@needs_solutions
@pytest.mark.parametrize("n, names, says", FROM_REFERENCE, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(FROM_REFERENCE)])
def test_the_reference_with_one_mistake_fails_naming_it(n, names, says):
    expect_wrong(n, answer(n, **names()), says)
