"""Answers a class hands in for exercises 1, 2, 3, 5 and 6, right and wrong, on which
tests/test_exercises_answers.py runs the checkers.  They live here, not in the tests,
because the right ones are answers and most wrong ones are one mistake away from one.

RIGHT[n]: namespaces the checker must accept.  WRONG[n]: (label, namespace, what the
WRONG line must say).  Exercise 7's walls are in variants.py."""
import functools
import types

import numpy as np

import weights


def ns(**names):
    return types.SimpleNamespace(**names)


# ---------------------------------------------------------------- 1: right
def nav_hypot(b, b_star):
    gap = np.asarray(b, dtype=float) - b_star
    return np.hypot(gap[..., 0], gap[..., 1]).mean(axis=-1)


def nav_norm(b, b_star):
    return np.linalg.norm(np.asarray(b, dtype=float) - b_star, axis=-1).mean(axis=-1)


def nav_einsum(b, b_star):
    gap = np.asarray(b, dtype=float) - b_star
    return np.sqrt(np.einsum("...hk,...hk->...h", gap, gap)).mean(axis=-1)


def w_shifted(N, rho):
    N = np.asarray(N, dtype=float)
    e = np.exp((N - N.max()) / rho)
    return len(N) * e / e.sum()


def w_logsumexp(N, rho):
    z = (np.asarray(N, dtype=float) - np.max(N)) / rho
    return len(z) * np.exp(z - np.log(np.sum(np.exp(z))))


def w_mean(N, rho):
    e = np.exp((N - np.max(N)) / rho)
    return e / e.mean()


# ---------------------------------------------------------------- 1: wrong
def w_clipped(N, rho):                   # exp kept finite by clipping the exponents
    e = np.exp(np.clip(np.asarray(N) / rho, -700, 700))
    return len(e) * e / e.sum()


def w_divided_first(N, rho):             # N / rho first, then the max subtracted
    z = np.asarray(N, dtype=float) / rho
    e = np.exp(z - z.max())
    return len(e) * e / e.sum()


def w_naive(N, rho):
    e = np.exp(np.asarray(N) / rho)
    return len(e) * e / e.sum()


def w_normalised(N, rho):                # novelties scaled to [0, 1] first
    N = np.asarray(N, dtype=float)
    span = N.max() - N.min()
    return w_shifted((N - N.min()) / span if span > 0 else N * 0, rho)


def w_in_place(N, rho):
    N -= N.max()
    e = np.exp(N / rho)
    return len(N) * e / e.sum()


def nav_loop(b, b_star):                 # (H, 2) or (n, H, 2) only
    b = np.asarray(b, dtype=float)
    if b.ndim == 2:
        return float(np.mean(np.hypot(b[:, 0] - b_star[:, 0], b[:, 1] - b_star[:, 1])))
    out = np.empty(len(b))
    for i, trace in enumerate(b):
        out[i] = np.mean(np.hypot(trace[:, 0] - b_star[:, 0], trace[:, 1] - b_star[:, 1]))
    return out


def nav_all_axes(b, b_star):             # one mean over everything
    return np.linalg.norm(np.asarray(b) - b_star, axis=-1).mean()


def nav_summed(b, b_star):
    return np.linalg.norm(np.asarray(b) - b_star, axis=-1).sum(axis=-1)


def nav_squared(b, b_star):
    return (((np.asarray(b) - b_star) ** 2).sum(axis=-1)).mean(axis=-1)


def w_repository(N, rho):
    return weights.novelty_weights(N, rho)


RIGHT = {1: [ns(nav_distance=nav_hypot, novelty_weights=w_shifted),
             ns(nav_distance=nav_norm, novelty_weights=w_logsumexp),
             ns(nav_distance=nav_einsum, novelty_weights=w_mean)]}
WRONG = {1: [("clipped exponents", ns(nav_distance=nav_hypot, novelty_weights=w_clipped), "clipping N / rho"),
             ("N / rho before the max", ns(nav_distance=nav_hypot, novelty_weights=w_divided_first),
              "N / rho overflows to inf"),
             ("no max subtracted", ns(nav_distance=nav_hypot, novelty_weights=w_naive), "subtract the largest novelty"),
             ("normalised novelties", ns(nav_distance=nav_hypot, novelty_weights=w_normalised), "do not normalise"),
             ("N changed in place", ns(nav_distance=nav_hypot, novelty_weights=w_in_place), "in place"),
             ("a loop for 2 or 3 axes", ns(nav_distance=nav_loop, novelty_weights=w_shifted),
              "b has any number of leading axes"),
             ("one mean over all axes", ns(nav_distance=nav_all_axes, novelty_weights=w_shifted), "one distance per trace"),
             ("steps summed", ns(nav_distance=nav_summed, novelty_weights=w_shifted), "summed; eq. (20) averages"),
             ("squared distance", ns(nav_distance=nav_squared, novelty_weights=w_shifted), "the squared distance"),
             ("the repository's weights, wrapped", ns(nav_distance=nav_hypot, novelty_weights=w_repository),
              "calls weights.novelty_weights")]}


# ---------------------------------------------------------------- 2
def ess(w):
    p = np.asarray(w, dtype=float) / np.sum(w)
    return float(1.0 / np.sum(p * p))


def _ess_at(N, rho):
    return ess(weights.novelty_weights(N, rho))


def rho_bracketed(N, target):
    """Bisection on log rho, the bracket grown from the novelties' spread."""
    lo = hi = float(np.log(np.ptp(N)))
    while _ess_at(N, np.exp(lo)) > target:
        lo -= 2.0
    while _ess_at(N, np.exp(hi)) < target:
        hi += 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _ess_at(N, np.exp(mid)) < target else (lo, mid)
    return float(np.exp(hi))


def rho_inverse(N, target):
    """Bisection on the inverse temperature beta = 1 / rho, scaled by the spread."""
    scale, lo, hi = float(np.ptp(N)), 0.0, 1.0
    while _ess_at(N, scale / hi) > target:
        lo, hi = hi, 2 * hi
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _ess_at(N, scale / mid) > target else (lo, mid)
    return scale / (0.5 * (lo + hi))


def rho_fixed_bracket(N, target):        # bisection, but in a bracket fixed once for all novelties
    lo, hi = np.log(1e-4), np.log(100.0)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _ess_at(N, np.exp(mid)) < target else (lo, mid)
    return float(np.exp(hi))


def rho_own_softmax(N, target):          # the bracket right, the weights a softmax of its own
    def own(rho):
        e = np.exp(np.asarray(N) / rho)
        return ess(len(N) * e / e.sum())
    lo = hi = float(np.log(np.ptp(N)))
    for _ in range(60):
        if not own(np.exp(lo)) > target:
            break
        lo -= 1.0
    for _ in range(60):
        if not own(np.exp(hi)) < target:
            break
        hi += 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if own(np.exp(mid)) < target else (lo, mid)
    return float(np.exp(hi))


def rho_coarse(N, target):               # ten halvings only
    lo, hi = np.log(np.ptp(N)) - 10, np.log(np.ptp(N)) + 10
    for _ in range(10):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _ess_at(N, np.exp(mid)) < target else (lo, mid)
    return float(np.exp(hi))


RIGHT[2] = [ns(ess=ess, rho_for_ess=rho_bracketed), ns(ess=ess, rho_for_ess=rho_inverse)]
WRONG[2] = [("a fixed bracket", ns(ess=ess, rho_for_ess=rho_fixed_bracket), "a fixed range or grid"),
            ("a softmax of its own", ns(ess=ess, rho_for_ess=rho_own_softmax), "weights.novelty_weights (eq. (15) with"),
            ("ten halvings", ns(ess=ess, rho_for_ess=rho_coarse), "whose weights have ESS"),
            ("1 / ESS", ns(ess=lambda w: 1 / ess(w), rho_for_ess=rho_bracketed), "which is 1 / ESS")]


# ---------------------------------------------------------------- 3: right
def es_plain(f, theta, sigma, m, rng):
    eps = rng.standard_normal((m, len(theta)))
    return np.array([f(theta + sigma * e) for e in eps]) @ eps / (m * sigma)


def es_looked_at_theta(f, theta, sigma, m, rng):
    """One instance at a time, f(theta) evaluated (printed, say) and not used."""
    f(theta)
    total = np.zeros(len(theta))
    for _ in range(m):
        e = rng.normal(size=len(theta))
        total += f(theta + sigma * e) * e
    return total / (m * sigma)


def es_evaluated_twice(f, theta, sigma, m, rng):
    eps = rng.standard_normal((m, len(theta)))
    first = [f(theta + sigma * e) for e in eps]
    again = [f(theta + sigma * e) for e in eps]             # the same points, evaluated again
    return (np.array(first) + np.array(again)) / 2 @ eps / (m * sigma)


def anti_pairs(f, theta, sigma, m, rng):
    half = rng.standard_normal((m // 2, len(theta)))
    return sum((f(theta + sigma * e) - f(theta - sigma * e)) * e for e in half) / (m * sigma)


def anti_centred(f, theta, sigma, m, rng):
    """(f+ - f0) - (f- - f0): equal to eq. (8) but for rounding."""
    f0, total = f(theta), np.zeros(len(theta))
    for _ in range(m // 2):
        e = rng.standard_normal(len(theta))
        total += ((f(theta + sigma * e) - f0) - (f(theta - sigma * e) - f0)) * e
    return total / (m * sigma)


def cubic(theta, sigma):
    return 3.0 * (theta * theta + sigma * sigma)


# ---------------------------------------------------------------- 3: wrong
def shaped(shape, evaluate=lambda f, theta, sigma, e: f(theta + sigma * e)):
    """eq. (8) with the f values passed through `shape` (and f evaluated by `evaluate`)."""
    def es_gradient(f, theta, sigma, m, rng):
        eps = rng.standard_normal((m, len(theta)))
        fit = np.array([evaluate(f, theta, sigma, e) for e in eps])
        return shape(fit, f(theta) if shape is with_f0 else None) @ eps / (m * sigma)
    return es_gradient


def with_f0(fit, f0):
    return fit - f0


def es_other_eps(f, theta, sigma, m, rng):               # one draw for f, another for the sum
    fit = np.array([f(theta + sigma * e) for e in rng.standard_normal((m, len(theta)))])
    return fit @ rng.standard_normal((m, len(theta))) / (m * sigma)


def es_one_axis(f, theta, sigma, m, rng):                # every coordinate of eps_i the same number
    eps = rng.standard_normal(m)[:, None] * np.ones(len(theta))
    return np.array([f(theta + sigma * e) for e in eps]) @ eps / (m * sigma)


def anti_m_pairs(f, theta, sigma, m, rng):               # m pairs, 2m evaluations
    half = rng.standard_normal((m, len(theta)))
    return sum((f(theta + sigma * e) - f(theta - sigma * e)) * e for e in half) / (2 * m * sigma)


def cubic_derivative(theta, sigma):
    return 3.0 * theta * theta


def cubic_sampled(theta, sigma):
    e = np.random.default_rng().standard_normal(20_000)
    return float(np.mean((theta + sigma * e) ** 3 * e) / sigma)


def three(**names):
    return ns(**{"es_gradient": es_plain, "smoothed_gradient_cubic": cubic,
                 "es_gradient_antithetic": anti_pairs, **names})


RIGHT[3] = [three(), three(es_gradient=es_looked_at_theta, es_gradient_antithetic=anti_centred),
            three(es_gradient=es_evaluated_twice)]
WRONG[3] = [("a baseline f(theta)", three(es_gradient=shaped(with_f0)), "subtracts f(theta)"),
            ("a mean baseline", three(es_gradient=shaped(lambda fit, _: fit - fit.mean())), "subtracts the mean"),
            ("centred ranks", three(es_gradient=shaped(lambda fit, _: np.argsort(np.argsort(fit)) / (len(fit) - 1)
                                                       - 0.5)), "the ranks of the f values"),
            ("standardised f", three(es_gradient=shaped(lambda fit, _: (fit - fit.mean()) / fit.std())),
             "standardises the f values"),
            ("f(theta + eps), no sigma", three(es_gradient=shaped(lambda fit, _: fit, lambda f, th, s, e: f(th + e))),
             "not at theta + eps_i"),
            ("other eps in the sum", three(es_gradient=es_other_eps), "use the same eps_i"),
            ("one number per eps_i", three(es_gradient=es_one_axis), "correlated coordinates"),
            ("m antithetic pairs", three(es_gradient_antithetic=anti_m_pairs), "evaluated f at 20 points"),
            ("f'(theta)", three(smoothed_gradient_cubic=cubic_derivative), "f'(theta) itself"),
            ("a Monte-Carlo cubic", three(smoothed_gradient_cubic=cubic_sampled), "not a sample")]


# ---------------------------------------------------------------- 5
def final_hypot(b, b_star):
    gap = np.asarray(b, dtype=float)[..., -1, :] - np.asarray(b_star)[-1]
    return np.hypot(gap[..., 0], gap[..., 1])


def final_norm(b, b_star):
    return np.linalg.norm(np.take(b, -1, axis=-2) - b_star[-1], axis=-1)


def final_last_index(b, b_star):         # b[-1]: the last trace of a batch, not each trace's last step
    return np.linalg.norm(np.asarray(b)[-1] - b_star[-1], axis=-1)


def final_loop(b, b_star):              # (H, 2) or (n, H, 2) only
    b = np.asarray(b, dtype=float)
    if b.ndim == 2:
        return float(np.hypot(*(b[-1] - b_star[-1])))
    return np.array([np.hypot(*(trace[-1] - b_star[-1])) for trace in b])


def final_l1(b, b_star):
    return np.abs(np.asarray(b)[..., -1, :] - b_star[-1]).sum(axis=-1)


RIGHT[5] = [ns(final_position_distance=final_hypot), ns(final_position_distance=final_norm)]
WRONG[5] = [("b[-1]", ns(final_position_distance=final_last_index), "one distance per trace"),
            ("a loop for 2 or 3 axes", ns(final_position_distance=final_loop), "b has any number of leading axes"),
            ("|dx| + |dy|", ns(final_position_distance=final_l1), "|dx| + |dy|"),
            ("eq. (20) instead", ns(final_position_distance=nav_hypot), "the whole trace averaged")]


# ---------------------------------------------------------------- 6
def switch_closure(weight_fn, k):
    def weights_until_k(g, f, b):
        return weight_fn(g, f, b) if g < k else np.ones(len(f))
    return weights_until_k


class Switch:
    def __init__(self, weight_fn, k):
        self.weight_fn, self.k = weight_fn, k

    def __call__(self, g, f, b):
        return self.weight_fn(g, f, b) if g < self.k else np.full(len(f), 1.0)


def _switched(weight_fn, k, g, f, b):
    return np.ones(np.shape(f)[0]) if g >= k else weight_fn(g, f, b)


def switch_partial(weight_fn, k):
    return functools.partial(_switched, weight_fn, k)


def switch_counting(weight_fn, k):       # counts its calls as the generations
    calls = []

    def fn(g, f, b):
        calls.append(g)
        return weight_fn(g, f, b) if len(calls) <= k else np.ones(len(f))
    return fn


def switch_cached(weight_fn, k):         # remembers each generation's weights
    seen = {}

    def fn(g, f, b):
        if g >= k:
            return np.ones(len(f))
        if g not in seen:
            seen[g] = weight_fn(g, f, b)
        return seen[g]
    return fn


def switch_ones_of(ones):
    return lambda weight_fn, k: lambda g, f, b: weight_fn(g, f, b) if g < k else ones(f, b)


RIGHT[6] = [ns(switch_off=switch_closure), ns(switch_off=Switch), ns(switch_off=switch_partial)]
WRONG[6] = [("counting its calls", ns(switch_off=switch_counting), "counts its own calls"),
            ("weights kept per generation", ns(switch_off=switch_cached), "other returns and behaviours"),
            ("np.ones(16)", ns(switch_off=switch_ones_of(lambda f, b: np.ones(16))), "gave 16 weights"),
            ("ones_like(b)", ns(switch_off=switch_ones_of(lambda f, b: np.ones_like(b))), "the shape of b"),
            ("the number 1", ns(switch_off=switch_ones_of(lambda f, b: 1.0)), "the single number 1")]
