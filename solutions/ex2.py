"""Exercise 2, reference answer: the temperature and the effective sample size."""
import numpy as np

import weights


def ess(w):
    """The effective sample size of weights w (m,): (sum w)^2 / sum w^2, a float."""
    w = np.asarray(w, dtype=float)
    return float(w.sum() ** 2 / np.sum(w * w))


def rho_for_ess(N, target):
    """The temperature rho > 0 at which weights.novelty_weights(N, rho) has ESS `target`
    (1 < target < m; N (m,) novelties, not all equal).

    The ESS grows with rho, from (about) 1 when one instance takes all the weight to m
    when every weight is 1, so bisect on log(rho): first widen [lo, hi] until it brackets
    the target, then halve it."""
    def ess_at(log_rho):
        return ess(weights.novelty_weights(N, np.exp(log_rho)))

    lo = hi = np.log(float(np.ptp(N)))       # rho of the order of the novelties' range
    for _ in range(200):                     # steps of a factor e, at most e^200 either way
        if ess_at(lo) <= target:
            break
        lo -= 1.0
    for _ in range(200):
        if ess_at(hi) >= target:
            break
        hi += 1.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if ess_at(mid) < target:
            lo = mid
        else:
            hi = mid
    return float(np.exp(0.5 * (lo + hi)))
