"""The checker of exercise 3, the ES gradient estimators (es_gradient,
smoothed_gradient_cubic, es_gradient_antithetic).  An estimate is compared with eq. (8)
on the very points where the answer evaluated f (so a wrong factor, a baseline or a
fitness shaping shows exactly, and is named), then the instances' eps_i are tested for
N(0, I), and the mean of many estimates against the gradient."""
import numpy as np

import nes
from exercises.checker import stats
from exercises.checker.common import OWN_CODE, Wrong, calls, close, expect, floats, fmt, own, value
from exercises.checker.shared import FUNCTIONS

FACTORS = (("m / (m - 1)", lambda m, s: m / (m - 1), "eq. (8) divides by m sigma, not (m - 1) sigma"),
           ("-1", lambda m, s: -1.0, "the sign is flipped"),
           ("sigma", lambda m, s: s, "eq. (8) divides the sum by m sigma, not by m"),
           ("1 / sigma", lambda m, s: 1 / s, "eq. (8) divides by sigma once, not twice"),
           ("m", lambda m, s: float(m), "eq. (8) divides the sum by m sigma"),
           ("1 / m", lambda m, s: 1 / m, "eq. (8) divides by m once, not twice"),
           ("2", lambda m, s: 2.0, "m is the number of instances (twice the number of antithetic pairs)"),
           ("1 / 2", lambda m, s: 0.5, "m is the number of instances (twice the number of antithetic pairs)"))
PRINTED = "eq. (8) as printed uses f(theta + sigma eps_i) itself"


def instances(res, name, where, spec, m):
    """(estimate, eps (k, d) of the points other than theta where f was evaluated, once each)."""
    if "bad" in res:
        raise Wrong(f"f was called on an array of shape {tuple(res['bad'])}: it takes one point "
                    f"theta + sigma eps_i of shape ({spec.d},) and returns a number")
    if res["calls"]:
        raise Wrong(f"{name} calls {', '.join(res['calls'])}, the repository's own code: {OWN_CODE}")
    g = floats(res["g"])
    expect(g is not None and g.shape == (spec.d,), f"{name} should return a (d,) = ({spec.d},) vector, "
           f"got {'shape ' + str(g.shape) if g is not None else repr(res['g'])}")
    expect(np.all(np.isfinite(g)), f"{name} gave a non-finite estimate {g}")
    points = np.asarray(res["points"], dtype=float).reshape(-1, spec.d)
    expect(len(points), f"{where} never evaluated f")
    points = np.unique(points, axis=0)                       # f(x) twice at one x counts once
    points = points[~np.all(points == spec.theta, axis=1)]   # and f(theta) not at all
    eps = (points - spec.theta) / spec.sigma
    size = float(np.sqrt(np.mean(eps ** 2))) if len(eps) else 1.0
    expect(size < 5, f"{where} evaluated f about {size * spec.sigma:.2g} from theta: eq. (8) evaluates "
           f"it at theta + sigma eps_i (sigma = {spec.sigma:g}), not at theta + eps_i")
    expect(size > 0.2, f"{where} evaluated f about {size * spec.sigma:.2g} from theta, much closer than "
           f"sigma = {spec.sigma:g}: eq. (8) evaluates it at theta + sigma eps_i, eps_i ~ N(0, I)")
    expect(len(eps) == m, f"{where} evaluated f at {len(eps)} points other than theta; eq. (8) with "
           f"m = {m} instances evaluates it at the m points theta + sigma eps_i (evaluating f at theta, "
           "or at one point twice, is allowed and ignored)")
    return g, eps


def _fit(r, u, eps):
    """(a, b, relative residual) of r ~ a (u @ eps) + b (sum_i eps_i), least squares."""
    X = np.stack([u @ eps, eps.sum(axis=0)], axis=1)
    coef = np.linalg.lstsq(X, r, rcond=None)[0]
    return coef[0], coef[1], np.linalg.norm(X @ coef - r) / max(np.linalg.norm(r), 1e-300)


def diagnose(where, g, eps, F, spec, m):
    """Why g is not eq. (8) on these points: a factor, a baseline, a shaping, or other eps."""
    want = F @ eps / (m * spec.sigma)
    c = float(g @ want / (want @ want))
    if np.linalg.norm(g - c * want) <= 1e-6 * np.linalg.norm(want):
        for label, factor, why in FACTORS:
            if abs(c / factor(m, spec.sigma) - 1) < 1e-6:
                raise Wrong(f"{where} is {label} times eq. (8) on the points where it evaluated f: {why}")
        raise Wrong(f"{where} is {c:.4g} times eq. (8) on the points where it evaluated f: eq. (8) is "
                    "(1 / (m sigma)) sum_i f(theta + sigma eps_i) eps_i, no other factor")
    r, f0 = m * spec.sigma * g, float(spec(spec.theta))
    a, b, res = _fit(r, F, eps)
    if res < 1e-6:
        if abs(a - 1) < 1e-6 and abs(b + f0) < 1e-6 * max(1, abs(f0)):
            raise Wrong(f"{where} subtracts f(theta) from every f(theta + sigma eps_i), a baseline: it lowers "
                        "the variance, but eq. (8) as printed has none (the follow-up asks why antithetic "
                        "pairs need none)")
        if abs(a - 1) < 1e-6 and abs(b + F.mean()) < 1e-6 * max(1, abs(F.mean())):
            raise Wrong(f"{where} subtracts the mean of the f(theta + sigma eps_i), a baseline: {PRINTED}, "
                        "with no baseline")
        if abs(b / a + F.mean()) < 1e-6 * max(1, abs(F.mean())) and min(
                abs(a * F.std(ddof=k) - 1) for k in (0, 1)) < 1e-6:
            raise Wrong(f"{where} standardises the f values, (f - mean) / std (a fitness shaping): {PRINTED}")
        if abs(a - 1) < 1e-6:
            raise Wrong(f"{where} subtracts {-b:.4g} from every f(theta + sigma eps_i), a baseline: {PRINTED}")
        raise Wrong(f"{where} uses {a:.4g} f + {b:.4g} instead of f: {PRINTED}")
    ranks = np.argsort(np.argsort(F)).astype(float)
    for what, u in (("the ranks of the f values (centred or not)", ranks),
                    ("the rank utilities of nes.rank_utility", nes.rank_utility(F))):
        if _fit(r, u, eps)[2] < 1e-6:
            raise Wrong(f"{where} uses {what}, a fitness shaping: {PRINTED}")
    rel = np.linalg.norm(g - want) / np.linalg.norm(want)
    raise Wrong(f"{where} is not (1 / (m sigma)) sum_i f(theta + sigma eps_i) eps_i over the m points "
                f"where it evaluated f (it is off by {rel:.2g} of its size): use the same eps_i to "
                "evaluate f and in the sum")


def unpaired(eps, tol=1e-9):
    """How many rows of eps have no mirror image -eps_i among the rows: each row's candidate
    is the row whose first coordinate is nearest to minus its own."""
    if len(eps) < 2:
        return len(eps)
    order = np.argsort(eps[:, 0])
    first = eps[order, 0]
    pos = np.clip(np.searchsorted(first, -eps[:, 0]), 1, len(eps) - 1)
    nearer = np.abs(first[pos - 1] + eps[:, 0]) < np.abs(first[pos] + eps[:, 0])
    mirror = eps[order[np.where(nearer, pos - 1, pos)]]
    return int(np.sum(np.max(np.abs(mirror + eps), axis=1) >= tol))


def exact(res, name, fn, m, mirrored):
    """The estimate of one result, checked against eq. (8) on its points; (g, eps)."""
    spec = FUNCTIONS[fn]
    where = f"{name}(f, theta, sigma, m = {m}, rng)"
    g, eps = instances(res, name, where, spec, m)
    F = spec(spec.theta + spec.sigma * eps)
    if not close(g, F @ eps / (m * spec.sigma), rtol=1e-7, atol=1e-9):
        diagnose(where, g, eps, F, spec, m)
    if mirrored:
        lonely = unpaired(eps)
        expect(lonely == 0, f"{where} should evaluate f at m / 2 mirrored pairs theta + sigma eps_j "
               f"and theta - sigma eps_j; {lonely} of its {m} points have no mirror image")
    return g, eps


def estimates(ans, name, seed, mirrored):
    """run(fn, m, stream, count, trace): that many estimates of `name`, each checked against
    eq. (8) on its points; [(g, eps)]."""
    def run(fn, m, stream, count=1, trace=False):
        got = ans.ask("estimate", name=name, fn=fn, m=m, seed=[seed, stream], count=count, trace=trace)
        return [exact(res, name, fn, m, mirrored) for res in got]
    return run


def check_exact(ans, name, seed, k, mirrored=False):
    """Eq. (8) on the evaluated points, and noise from rng only (streams k, k + 1, k + 2)."""
    run = estimates(ans, name, seed, mirrored)
    run("tilted", 10, k, trace=True)
    g, _ = run("bowl", 10, k + 1)[0]
    again, _ = run("bowl", 10, k + 1)[0]
    expect(np.array_equal(g, again), f"{name} should draw its noise from rng only: the same rng stream "
           "gave two different estimates")
    other, _ = run("bowl", 10, k + 2)[0]
    expect(not np.array_equal(g, other), f"{name} gave the same estimate for two different rng streams: "
           "draw eps from rng (not from a generator of your own with a fixed seed)")


def check_sampling(ans, name, seed, k, mirrored=False):
    """The eps_i look like N(0, I), many estimates average to the gradient, and the error
    shrinks with m (streams k + 3, k + 4)."""
    run = estimates(ans, name, seed, mirrored)
    many = run("bowl", 100, k + 3, count=30)
    eps = np.concatenate([e for _, e in many])
    if mirrored:                                  # one of each pair, the coordinates other than the first
        eps = eps[eps[:, 0] > 0, 1:]
    problem = stats.standard_normal(eps)
    expect(problem is None, f"the eps_i = (x_i - theta) / sigma of the points x_i where {name} evaluated f "
           f"{problem}; eq. (7) has eps ~ N(0, I): independent coordinates, mean 0, variance 1, normal")
    true, bowl = FUNCTIONS["bowl"].gradient(), FUNCTIONS["bowl"]
    mean_g = np.mean([g for g, _ in many], axis=0)
    err = np.linalg.norm(mean_g - true) / np.linalg.norm(true)
    expect(err < 0.2, f"the mean of 30 estimates of {name} (m = 100) is {fmt(mean_g)}; the quadratic's "
           f"gradient at theta = {fmt(bowl.theta)} is {fmt(true)} (relative error {err:.2f}; eq. (8)'s stays "
           "below 0.2)")
    few = run("bowl", 4, k + 4, count=30)
    error = {m: np.mean([np.linalg.norm(g - true) for g, _ in runs]) for m, runs in ((4, few), (100, many))}
    expect(error[100] < error[4] / 2, f"the error of {name} should shrink like 1 / sqrt(m): mean error "
           f"{error[4]:.3f} at m = 4, {error[100]:.3f} at m = 100")


def check_estimator(ans, name, seed, k, mirrored=False):
    """Every check of one estimator of exercise 3 (streams k to k + 4)."""
    check_exact(ans, name, seed, k, mirrored)
    check_sampling(ans, name, seed, k, mirrored)


def check_cubic(ans):
    x, wq = np.polynomial.hermite_e.hermegauss(40)           # E over eps ~ N(0, 1), exactly
    wq = wq / wq.sum()
    cases = [(th, s) for th in (-1.0, 0.0, 0.5, 2.0) for s in (0.05, 0.3, 1.0)]
    results = calls(ans, "smoothed_gradient_cubic", cases + cases[-1:], trace=True)
    got = [floats(value(r, f"on theta = {c[0]}, sigma = {c[1]}", "smoothed_gradient_cubic"))
           for r, c in zip(results, cases + cases[-1:])]
    for (th, s), v in zip(cases, got):
        expect(v is not None and v.shape == (), f"smoothed_gradient_cubic({th}, {s}) should give one number, "
               f"got {v!r}")
    expect(np.array_equal(got[-1], got[-2]), "smoothed_gradient_cubic gave two different numbers for the "
           "same theta and sigma: the expectation in closed form is a number, not a sample")
    want = np.array([np.sum(wq * (th + s * x) ** 3 * x) / s for th, s in cases])
    v, th, s = np.array(got[:-1], dtype=float), np.array([c[0] for c in cases]), np.array([c[1] for c in cases])
    if close(v, want, rtol=1e-8, atol=1e-10):
        return
    expect(not close(v, 3 * th ** 2, rtol=1e-8, atol=1e-10), "smoothed_gradient_cubic gives 3 theta^2, "
           "f'(theta) itself: the expectation of eq. (8)'s estimate has a term in sigma too (the smoothing)")
    c = (v - 3 * th ** 2) / s ** 2
    if np.allclose(c, c[0], rtol=1e-8):
        raise Wrong(f"smoothed_gradient_cubic gives 3 theta^2 + {c[0]:.4g} sigma^2: check the moments of "
                    "N(0, 1) your expansion uses (E eps^2, E eps^3, E eps^4)")
    i = int(np.argmax(np.abs(v - want) / np.maximum(np.abs(want), 1e-12)))
    raise Wrong(f"smoothed_gradient_cubic({th[i]}, {s[i]}) gave {v[i]:.6g}; numerical integration gives "
                f"{want[i]:.6g}")


def check_3(ans, seed=0, record=None):
    """The cheap checks first: a wrong answer is told at once."""
    own(ans, ["es_gradient", "smoothed_gradient_cubic", "es_gradient_antithetic"])
    check_exact(ans, "es_gradient", seed, 10)
    check_cubic(ans)
    check_exact(ans, "es_gradient_antithetic", seed, 20, mirrored=True)
    check_sampling(ans, "es_gradient", seed, 10)
    check_sampling(ans, "es_gradient_antithetic", seed, 20, mirrored=True)
