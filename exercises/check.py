"""Checkers for EXERCISES.md: `python -m exercises.check N` (or `python exercises/check.py N`)
checks your exercises/exN.py.

    python -m exercises.check 3               # your answer to exercise 3
    python -m exercises.check 3 --reference   # the reference answer (exercises/reference.py)
    python -m exercises.check all --reference # every exercise (what CI runs)

Prints RIGHT or WRONG with the first check that failed, and exits 0 (right) or 1.
Each check_N(answer) takes the module (or any namespace) holding the answer.
"""
import argparse
import importlib
import os
import sys

if __package__ in (None, ""):        # run as `python exercises/check.py N`: find the repository
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np

import envs_nav
import nes
from machinery import pool
import weights


class Wrong(Exception):
    """A failed check; the message says what was tested, not what the answer is."""


def expect(condition, message):
    if not condition:
        raise Wrong(message)


def close(a, b, rtol=1e-9, atol=1e-12):
    a = np.asarray(a, dtype=float)
    return a.shape == np.shape(b) and bool(np.allclose(a, b, rtol=rtol, atol=atol))


# ---------------------------------------------------------------- 1: eqs. (14), (15), (20)
def check_1(ans):
    b_star = np.zeros((4, 2))
    d = ans.nav_distance(np.tile([3.0, 4.0], (4, 1)), b_star)
    expect(close(d, 5.0), f"nav_distance: a trace 3 right and 4 up of b* at every step gave {d}")
    one = b_star.copy()
    one[2] = 0.0, 2.0
    d = ans.nav_distance(one, b_star)
    expect(close(d, 0.5), f"nav_distance: a trace 2 away from b* at one step of 4 gave {d}; "
           "eq. (20) is over all H steps")
    rng = np.random.default_rng(0)
    b, b_star = rng.normal(size=(5, 6, 2)), rng.normal(size=(6, 2))
    loop = [np.mean([np.hypot(*(b[i, t] - b_star[t])) for t in range(6)]) for i in range(5)]
    d = ans.nav_distance(b, b_star)
    expect(close(d, loop), f"nav_distance of m = 5 traces (5, 6, 2) against b* (6, 2) should give "
           f"5 distances by eq. (20); got {np.round(d, 4)}")
    w = ans.novelty_weights(np.array([0.0, np.log(3.0)]), 1.0)
    expect(close(w, [0.5, 1.5]), f"novelty_weights([0, ln 3], rho=1) gave {w}; eq. (15) has a "
           "factor m and a softmax")
    N = rng.uniform(0, 1, size=16)
    w = ans.novelty_weights(N, 0.1)
    expect(close(w.sum(), 16.0), f"the 16 weights should sum to m = 16, they sum to {w.sum()}")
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
def check_2(ans):
    for w, want in (([1.0] * 8, 8.0), ([16.0] + [0.0] * 15, 1.0), ([2.0, 2, 0, 0], 2.0),
                    ([3.0, 1.0], 1.6), ([30.0, 10.0], 1.6)):
        got = ans.ess(np.array(w))
        expect(close(got, want), f"ess({w}) gave {got}")
    rng = np.random.default_rng(1)
    for N in (rng.uniform(0, 0.5, 16), np.r_[np.zeros(15), 1.0], rng.exponential(0.02, 16)):
        for target in (1.5, 4.0, 8.0, 15.0):
            rho = ans.rho_for_ess(N, target)
            expect(np.isfinite(rho) and rho > 0, f"rho_for_ess should give a temperature > 0, got {rho}")
            got = ans.ess(weights.novelty_weights(N, rho))
            expect(abs(got - target) < 0.01 * target, f"rho_for_ess(N, {target}) gave rho = {rho:.4g}, "
                   f"whose weights have ESS {got:.3f} (novelties from {N.min():.3g} to {N.max():.3g})")


# ---------------------------------------------------------------- 3: eq. (8) from eq. (7)
def check_3(ans):
    a, c = np.array([1.0, 2.0, 0.5, 3.0]), np.array([0.3, -0.2, 0.1, 0.0])
    quadratic = lambda x: -0.5 * np.sum(a * (x - c) ** 2)
    theta, sigma = np.array([0.1, 0.4, -0.3, 0.2]), 0.05
    true = -a * (theta - c)
    g = ans.es_gradient(quadratic, theta, sigma, 10, np.random.default_rng(5))
    expect(np.shape(g) == (4,), f"es_gradient should return a (d,) vector, got shape {np.shape(g)}")
    again = ans.es_gradient(quadratic, theta, sigma, 10, np.random.default_rng(5))
    expect(np.array_equal(g, again), "es_gradient should draw its noise from rng only (the same "
           "rng seed gave different estimates)")
    rng = np.random.default_rng(6)
    mean = np.mean([ans.es_gradient(quadratic, theta, sigma, 50, rng) for _ in range(300)], axis=0)
    err = np.linalg.norm(mean - true) / np.linalg.norm(true)
    expect(err < 0.05, f"the mean of 300 estimates (m = 50) is {np.round(mean, 3)}; the analytic "
           f"gradient of the quadratic is {np.round(true, 3)} (relative error {err:.2f})")
    error = {m: np.mean([np.linalg.norm(ans.es_gradient(quadratic, theta, sigma, m, rng) - true)
                         for _ in range(40)]) for m in (10, 400)}
    expect(error[400] < error[10] / 3, f"the error should shrink as m grows: mean error {error[10]:.3f} "
           f"at m = 10, {error[400]:.3f} at m = 400")
    x, wq = np.polynomial.hermite_e.hermegauss(40)           # E over eps ~ N(0, 1), exactly
    wq = wq / wq.sum()
    for th in (-1.0, 0.0, 0.5, 2.0):
        for s in (0.05, 0.3, 1.0):
            want = float(np.sum(wq * (th + s * x) ** 3 * x)) / s
            got = ans.smoothed_gradient_cubic(th, s)
            expect(close(got, want, rtol=1e-8, atol=1e-10),
                   f"smoothed_gradient_cubic({th}, {s}) gave {got}; numerical integration "
                   f"gives {want:.6g}")


# ---------------------------------------------------------------- 4: mixing, eq. (18)
FIG1 = dict(N=np.array([0.1, 0.5, 0.6]), Qu=np.array([-40.0, -50.0, -90.0]), rho_n=0.1, rho_q=10.0)


def check_4(ans):
    N, Qu, rn, rq = FIG1["N"], FIG1["Qu"], FIG1["rho_n"], FIG1["rho_q"]
    computed = dict(novelty=weights.novelty_weights(N, rn), quality=weights.quality_weights(Qu, rq),
                    literal=weights.mixing_weights(N, Qu, rq),
                    product=weights.product_mixing_weights(N, Qu, rn, rq))
    expect(set(ans.LARGEST) == set(computed), f"LARGEST needs the keys {sorted(computed)}")
    expect(None not in ans.LARGEST.values(), "fill in every prediction in LARGEST (0, 1 or 2)")
    wrong = [k for k, w in computed.items() if ans.LARGEST[k] != int(np.argmax(w))]
    expect(not wrong, f"LARGEST: {len(wrong)} of the 4 predictions wrong; compute the four "
           "weight vectors with weights.py and look again")
    rng = np.random.default_rng(2)                           # raise w_j and see where grad moves
    eps, f = rng.normal(size=(16, 50)), -rng.uniform(10, 100, 16)
    moved = {}
    for name, fit in (("raw_return", f), ("rank_utility", nes.rank_utility(f))):
        w = np.ones(16)
        up = w.copy()
        up[3] *= 2
        delta = nes.weighted_gradient(eps, fit, up, 0.05) - nes.weighted_gradient(eps, fit, w, 0.05)
        moved[name] = "towards" if delta @ eps[3] > 0 else "away"
    expect(set(ans.RAISING_W) == set(moved) and all(v in ("towards", "away") for v in ans.RAISING_W.values()),
           'RAISING_W needs raw_return and rank_utility, each "towards" or "away"')
    wrong = [k for k in moved if ans.RAISING_W[k] != moved[k]]
    expect(not wrong, f"RAISING_W: {len(wrong)} of the 2 answers wrong; look at the sign of "
           "w_j f_j in eq. (13)")


# ---------------------------------------------------------------- 5: eq. (19), final position
def check_5(ans):
    b_star = np.array([[0, -0.5], [0, -0.4], [0, -0.3], [0, -0.2], [0, -0.2]])
    detour = np.array([[0, -0.5], [-0.1, -0.4], [-0.2, -0.3], [-0.1, -0.2], [0, -0.2]])
    d = ans.final_position_distance(detour, b_star)
    expect(close(d, 0.0), f"a trace with another path but the same end as b* gave {d}")
    moved = b_star.copy()
    moved[-1] += 0.3, 0.4
    d = ans.final_position_distance(moved, b_star)
    expect(close(d, 0.5), f"a trace equal to b* but for its end, 0.3 right and 0.4 up, gave {d}")
    rng = np.random.default_rng(3)
    b, b_star = rng.normal(size=(6, 5, 2)), rng.normal(size=(5, 2))
    want = [np.hypot(*(b[i, -1] - b_star[-1])) for i in range(6)]
    d = ans.final_position_distance(b, b_star)
    expect(close(d, want), f"for m = 6 traces (6, 5, 2) expected 6 distances, got {np.round(d, 4)}")


# ---------------------------------------------------------------- 6: weighting off after k
def check_6(ans):

    def marked(g, f, b):
        return np.arange(1.0, len(f) + 1) * 2 / (len(f) + 1)        # sums to m, not all 1

    f, b = np.zeros(4), np.zeros((4, 3, 2))
    fn = ans.switch_off(marked, 3)
    for g in range(8):
        w = np.asarray(fn(g, f, b), dtype=float)
        want = marked(g, f, b) if g < 3 else np.ones(4)
        expect(close(w, want), f"switch_off(weight_fn, 3) at generation {g} gave {w}")
    w0 = [np.asarray(ans.switch_off(marked, 0)(g, f, b), dtype=float) for g in range(3)]
    expect(all(close(w, np.ones(4)) for w in w0), "switch_off(weight_fn, 0) should never weight")
    # a real run: k = 0 is CA, k >= G is the weighted run, exactly
    env = envs_nav.make(1, 15)
    task = np.array([-0.3, 0.2])
    b_star = nes.rollout(env, nes.init_theta(2, 2, np.random.default_rng(1)))[1]
    theta = nes.init_theta(2, 2, np.random.default_rng(0))
    wf = lambda g, f, b: weights.product_mixing_weights(weights.novelty(b, b_star), f, 0.1, 2.0)
    with pool.Evaluator(lambda: envs_nav.make(1, 15), 1) as ev:
        run = lambda fn: nes.evolve(ev, theta, task, 3, 0.05, 0.05, 4, (0, 1), weight_fn=fn)[0]
        expect(np.array_equal(run(ans.switch_off(wf, 0)), run(None)),
               "on a real run, switch_off(weight_fn, 0) should give exactly CA's theta")
        expect(np.array_equal(run(ans.switch_off(wf, 3)), run(wf)),
               "on a 3-generation run, switch_off(weight_fn, 3) should give the weighted run's theta")


# ---------------------------------------------------------------- 7: the U-shaped wall
def _walk(env, actions, start=None):
    """Reset, optionally teleport to `start`, take the actions; (final position, reached goal)."""
    env.reset(seed=0)
    if start is not None:
        env.x, env.y = start
    for a in actions:
        _, _, terminated, _, _ = env.step(np.array(a, dtype=float))
        if terminated:
            return np.array([env.x, env.y]), True
    return np.array([env.x, env.y]), False


def check_7(ans):
    import warnings
    from gymnasium.utils.env_checker import check_env
    expect(issubclass(ans.UWallNav, envs_nav.NavEnv), "UWallNav should subclass envs_nav.NavEnv")
    env = ans.UWallNav(100)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
    expect(np.allclose(env.start, [0, -0.5]) and np.allclose(env.goal, [0, 0.5]),
           "start should be (0, -0.5) and goal (0, 0.5), as in Case II")
    up = [(0.0, 0.1)] * 30
    env.set_task(env.original_task(np.random.default_rng(0)))
    expect(_walk(env, up)[1], "in the original environment the straight path to the goal should be free")
    rng = np.random.default_rng(4)
    tasks = [env.sample_task(rng) for _ in range(20)]
    expect(all(np.shape(t) == (2,) and np.all(np.abs(t) <= 0.1) for t in tasks),
           "sample_task should give centres (cx, cy) within +-0.1 of the origin")
    for cx, cy in tasks[:5]:
        env.set_task(np.array([cx, cy]))
        where = f"with the wall at ({cx:.3f}, {cy:.3f})"
        end, reached = _walk(env, up)
        expect(not reached and cy + 0.05 - 1e-9 < end[1] < cy + 0.2, f"{where} the straight path "
               "up from the start should enter the U and stop within a step of its closed side; "
               f"it ended at {np.round(end, 3)}")
        for a, inside in (((-0.1, 0), lambda p: p[0] > cx - 0.3), ((0.1, 0), lambda p: p[0] < cx + 0.3)):
            end, _ = _walk(env, [a] * 10, start=(cx, cy))
            expect(inside(end), f"{where} moving {'left' if a[0] < 0 else 'right'} from the U's "
                   f"centre should be stopped by a side; it reached {np.round(end, 3)}")
        end, _ = _walk(env, [(0, -0.1)] * 6, start=(cx, cy))
        expect(end[1] < cy - 0.25, f"{where} the side facing the start should be open; moving down "
               f"from the U's centre ended at {np.round(end, 3)}")
        detour = [(-0.1, 0)] * 5 + [(0, 0.1)] * 10 + [(0.1, 0)] * 5
        expect(_walk(env, detour)[1], f"{where} going round the outside of the wall should reach the goal")


CHECKS = {1: check_1, 2: check_2, 3: check_3, 4: check_4, 5: check_5, 6: check_6, 7: check_7}


def verdict(n, ans):
    """(right, message) of checker n on the answer namespace `ans`."""
    try:
        CHECKS[n](ans)
    except NotImplementedError:
        return False, f"exercise {n}: NOT DONE YET: exercises/ex{n}.py still raises NotImplementedError"
    except Wrong as exc:
        return False, f"exercise {n}: WRONG: {exc}"
    except Exception as exc:                     # the answer crashed: say where, briefly
        return False, f"exercise {n}: WRONG: your code raised {type(exc).__name__}: {exc}"
    return True, f"exercise {n}: RIGHT: every check passed"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("exercise", choices=[*map(str, CHECKS), "all"])
    parser.add_argument("--reference", action="store_true", help="check exercises/reference.py")
    args = parser.parse_args(argv)
    ok = True
    for n in CHECKS if args.exercise == "all" else [int(args.exercise)]:
        ans = importlib.import_module("exercises.reference" if args.reference else f"exercises.ex{n}")
        right, message = verdict(n, ans)
        print(message)
        ok &= right
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
