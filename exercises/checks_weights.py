"""The checkers of the instance-weight exercises: 1 (nav_distance, novelty_weights),
2 (ess, rho_for_ess), 4 (the predictions on mixing), 5 (final_position_distance) and
6 (switch_off).  CHECKS in exercises/checks.py collects them with the others."""
import datetime
import json
import os

import numpy as np

import envs_nav
import nes
from machinery import pool
import weights
from exercises.checks_common import NotDone, Wrong, close, expect, fmt, m_softmax, shown_path, streams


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
