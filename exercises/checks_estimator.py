"""The checker of exercise 3, the ES gradient estimators (es_gradient,
smoothed_gradient_cubic, es_gradient_antithetic): check_3, and check_estimator, the
checks both estimators share.  CHECKS in exercises/checks.py collects it with the others."""
import numpy as np

from exercises.checks_common import Wrong, close, expect, fmt, streams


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
