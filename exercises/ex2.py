"""Exercise 2: the temperature and the effective sample size.  Check: python -m exercises.check 2"""
import numpy as np

import weights


def ess(w):
    """The effective sample size of weights w (m,): a float."""
    raise NotImplementedError


def rho_for_ess(N, target):
    """The temperature rho > 0 at which weights.novelty_weights(N, rho) has ESS `target`
    (1 < target < m; N (m,) novelties, not all equal)."""
    raise NotImplementedError
