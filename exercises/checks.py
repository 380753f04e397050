"""The checkers of EXERCISES.md, one per exercise: CHECKS[n](ans, seed=0, record=None).

`ans` is the answer (the module exercises/exN.py, or any namespace with its names).  A
checker returns None or a note when every check passes, raises Wrong with what was
tested when one fails, and NotDone (or the stub's NotImplementedError) when the answer
is not complete yet.  `seed` selects another set of the checker's random streams;
`record` is the file where exercise 4 keeps the first complete predictions (None: keep
nothing).  exercises/check.py runs them: `python -m exercises.check N|all`.
"""
import datetime
import json
import os

import numpy as np
import pymunk

import envs_nav
import nes
from machinery import pool
import weights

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


# ---------------------------------------------------------------- 1: eqs. (14), (15), (20)
def check_1(ans, seed=0, record=None):
    b_star = np.zeros((4, 2))
    d = ans.nav_distance(np.tile([3.0, 4.0], (4, 1)), b_star)
    expect(close(d, 5.0), f"nav_distance: a trace 3 right and 4 up of b* at every step gave {d}")
    one = b_star.copy()
    one[2] = 0.0, 2.0
    d = ans.nav_distance(one, b_star)
    expect(close(d, 0.5), f"nav_distance: a trace 2 away from b* at one step of 4 gave {d}; "
           "eq. (20) averages over all H steps")
    rng = streams(seed, 1)
    b, b_star = rng.normal(size=(5, 6, 2)), rng.normal(size=(6, 2))
    loop = [np.mean([np.hypot(*(b[i, t] - b_star[t])) for t in range(6)]) for i in range(5)]
    d = ans.nav_distance(b, b_star)
    expect(close(d, loop), f"nav_distance of m = 5 traces (5, 6, 2) against b* (6, 2) should give "
           f"5 distances by eq. (20); got {np.round(d, 4)}")
    w = ans.novelty_weights(np.array([0.0, np.log(3.0)]), 1.0)
    expect(not close(w, [1.5, 0.5]), f"novelty_weights([0, ln 3], rho=1) gave {w}: the more novel "
           "instance should get the larger weight")
    expect(close(w, [0.5, 1.5]), f"novelty_weights([0, ln 3], rho=1) gave {w}; eq. (15) has a "
           "factor m and a softmax")
    N = rng.uniform(0, 1, size=16)
    w = ans.novelty_weights(N, 0.1)
    expect(close(np.sum(w), 16.0), f"the 16 weights should sum to m = 16, they sum to {np.sum(w)}")
    expect(np.array_equal(np.argsort(w, kind="stable"), np.argsort(N, kind="stable")),
           "a more novel instance should get a larger weight")
    expect(close(ans.novelty_weights(N + 7.0, 0.1), w), "adding a constant to every novelty "
           "should not change the weights")
    expect(close(ans.novelty_weights(N, 1e9), np.ones(16), rtol=1e-6), "as rho -> inf every "
           "weight should tend to 1")
    with np.errstate(all="ignore"):
        w = ans.novelty_weights(np.array([0.0, 50.0]), 1e-3)
    expect(close(w, [0.0, 2.0]), f"novelty_weights([0, 50], rho=1e-3) gave {w}: exp(5e4) "
           "overflows; make the softmax stable")


# ---------------------------------------------------------------- 2: the temperature
def check_2(ans, seed=0, record=None):
    for w, want in (([1.0] * 8, 8.0), ([16.0] + [0.0] * 15, 1.0), ([2.0, 2, 0, 0], 2.0),
                    ([3.0, 1.0], 1.6), ([30.0, 10.0], 1.6)):
        got = ans.ess(np.array(w))
        expect(close(got, want), f"ess({w}) gave {got}")
    rng = streams(seed, 2)
    for N in (rng.uniform(0, 0.5, 16), np.r_[np.zeros(15), 1.0], rng.exponential(0.02, 16)):
        for target in (1.5, 4.0, 8.0, 15.0):
            rho = ans.rho_for_ess(N, target)
            expect(np.isfinite(rho) and rho > 0, f"rho_for_ess should give a temperature > 0, got {rho}")
            got = ans.ess(weights.novelty_weights(N, rho))
            expect(abs(got - target) < 0.01 * target, f"rho_for_ess(N, {target}) gave rho = {rho:.4g}, "
                   f"whose weights have ESS {got:.3f} (novelties from {N.min():.3g} to {N.max():.3g})")


# ---------------------------------------------------------------- 3: eq. (8) from eq. (7)
# The test function: a concave quadratic with f(theta) = 0 at the test point, so that the
# plain eq. (8) estimate's variance is small (about (d + 1) |grad f|^2 / m): the checks of
# the mean below cannot fail a right answer by chance.  Scale errors are caught exactly,
# by comparing the estimate with eq. (8) on the very points where f was evaluated.
A3, C3 = np.array([1.0, 2.0, 0.5, 3.0]), np.array([0.3, -0.2, 0.1, 0.0])
THETA3, SIGMA3 = np.array([0.1, 0.4, -0.3, 0.2]), 0.05
SHIFT3 = 0.5 * np.sum(A3 * (THETA3 - C3) ** 2)


def bowl(x):
    return -0.5 * np.sum(A3 * (x - C3) ** 2) + SHIFT3


class Probe:
    """A test function that records every point it is evaluated at."""

    def __init__(self, fn, d):
        self.fn, self.d, self.points = fn, d, []

    def __call__(self, x):
        x = np.array(x, dtype=float)
        if x.shape != (self.d,):
            raise Wrong(f"f was called on an array of shape {x.shape}: it takes one point "
                        f"theta + sigma eps_i of shape ({self.d},) and returns a number")
        self.points.append(x)
        return float(self.fn(x))


FACTORS = (("m / (m - 1)", lambda m, s: m / (m - 1), "eq. (8) divides by m sigma, not (m - 1) sigma"),
           ("-1", lambda m, s: -1.0, "the sign is flipped"),
           ("sigma", lambda m, s: s, "eq. (8) divides the sum by m sigma, not by m"),
           ("1 / sigma", lambda m, s: 1 / s, "eq. (8) divides by sigma once, not twice"),
           ("m", lambda m, s: float(m), "eq. (8) divides the sum by m sigma"),
           ("1 / m", lambda m, s: 1 / m, "eq. (8) divides by m once, not twice"),
           ("2", lambda m, s: 2.0, "m is the number of instances (twice the number of antithetic pairs)"),
           ("1 / 2", lambda m, s: 0.5, "m is the number of instances (twice the number of antithetic pairs)"))


def estimate(est, name, theta, sigma, m, rng, fn=bowl, mirrored=False):
    """est(f, theta, sigma, m, rng), checked against eq. (8) on the points where it
    evaluated f.  Returns (the estimate, the eps_i (m, d) of its draws)."""
    d = theta.size
    probe = Probe(fn, d)
    g = np.asarray(est(probe, theta.copy(), sigma, m, rng), dtype=float)
    expect(g.shape == (d,), f"{name} should return a (d,) = ({d},) vector, got shape {g.shape}")
    expect(np.all(np.isfinite(g)), f"{name} gave a non-finite estimate {g}")
    where = f"{name}(f, theta, sigma, m = {m}, rng)"
    expect(probe.points, f"{where} never evaluated f")
    points = np.unique(np.array(probe.points), axis=0)     # f(x) twice at one x counts once
    at_theta = np.all(points == theta, axis=1)
    points = points[~at_theta]
    eps = (points - theta) / sigma
    fit = np.array([fn(x) for x in points])
    if at_theta.any() and len(points) == m and close(g, (fit - fn(theta)) @ eps / (m * sigma), 1e-7, 1e-9):
        raise Wrong(f"{where} subtracts f(theta) from every f(theta + sigma eps_i), a baseline: "
                    "it lowers the variance, but eq. (8) as printed has none (the follow-up asks why "
                    "antithetic pairs need none)")
    expect(len(points) == m, f"{where} evaluated f at {len(points)} points other than theta; "
           "eq. (8) with m instances evaluates it once at each of the m points theta + sigma eps_i")
    want = fit @ eps / (m * sigma)
    if not close(g, want, rtol=1e-7, atol=1e-9):
        c = float(g @ want / (want @ want))
        if np.linalg.norm(g - c * want) <= 1e-6 * np.linalg.norm(want):
            for label, factor, why in FACTORS:
                if abs(c / factor(m, sigma) - 1) < 1e-6:
                    raise Wrong(f"{where} is {label} times eq. (8) on the points where it evaluated f: {why}")
            raise Wrong(f"{where} is {c:.4g} times eq. (8) on the points where it evaluated f: "
                        "eq. (8) is (1 / (m sigma)) sum_i f(theta + sigma eps_i) eps_i, no other factor")
        rel = np.linalg.norm(g - want) / np.linalg.norm(want)
        raise Wrong(f"{where} is not (1 / (m sigma)) sum_i f(theta + sigma eps_i) eps_i over the m "
                    f"points where it evaluated f (it is off by {rel:.2g} of its size): use the same "
                    "eps_i to evaluate f and in the sum")
    if mirrored:
        pair = np.abs(eps[:, None, :] + eps[None, :, :]).max(axis=2) < 1e-9
        lonely = int(np.sum(~pair.any(axis=1)))
        expect(lonely == 0, f"{where} should evaluate f at m / 2 mirrored pairs theta + sigma eps_j "
               f"and theta - sigma eps_j; {lonely} of its {m} points have no mirror image")
    return g, eps


def check_estimator(est, name, seed, k, mirrored=False):
    """The checks common to both estimators of exercise 3 (streams k, k + 1, ...)."""
    theta, sigma = THETA3, SIGMA3
    true = -A3 * (theta - C3)
    g, _ = estimate(est, name, theta, sigma, 10, streams(seed, k), mirrored=mirrored)
    again, _ = estimate(est, name, theta, sigma, 10, streams(seed, k), mirrored=mirrored)
    expect(np.array_equal(g, again), f"{name} should draw its noise from rng only: the same rng "
           "stream gave two different estimates")
    other, _ = estimate(est, name, theta, sigma, 10, streams(seed, k + 1), mirrored=mirrored)
    expect(not np.array_equal(g, other), f"{name} gave the same estimate for two different rng "
           "streams: draw eps from rng (not from a generator of your own with a fixed seed)")
    rng = streams(seed, k + 2)
    runs = [estimate(est, name, theta, sigma, 400, rng, mirrored=mirrored) for _ in range(30)]
    eps = np.concatenate([e for _, e in runs])
    mean, var, fourth = float(eps.mean()), float(eps.var()), float(np.mean(eps ** 4))
    expect(abs(mean) < 0.05 and abs(var - 1) < 0.07 and abs(fourth - 3 * var ** 2) < 0.5,
           f"the eps_i = (x_i - theta) / sigma of the points x_i where {name} evaluated f have mean "
           f"{mean:.3f}, variance {var:.3f} and fourth moment {fourth:.2f}; eq. (7) has "
           "eps ~ N(0, I): mean 0, variance 1, fourth moment 3")
    mean_g = np.mean([g for g, _ in runs], axis=0)
    err = np.linalg.norm(mean_g - true) / np.linalg.norm(true)
    expect(err < 0.15, f"the mean of 30 estimates of {name} (m = 400) is {fmt(mean_g)}; the "
           f"quadratic's gradient is {fmt(true)} (relative error {err:.2f}; eq. (8)'s stays "
           "below 0.15)")
    few = [estimate(est, name, theta, sigma, 4, rng, mirrored=mirrored)[0] for _ in range(30)]
    error = {4: np.mean([np.linalg.norm(g - true) for g in few]),
             400: np.mean([np.linalg.norm(g - true) for g, _ in runs])}
    expect(error[400] < error[4] / 3, f"the error of {name} should shrink like 1 / sqrt(m): mean "
           f"error {error[4]:.3f} at m = 4, {error[400]:.3f} at m = 400")


def check_3(ans, seed=0, record=None):
    check_estimator(ans.es_gradient, "es_gradient", seed, 10)
    x, wq = np.polynomial.hermite_e.hermegauss(40)           # E over eps ~ N(0, 1), exactly
    wq = wq / wq.sum()
    for th in (-1.0, 0.0, 0.5, 2.0):
        for s in (0.05, 0.3, 1.0):
            want = float(np.sum(wq * (th + s * x) ** 3 * x)) / s
            got = ans.smoothed_gradient_cubic(th, s)
            expect(close(got, want, rtol=1e-8, atol=1e-10),
                   f"smoothed_gradient_cubic({th}, {s}) gave {got}; numerical integration "
                   f"gives {want:.6g}")
    check_estimator(ans.es_gradient_antithetic, "es_gradient_antithetic", seed, 20, mirrored=True)


# ---------------------------------------------------------------- 4: mixing, eq. (18)
FIG1 = dict(N=np.array([0.1, 0.5, 0.6]), Qu=np.array([-40.0, -50.0, -90.0]), rho_n=0.1, rho_q=10.0)
RULES = dict(novelty="eq. (15)", quality="eq. (17)", literal="eq. (18) as printed",
             product="the product rule")


def predictions(ans):
    """The answer's 6 predictions as {question: value}, after checking their form."""
    largest, raising = getattr(ans, "LARGEST", None), getattr(ans, "RAISING_W", None)
    expect(isinstance(largest, dict) and set(largest) == set(RULES),
           f"LARGEST should be a dict with the keys {sorted(RULES)}")
    expect(isinstance(raising, dict) and set(raising) == {"raw_return", "rank_utility"},
           "RAISING_W should be a dict with the keys raw_return and rank_utility")
    for k, v in largest.items():
        expect(v is None or (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 0 <= v <= 2),
               f"LARGEST[{k!r}] is {v!r}: an instance index is 0, 1 or 2")
    for k, v in raising.items():
        expect(v in (None, "towards", "away"), f'RAISING_W[{k!r}] is {v!r}: write "towards" or "away"')
    if None in [*largest.values(), *raising.values()]:
        raise NotDone("fill in every prediction in LARGEST and RAISING_W (0, 1 or 2; "
                      '"towards" or "away")')
    return {**{f"LARGEST[{k!r}]": int(v) for k, v in largest.items()},
            **{f"RAISING_W[{k!r}]": v for k, v in raising.items()}}


def first_predictions(record, now):
    """The first complete predictions, kept in the file `record` (written now if absent)."""
    shown = shown_path(record)
    if os.path.exists(record):
        try:
            with open(record) as fh:
                kept = json.load(fh)["predictions"]
            if set(kept) != set(now):
                raise ValueError
        except (OSError, ValueError, KeyError, TypeError):
            raise Wrong(f"{shown} is not a record this checker wrote: restore it (it holds your "
                        "first predictions, e.g. git checkout it) or ask your teacher") from None
        return kept
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    part = record + ".part"
    with open(part, "w") as fh:
        json.dump(dict(predictions=now, recorded=when, note="your first complete predictions; "
                       "commit this file with your answers"), fh, indent=1)
    os.replace(part, record)
    return now


def check_4(ans, seed=0, record=None):
    now = predictions(ans)
    N, Qu, rn, rq = FIG1["N"], FIG1["Qu"], FIG1["rho_n"], FIG1["rho_q"]
    w = dict(novelty=m_softmax(N / rn), quality=m_softmax(Qu / rq), literal=m_softmax(N * Qu / rq),
             product=m_softmax(N / rn + Qu / rq))
    truth, why = {}, {}
    for k, v in w.items():
        truth[f"LARGEST[{k!r}]"] = int(np.argmax(v))
        why[f"LARGEST[{k!r}]"] = f"{RULES[k]} gives w = {fmt(v)}"
    rng = streams(seed, 4)                                   # double w_j and see where the update moves
    m, j = 16, 3
    eps, f = rng.normal(size=(m, 50)), -rng.uniform(10, 100, m)
    for name, fit, what in (("raw_return", f, "every raw navigation return is < 0"),
                            ("rank_utility", nes.rank_utility(f), "every rank utility is > 0")):
        up = np.ones(m)
        up[j] = 2.0
        delta = ((up - 1.0) * fit) @ eps / (m * 0.05)       # eq. (13) with w_j doubled, minus w = 1
        key = f"RAISING_W[{name!r}]"
        truth[key] = "towards" if delta @ eps[j] > 0 else "away"
        why[key] = f"doubling w_j adds w_j f_j eps_j / (m sigma) to the update, and {what}"
    wrong = [k for k in truth if now[k] != truth[k]]
    if record is None:                                       # nothing kept: say only how many
        expect(not wrong, f"{len(wrong)} of the 6 predictions wrong (run python -m exercises.check 4 "
               "to keep your first predictions and see which)")
        return None
    first = first_predictions(record, now)
    score = (f"your first predictions, kept in {shown_path(record)}, had "
             f"{sum(first[k] == truth[k] for k in truth)} of 6 right")
    expect(not wrong, f"{len(wrong)} of the 6 predictions wrong: " +
           "; ".join(f"{k} (you: {now[k]!r}; {why[k]})" for k in wrong) + f"; {score}")
    return score


# ---------------------------------------------------------------- 5: eq. (19), final position
def check_5(ans, seed=0, record=None):
    b_star = np.array([[0, -0.5], [0, -0.4], [0, -0.3], [0, -0.2], [0, -0.2]])
    detour = np.array([[0, -0.5], [-0.1, -0.4], [-0.2, -0.3], [-0.1, -0.2], [0, -0.2]])
    d = ans.final_position_distance(detour, b_star)
    expect(close(d, 0.0), f"a trace with another path but the same end as b* gave {d}")
    moved = b_star.copy()
    moved[-1] += 0.3, 0.4
    d = ans.final_position_distance(moved, b_star)
    expect(close(d, 0.5), f"a trace equal to b* but for its end, 0.3 right and 0.4 up, gave {d}")
    rng = streams(seed, 5)
    b, b_star = rng.normal(size=(6, 5, 2)), rng.normal(size=(5, 2))
    want = [np.hypot(*(b[i, -1] - b_star[-1])) for i in range(6)]
    d = ans.final_position_distance(b, b_star)
    expect(close(d, want), f"for m = 6 traces (6, 5, 2) expected 6 distances, got {np.round(d, 4)}")


# ---------------------------------------------------------------- 6: weighting off after k
def check_6(ans, seed=0, record=None):
    rng = streams(seed, 6)
    m = 6
    f, b = -rng.uniform(10, 100, m), rng.normal(size=(m, 5, 2))

    def marked(g, f, b):
        """Weights that say which generation, returns and behaviours they came from."""
        score = 0.3 * (g + 1) * np.arange(len(f)) + 0.01 * np.asarray(f) + 0.1 * np.sum(b, axis=(1, 2))
        return m_softmax(score)

    for k in (4, 0, 20):
        fn = ans.switch_off(marked, k)
        for g in range(9):
            w = np.asarray(fn(g, f.copy(), b.copy()), dtype=float)
            want = marked(g, f, b) if g < k else np.ones(m)
            if close(w, want):
                continue
            where = f"switch_off(weight_fn, {k}) at generation {g}"
            if g >= k:
                raise Wrong(f"{where} gave {fmt(w)}: from generation k on every weight is 1")
            other = [h for h in range(-2, 12) if close(w, marked(h, f, b))]
            expect(not other, f"{where} gave weight_fn's weights of generation {other[0] if other else ''}: "
                   "call weight_fn with the generation g it is called with (its temperature depends on g)")
            expect(not close(w, np.ones(m)), f"{where} gave w = 1: the weights are on while g < k")
            raise Wrong(f"{where} gave {fmt(w)}, not weight_fn(g, f, b) = {fmt(want)}: pass g, f and b "
                        "through unchanged")
    # a real run: k = 0 is CA, k = G the weighted run, k in between switches at k, exactly
    env = envs_nav.make(1, 15)
    task = np.array([-0.3, 0.2])
    b_star = nes.rollout(env, nes.init_theta(2, 2, np.random.default_rng(1)))[1]
    theta = nes.init_theta(2, 2, np.random.default_rng(0))

    def wf(g, f, b):                                          # a temperature that changes with g
        return weights.product_mixing_weights(weights.novelty(b, b_star), f, 0.05 * (g + 1), 2.0)

    def mine(g, f, b):
        return wf(g, f, b) if g < 2 else np.ones(len(f))

    with pool.Evaluator(lambda: envs_nav.make(1, 15), 1) as ev:
        def run(fn):
            return nes.evolve(ev, theta, task, 3, 0.05, 0.05, 4, (0, 1), weight_fn=fn)[0]
        expect(np.array_equal(run(ans.switch_off(wf, 0)), run(None)),
               "on a real run, switch_off(weight_fn, 0) should give exactly CA's theta")
        expect(np.array_equal(run(ans.switch_off(wf, 3)), run(wf)),
               "on a 3-generation run, switch_off(weight_fn, 3) should give the weighted run's theta")
        expect(np.array_equal(run(ans.switch_off(wf, 2)), run(mine)),
               "on a 3-generation run, switch_off(weight_fn, 2) should give the theta of weights in "
               "generations 0 and 1 and w = 1 in generation 2")


# ---------------------------------------------------------------- 7: the U-shaped wall
BAND = 0.05          # each piece of wall lies within BAND of its side of the rectangle
MARGIN = 0.005       # test points keep this far from the band's edges: no test lands on a face


def walk(env, actions, start=None):
    """Reset, optionally teleport to `start`, take the actions; (final position, reached goal)."""
    env.reset(seed=0)
    if start is not None:
        env.x, env.y = start
    for a in actions:
        _, _, terminated, _, _ = env.step(np.array(a, dtype=float))
        if terminated:
            return np.array([env.x, env.y]), True
    return np.array([env.x, env.y]), False


def free(env, p, q):
    return not env.blocked(float(p[0]), float(p[1]), float(q[0]), float(q[1]))


def first_contact(env, p, q):
    """The first point of the move p -> q that a wall stops (bisection on env.blocked), or None."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    if free(env, p, q):
        return None
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if free(env, p, p + mid * (q - p)):
            lo = mid
        else:
            hi = mid
    return p + hi * (q - p)


def escape(env, x0, x1, y0, y1):
    """A move from inside the U to beyond BAND of its left, top or right side that nothing
    stops, as (p, q, where), or None.  Rays from 9 points inside: left, up and right
    first, then every half degree."""
    out = BAND + MARGIN
    left, right, top, floor = x0 - out, x1 + out, y1 + out, y0 + 0.04
    fan = np.arange(-30.0, 210.001, 0.5)
    angles = np.radians(np.r_[180.0, 90.0, 0.0, fan[(fan != 180) & (fan != 90) & (fan != 0)]])
    dx, dy = np.cos(angles), np.sin(angles)
    inner = BAND + 0.01
    starts = [(px, py) for px in (x0 + inner, 0.5 * (x0 + x1), x1 - inner)
              for py in (y0 + inner, 0.5 * (y0 + y1), y1 - inner)]
    for i in range(len(angles)):
        for px, py in starts:
            t = min((left - px) / dx[i] if dx[i] < -1e-12 else np.inf,
                    (right - px) / dx[i] if dx[i] > 1e-12 else np.inf,
                    (top - py) / dy[i] if dy[i] > 1e-12 else np.inf,
                    (floor - py) / dy[i] if dy[i] < -1e-12 else np.inf)
            qx, qy = px + t * dx[i], py + t * dy[i]
            if qy <= floor + 1e-9 or not free(env, (px, py), (qx, qy)):
                continue                          # leaves through the open side, or stopped
            if qx <= left + 1e-9 and qy < y1 - BAND:
                where = "left side"
            elif qx >= right - 1e-9 and qy < y1 - BAND:
                where = "right side"
            elif x0 + BAND < qx < x1 - BAND:
                where = "top side"
            else:
                where = "top corner"
            return (px, py), (qx, qy), where
    return None


def further(env, p, q):
    """Whether a wall stops the move p -> q continued by 0.3 (inside the arena)."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    r = np.clip(q + 0.3 * (q - p) / np.linalg.norm(q - p), -0.999, 0.999)
    return not free(env, q, r)


def check_wall(env, cx, cy):
    """The geometry of the U at centre (cx, cy), through env.blocked only."""
    x0, x1, y0, y1 = cx - 0.3, cx + 0.3, cy - 0.2, cy + 0.2
    at = f"with the U at ({cx:.3f}, {cy:.3f})"
    p2 = lambda p: f"({p[0]:.3f}, {p[1]:.3f})"
    inner, out = BAND + MARGIN, BAND + MARGIN
    for y in (y0 + inner + 0.005, cy, y1 - inner - 0.005):
        p, q = (x0 + inner, y), (x1 - inner, y)
        expect(free(env, p, q), f"{at} the move {p2(p)} -> {p2(q)} inside the U is blocked: nothing "
               f"lies inside the rectangle further than {BAND} from its sides")
    for x in (x0 + inner + 0.005, cx, x1 - inner - 0.005):
        p, q = (x, y0 - 0.1), (x, y1 - inner)
        expect(free(env, p, q), f"{at} the move {p2(p)} -> {p2(q)} into the U from below is blocked: "
               "the side facing the start is open")
    corners = [(x0 - out, y0 - 0.1), (x0 - out, y1 + out), (x1 + out, y1 + out), (x1 + out, y0 - 0.1)]
    for p, q in zip(corners, corners[1:]):
        expect(free(env, p, q), f"{at} the move {p2(p)} -> {p2(q)} round the outside, just beyond "
               f"{BAND} of the rectangle's sides, is blocked: the wall lies within {BAND} of them")
    leak = escape(env, x0, x1, y0, y1)
    if leak is not None:
        p, q, where = leak
        if further(env, p, q):
            raise Wrong(f"{at} nothing stops the move {p2(p)} -> {p2(q)} within {BAND} beyond the "
                        f"rectangle's {where}, only further out: the wall lies within {BAND} of the sides")
        raise Wrong(f"{at} the move {p2(p)} -> {p2(q)} gets out of the U through its {where}: the "
                    "three sides are closed, corners included")
    heights, across = (y0 + 0.06, cy, y1 - 0.06), (x0 + 0.07, cx, x1 - 0.07)
    probes = [("left", 0, x0, [((cx, y), (x0 - out, y)) for y in heights]),
              ("right", 0, x1, [((cx, y), (x1 + out, y)) for y in heights]),
              ("top", 1, y1, [((x, cy), (x, y1 + out)) for x in across])]
    for side, axis, line, segments in probes:
        for inside, outside in segments:
            a, b = first_contact(env, inside, outside), first_contact(env, outside, inside)
            expect(a is not None and b is not None, f"{at} nothing stops the move "
                   f"{p2(inside)} -> {p2(outside)} through the {side} side")
            lo, hi = sorted((a[axis], b[axis]))              # the piece's two faces
            xy, along = "xy"[axis], "height y" if axis == 0 else "x"
            expect(abs(lo - line) <= BAND + 1e-6 and abs(hi - line) <= BAND + 1e-6 and hi - lo <= BAND + 1e-6,
                   f"{at} the {side} piece at {along} = {inside[1 - axis]:.3f} runs from {xy} = {lo:.3f} "
                   f"to {hi:.3f}; the rectangle's {side} side is at {xy} = {line:.3f}: each piece lies "
                   f"within {BAND} of its side and is at most {BAND} thick")


def check_7(ans, seed=0, record=None):
    import warnings
    from gymnasium.utils.env_checker import check_env
    expect(isinstance(ans.UWallNav, type) and issubclass(ans.UWallNav, envs_nav.NavEnv),
           "UWallNav should subclass envs_nav.NavEnv")
    env = ans.UWallNav(100)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
    expect(np.allclose(env.start, [0, -0.5]) and np.allclose(env.goal, [0, 0.5]),
           "start should be (0, -0.5) and goal (0, 0.5), as in Case II")
    rng = streams(seed, 7)
    tasks = np.array([env.sample_task(rng) for _ in range(200)], dtype=float)
    expect(tasks.shape == (200, 2) and np.all(np.abs(tasks) <= 0.1 + 1e-12),
           "sample_task should give centres (cx, cy) within +-0.1 of the origin")
    expect(np.all(tasks.min(axis=0) < -0.08) and np.all(tasks.max(axis=0) > 0.08)
           and np.all(np.abs(tasks.mean(axis=0)) < 0.025),
           f"200 centres from sample_task span {fmt(tasks.min(axis=0))} to {fmt(tasks.max(axis=0))} "
           f"with mean {fmt(tasks.mean(axis=0))}: draw them uniformly within +-0.1 of the origin")
    one = [env.sample_task(np.random.default_rng(s)) for s in (1, 1, 2)]
    expect(np.array_equal(one[0], one[1]) and not np.array_equal(one[0], one[2]),
           "sample_task should draw its centre from rng")
    original = np.asarray(env.original_task(np.random.default_rng(0)), dtype=float)
    expect(original.shape == (2,) and np.allclose(original, [0.6, 0.6]),
           f"original_task gave {original}: the original environment has the U at (0.6, 0.6)")
    up = [(0.0, 0.1)] * 30
    env.set_task(original)
    expect(len(env.space.shapes) > 0 and all(s.body.body_type == pymunk.Body.STATIC
                                             for s in env.space.shapes),
           "the wall should be pymunk static shapes in self.space (as envs_nav.ObstacleNav's square)")
    expect(walk(env, up)[1], "in the original environment the straight path to the goal should be free")
    new = [(0.0, 0.0), (0.1, 0.1), (-0.1, -0.1), (0.1, -0.1), (-0.1, 0.1), *tasks[:2]]
    for cx, cy in new:
        env.set_task(np.array([cx, cy]))
        check_wall(env, cx, cy)
        at = f"with the U at ({cx:.3f}, {cy:.3f})"
        end, reached = walk(env, up)
        expect(not reached and cy + 0.2 - BAND - 0.1 - 1e-9 <= end[1] <= cy + 0.2 + BAND + 1e-9,
               f"{at} the straight path up from the start should enter the U and stop within a "
               f"step of its closed side; it ended at {np.round(end, 3)}")
        detour = [(-0.1, 0)] * 5 + [(0, 0.1)] * 10 + [(0.1, 0)] * 5
        expect(walk(env, detour)[1], f"{at} going round the outside of the wall should reach the goal")
    env.set_task(original)
    check_wall(env, *original)


CHECKS = {1: check_1, 2: check_2, 3: check_3, 4: check_4, 5: check_5, 6: check_6, 7: check_7}
