"""Instance weights: novelty, quality, their mixing, and the temperature (Section III-C).

Eq. (14): novelty N = dist(b(pi_z), b(pi_theta*)), with the navigation distance eq. (20)
or the locomotion distance eq. (22);
eqs. (15), (17), (18): w = m * softmax(score / rho), so the weights sum to m and tend to
1 as the temperature rho grows; eq. (16): quality Qu = return.  The temperature follows
the paper's rule (rho += delta_rho each generation) or the authors' schedule (the inverse
temperature 1/rho falls linearly to 0, after which w = 1).
"""
import numpy as np

import names


# ---------------------------------------------------------------- eqs. (14), (16), (20)
def nav_distance(b, b_star):
    """Eq. (20): mean over the H steps of the Euclidean distance between two traces.

    b (..., H, 2) traces, b_star (H, 2) -> (...,) distances."""
    return np.sqrt(((np.asarray(b) - b_star) ** 2).sum(axis=-1)).mean(axis=-1)


def loco_distance(b, b_star):
    """Eq. (22): mean over the H steps of |x-offset difference| (eq. (21) behaviours).

    b (..., H) offsets, b_star (H,) -> (...,) distances."""
    return np.abs(np.asarray(b) - b_star).mean(axis=-1)


def trace_l2_distance(b, b_star):
    """Eq. (14) read literally: ||b - b_star||_2 of the whole concatenated behaviour.

    b (..., *b_star.shape) -> (...,); sqrt(H) times the root-mean-square of (20) or (22)."""
    diff = np.asarray(b) - b_star
    return np.sqrt((diff ** 2).sum(axis=tuple(range(-np.ndim(b_star), 0))))


DISTANCES = ("mean", "l2")


def distance_fn(name, b_star):
    """'mean': eq. (20) for (H, 2) traces, eq. (22) for (H,) offsets; 'l2': eq. (14)."""
    if name == "l2":
        return trace_l2_distance
    if name == "mean":
        return nav_distance if np.ndim(b_star) == 2 else loco_distance
    raise ValueError(f"unknown distance {name!r}")


def novelty(b, b_star, distance=nav_distance):
    """Eq. (14): N(pi_z) = dist(b(pi_z), b(pi_theta*_{t-1})) for each instance, (m,)."""
    return distance(b, b_star)


def quality(f):
    """Eq. (16): Qu(pi_z) = r(pi_z); a non-finite return counts as the worst finite one."""
    f = np.asarray(f, dtype=float)
    ok = np.isfinite(f)
    return np.where(ok, f, f[ok].min() if ok.any() else 0.0)


# ---------------------------------------------------------------- eqs. (15), (17), (18)
def _log_weights(score, rho):
    """(score - max score) / rho, clamped to [-1e300, 0] so that it is always finite."""
    score = np.asarray(score, dtype=float)
    if rho == np.inf:
        return np.zeros(len(score))
    with np.errstate(over="ignore", under="ignore"):
        return np.maximum((score - score.max()) / rho, -1e300)


def softmax_weights(score, rho):
    """w_i = m * exp(score_i / rho) / sum_j exp(score_j / rho), the form of eqs. (15)-(18).

    score (m,) finite numbers, rho > 0 (rho = inf gives w = 1).  Computed with the
    maximum subtracted, so w is finite and sums to m for any finite scores and rho > 0."""
    score = np.asarray(score, dtype=float)
    if rho == np.inf:
        return np.ones(len(score))
    with np.errstate(over="ignore", under="ignore"):
        z = np.exp((score - score.max()) / rho)    # in [0, 1], the best is exactly 1
    return len(z) * z / z.sum()


def novelty_weights(N, rho):
    """Eq. (15): w = m * softmax(N / rho)."""
    return softmax_weights(N, rho)


def quality_weights(Qu, rho):
    """Eq. (17): w = m * softmax(Qu / rho)."""
    return softmax_weights(Qu, rho)


def mixing_weights(N, Qu, rho):
    """Eq. (18), as printed: w = m * softmax(N * Qu / rho).

    With negative returns (all of navigation) this favours *less* novel instances."""
    with np.errstate(over="ignore"):
        score = np.asarray(N, float) * np.asarray(Qu, float)
    big = np.finfo(float).max
    return softmax_weights(np.clip(score, -big, big), rho)


def product_mixing_weights(N, Qu, rho_n, rho_q):
    """The authors' mixing: the product of eqs. (15) and (17), renormalised to sum m,
    i.e. w = m * softmax(N / rho_n + Qu / rho_q).

    Computed in log space, each log-weight shifted by its maximum and kept above -1e300,
    so that two weight vectors which underflow in different places still give finite
    weights summing to m."""
    return softmax_weights(_log_weights(N, rho_n) + _log_weights(Qu, rho_q), 1.0)


# ---------------------------------------------------------------- the temperature
def rho_paper(g, rho0, delta_rho):
    """Algorithm 2's rule: rho_g = rho_0 + g * delta_rho."""
    return rho0 + g * delta_rho


def rho_authors(g, rho0, decay_generations):
    """The authors' schedule: 1/rho falls linearly from 1/rho_0 to 0 over
    `decay_generations` generations, so rho_g = rho_0 / (1 - g / decay) and then inf."""
    left = 1.0 - g / decay_generations if decay_generations > 0 else 0.0
    return rho0 / left if left > 0 else np.inf


def temperature(g, rho0, schedule, decay_generations, delta_rho):
    """rho at generation g under `schedule` ('authors' or 'paper')."""
    if schedule == "authors":
        return rho_authors(g, rho0, decay_generations)
    if schedule == "paper":
        return rho_paper(g, rho0, delta_rho)
    raise ValueError(f"unknown temperature schedule {schedule!r}")


# ---------------------------------------------------------------- IW-IES variants
METRICS = names.METRICS


def temperatures(cfg):
    """(rho_N(g), rho_Qu(g)): the novelty and quality temperatures of a configuration.

    cfg supplies rho_n, rho_q (initial temperatures), schedule, decay_n, decay_q (the
    fractions of cfg.generations over which the authors' 1/rho falls to 0) and
    delta_rho_n, delta_rho_q (the paper's increments)."""
    def rho_n(g):
        return temperature(g, cfg.rho_n, cfg.schedule, cfg.decay_n * cfg.generations, cfg.delta_rho_n)

    def rho_q(g):
        return temperature(g, cfg.rho_q, cfg.schedule, cfg.decay_q * cfg.generations, cfg.delta_rho_q)
    return rho_n, rho_q


def make_weight_fn(metric, b_star, cfg):
    """The weight_fn(g, f, b) of nes.evolve for `metric`, or None for FS / CA (w = 1).

    cfg supplies the temperatures (see `temperatures`), mixing ('product' or 'literal')
    and distance ('mean' or 'l2', see distance_fn)."""
    if metric in ("fs", "ca"):
        return None
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}")
    distance = distance_fn(getattr(cfg, "distance", "mean"), b_star)
    rho_n, rho_q = temperatures(cfg)

    def weight_fn(g, f, b):
        if metric == "n":
            return novelty_weights(novelty(b, b_star, distance), rho_n(g))
        if metric == "qu":
            return quality_weights(quality(f), rho_q(g))
        N, Qu = novelty(b, b_star, distance), quality(f)
        if cfg.mixing == "literal":
            return mixing_weights(N, Qu, rho_q(g))
        return product_mixing_weights(N, Qu, rho_n(g), rho_q(g))
    return weight_fn
