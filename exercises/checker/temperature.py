"""The checker of exercise 2: ess and rho_for_ess, the temperature at which eq. (15)'s
weights have a given effective sample size, on novelties of any scale and offset."""
import numpy as np

import weights
from exercises.checker.common import Wrong, calls, close, expect, floats, fmt, own, streams, value

TARGETS = (1.5, 6.0, 15.0)


def check_ess(ans, seed):
    rng = streams(seed, 2)
    cases = [[1.0] * 8, [16.0] + [0.0] * 15, [2.0, 2, 0, 0], [3.0, 1.0], [30.0, 10.0], list(rng.uniform(0, 3, 16))]
    results = calls(ans, "ess", [(np.array(w),) for w in cases], trace=True)
    for w, result in zip(cases, results):
        got, w = floats(value(result, f"on w = {fmt(w)}", "ess")), np.array(w)
        want = w.sum() ** 2 / np.sum(w * w)
        expect(got is not None and got.shape == (), f"ess({fmt(w)}) should give one number, got {got!r}")
        expect(not (close(got, 1 / want) and not close(want, 1.0)), f"ess({fmt(w)}) gave {float(got):.4g}, "
               f"which is 1 / ESS: the ESS is (sum w)^2 / sum w^2 = {want:.4g}")
        expect(close(got, want), f"ess({fmt(w)}) gave {float(got):.4g}; (sum w)^2 / sum w^2 = {want:.4g}")


def novelty_sets(seed):
    """[(group, what, N)]: the base sets, then other scales, then a large offset."""
    rng = streams(seed, 22)
    spread = rng.uniform(0, 0.5, 16)
    return [("base", "novelties in [0, 0.5]", rng.uniform(0, 0.5, 16)),
            ("base", "15 novelties 0 and one 1", np.r_[np.zeros(15), 1.0]),
            ("base", "small novelties, exponential with mean 0.02", rng.exponential(0.02, 16)),
            ("scale", "novelties on a scale of 1e-5 (1e-5 U(0, 0.5))", 1e-5 * spread),
            ("scale", "novelties on a scale of 1e4 (1e4 U(0, 0.5))", 1e4 * spread),
            ("offset", "novelties 100 + U(0, 0.5)", 100.0 + spread)]


WHY = {"scale": "a fixed range or grid of temperatures cannot serve every scale of novelties: search "
                "relative to the novelties' spread, or widen the bracket until it holds the target",
       "offset": "adding a constant to every novelty changes neither the weights nor the ESS, so neither "
                 "should it change the temperature: compute the weights with weights.novelty_weights "
                 "(eq. (15) with the largest novelty subtracted; exp(N / rho) of your own overflows here)"}


def check_rho_for_ess(ans, seed):
    passed = set()
    for group, what, N in novelty_sets(seed):              # one set at a time: a wrong answer stops early
        results = calls(ans, "rho_for_ess", [(N, t) for t in TARGETS])
        for t, result in zip(TARGETS, results):
            judge_rho(group, what, N, t, result, passed)


def judge_rho(group, what, N, t, result, passed):
    """One temperature of rho_for_ess, its ESS within 1% of the target t."""
    rho = floats(value(result, f"on {what}, target {t}", "rho_for_ess"))
    at = f"rho_for_ess(N, {t}) on {what}"
    expect(rho is not None and rho.shape == (), f"{at} should give one number, got {rho!r}")
    rho = float(rho)
    if not (np.isfinite(rho) and rho > 0):
        if group != "base" and "base" in passed:
            raise Wrong(f"{at} gave rho = {rho:g}, not a temperature > 0: {WHY[group]}")
        raise Wrong(f"{at} gave rho = {rho:g}: a temperature is a number > 0")
    w = weights.novelty_weights(N, rho)
    got = float(w.sum() ** 2 / np.sum(w * w))
    if abs(got - t) < 0.01 * t:
        passed.add(group)
        return
    message = f"{at} gave rho = {rho:.4g}, whose weights have ESS {got:.3f}, not {t}"
    if group != "base" and "base" in passed:
        raise Wrong(f"{message}; it passed on novelties in [0, 0.5]: {WHY[group]}")
    if np.max(np.abs(N)) / rho > 709:              # where exp(N / rho) overflows
        raise Wrong(f"{message}: at that temperature exp(N / rho) overflows (N / rho reaches "
                    f"{np.max(np.abs(N)) / rho:.3g}), so a softmax of your own gives nan; compute the weights "
                    "with weights.novelty_weights (eq. (15) with the largest novelty subtracted)")
    raise Wrong(message + f" (novelties from {N.min():.3g} to {N.max():.3g}; the ESS should be "
                "within 1% of the target)")


def check_2(ans, seed=0, record=None):
    own(ans, ["ess", "rho_for_ess"])
    check_ess(ans, seed)
    check_rho_for_ess(ans, seed)
