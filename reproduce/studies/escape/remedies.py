"""Beyond the paper: remedies for Case II's first-step trap, and one adaptation with them.

Where theta* freezes after its first step (docs/case2.md), every instance of the
population stops at the same point and the paper's novelty (eq. (14) against
b(pi_theta*) in the old environment) has nothing to weight.  Each remedy is an option
of escape.py (`--remedy`); none changes run.py's defaults, and newref is also run.py's
`--novelty-ref new` (nes.novelty_reference, the same code):

  none    the paper's novelty;
  newref  novelty against theta*'s behaviour in the *new* environment (where it freezes);
  knn     NS-ES novelty: mean distance to the k = 10 nearest of an archive holding b* and
          the unperturbed theta's behaviour of every past generation (knn_novelty);
  sigma   the paper's novelty, and while the population's behaviours coincide (the spread
          of some behaviour feature, feature_spread, < COLLAPSED) sigma doubles each
          generation (up to 16 sigma), halving back towards sigma once they differ;
  sigma+newref  both.

`adapt` runs one adaptation as change 1 of nes.iwies does (remedy 'none' gives its
returns bit for bit) and records what the escape study reads: the population's spread,
sigma, the first move's spread and the policy's pre-activation at the start.
"""
import numpy as np

import nes
import weights
from envs_nav import escape_level
from reproduce.reading.stats import first_above


# ---------------------------------------------------------------- the population's spread
def behaviour_spread(b, distance=weights.nav_distance):
    """How far apart the population's behaviours are: the mean over the m instances of
    the distance (eq. (20) by default) from each behaviour to the population's mean
    behaviour.  b (m, H, 2) -> a number >= 0; 0 when every instance did the same thing,
    in which case no weighting of the instances by their behaviour can tell them apart."""
    b = np.asarray(b, dtype=float)
    return float(np.mean(distance(b, b.mean(axis=0))))


def feature_spread(b):
    """The population's spread per behaviour feature: for each feature (x and y of a
    navigation trace; the offset of a locomotion one) the standard deviation over the m
    instances, averaged over the H steps.  b (m, H, F) -> (F,); b (m, H) -> (1,).
    A feature whose spread is ~0 is one in which every instance did the same thing (in
    Case II's first-step trap: y, every instance stopped at the same height)."""
    sd = np.asarray(b, dtype=float).std(axis=0)          # (H, F) or (H,)
    return sd.reshape(sd.shape[0], -1).mean(axis=0)


def knn_novelty(b, archive, k=10, distance=weights.nav_distance):
    """Novelty as in NS-ES (Conti et al. 2018): the mean distance from each behaviour to
    its k nearest neighbours in an archive of past behaviours (eq. (14)'s distance, here
    eq. (20), to many references instead of the single b(pi_theta*)).

    b (m, H, 2), archive (A, H, 2) with A >= 1 -> (m,); k is capped at A."""
    archive = np.asarray(archive, dtype=float)
    d = np.stack([distance(archive, bi) for bi in np.asarray(b, dtype=float)])   # (m, A)
    k = min(k, archive.shape[0])
    return np.sort(d, axis=1)[:, :k].mean(axis=1)


# ---------------------------------------------------------------- the remedies
COLLAPSED = 1e-3          # feature spread (feature_spread) below which behaviours "coincide" in that feature
REMEDIES = ("none", "newref", "knn", "sigma", "sigma+newref")


class DiversityRestorer:
    """Raise sigma while the population's behaviours coincide, then return to sigma.

    observe(b) after each generation: when the smallest feature_spread(b) is below
    threshold (the instances coincide in some feature of their behaviour) the level k
    rises by one (at most k_max), else falls by one (at least 0); sigma(g) = sigma0 * 2^k.
    In Case II's trap only y coincides (every instance stops at y = -0.4; x still differs
    by 2-3 cm), so a detector on whole traces (behaviour_spread) would not fire;
    tanh's input for y is about 4.4 there, and only sigma >= 0.4 moves the first step's y.  A per-generation sigma for nes.evolve (sigma=restorer.sigma): eq. (13) divides
    by the sigma that drew the perturbations, so each step stays an unbiased estimate of
    the gradient of the (wider) Gaussian smoothing."""

    def __init__(self, sigma0, threshold=COLLAPSED, k_max=4):
        self.sigma0, self.threshold, self.k_max, self.k = sigma0, threshold, k_max, 0

    def observe(self, b):
        collapsed = feature_spread(b).min() < self.threshold
        self.k = min(self.k + 1, self.k_max) if collapsed else max(self.k - 1, 0)

    def sigma(self, g):
        return self.sigma0 * 2.0 ** self.k


class RecordingEvaluator:
    """A pool.Evaluator that remembers the behaviour of the unperturbed theta of the last
    evaluate() (the archive of the knn remedy holds these)."""

    def __init__(self, evaluator):
        self.inner, self.last_b_theta = evaluator, None

    def evaluate(self, theta, task, keys, sigma, seed=None):
        r, b_theta, f, b = self.inner.evaluate(theta, task, keys, sigma, seed)
        self.last_b_theta = b_theta
        return r, b_theta, f, b


def start_preactivation(theta, obs):
    """The last layer's input to tanh (the policy's action before tanh and the bound) at
    observation `obs`: |value| >~ 3 means tanh is saturated there, and a perturbation of
    sigma hardly moves the action."""
    layers = nes.unflatten(theta, 2, 2)
    x = np.asarray(obs, dtype=float)
    for W, b in layers[:-1]:
        x = np.maximum(x @ W + b, 0.0)
    W, b = layers[-1]
    return (x @ W + b).tolist()


def remedy_weight_fn(metric, b_star, schedule, remedy, b_new=None, evaluator=None, k=10):
    """The weight_fn(g, f, b) of `metric` ('n' or 'mix'; 'ca', 'fs': None) with the
    remedy's novelty.  'none' and 'sigma': weights.make_weight_fn unchanged; 'newref'
    (and 'sigma+newref'): novelty against b_new, theta*'s behaviour in the new
    environment; 'knn': novelty = knn_novelty against an archive that starts
    as [b_star] and gains the unperturbed theta's behaviour each generation (read from
    a RecordingEvaluator), then weighted by eq. (15) or the authors' mixing."""
    if remedy in ("none", "sigma"):
        return weights.make_weight_fn(metric, b_star, schedule)
    if remedy in ("newref", "sigma+newref"):
        return weights.make_weight_fn(metric, b_new, schedule)
    if remedy != "knn":
        raise ValueError(f"unknown remedy {remedy!r}")
    if metric in ("fs", "ca"):
        return None
    archive = [np.asarray(b_star, dtype=float)]
    rho_n, rho_q = weights.temperatures(schedule)

    def weight_fn(g, f, b):
        if evaluator.last_b_theta is not None and g > 0:
            archive.append(evaluator.last_b_theta)
        N = knn_novelty(b, np.array(archive), k)
        if metric == "n":
            return weights.novelty_weights(N, rho_n(g))
        return weights.product_mixing_weights(N, weights.quality(f), rho_n(g), rho_q(g))
    return weight_fn


# ---------------------------------------------------------------- one adaptation
class _Escaped(Exception):
    pass


def adapt(cfg, evaluator, metric, theta_star, b_star, task, seed_key, remedy="none",
          stop_on_escape=False, level=None):
    """Adapt theta* to `task` with `metric` and `remedy`, as change 1 of nes.iwies does
    (same keys, same schedule from cfg; remedy 'none' gives its returns bit for bit).
    level: the escape level (default: Case II's for cfg.horizon, envs_nav.escape_level;
    other cases have none, and their escape_generation is None).

    Returns a dict: returns (per generation), escape_generation, stopped_early, spread
    (behaviour_spread per generation), sigma (per generation), first_move_sd
    (standard deviation over the population of the first move's x and y), start_preact
    (start_preactivation of theta at the start, per generation; navigation only)."""
    if level is None and cfg.case == "2":
        level = escape_level(cfg.horizon)
    if stop_on_escape and level is None:
        raise ValueError(f"stop_on_escape needs an escape level: case {cfg.case} has none")
    if metric == "fs":
        env = evaluator.env
        theta_star = nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0],
                                    np.random.default_rng([seed_key[0], 2, seed_key[2]]))
    b_new = (nes.novelty_reference(evaluator, theta_star, b_star, task, seed_key, "new")
             if "newref" in remedy else None)           # run.py --novelty-ref new: the same code
    rec = RecordingEvaluator(evaluator)
    weight_fn = remedy_weight_fn(metric, b_star, cfg, remedy, b_new, rec)
    restorer = DiversityRestorer(cfg.sigma) if "sigma" in remedy.split("+") else None
    out = dict(returns=[], spread=[], feature_spread=[], sigma=[], first_move_sd=[], start_preact=[])
    start = evaluator.env.reset(seed=0)[0]

    def weighted(g, f, b):
        out["spread"].append(behaviour_spread(b))
        out["feature_spread"].append(feature_spread(b).tolist())
        out["sigma"].append(cfg.sigma if restorer is None else restorer.sigma(g))
        out["first_move_sd"].append(np.std(b[:, 1] - b[:, 0], axis=0).tolist())
        w = np.ones(len(f)) if weight_fn is None else weight_fn(g, f, b)
        if restorer is not None:
            restorer.observe(b)
        return w

    def hook(g, info):
        out["start_preact"].append(start_preactivation(info["theta"], start))
        out["returns"].append(info["r_theta"])
        if stop_on_escape and info["r_theta"] > level:
            raise _Escaped

    try:
        nes.evolve(rec, theta_star, task, cfg.generations, cfg.lr,
                   cfg.sigma if restorer is None else restorer.sigma, cfg.pop, seed_key,
                   weight_fn=weighted, fitness=cfg.fitness, hook=hook)
        out["stopped_early"] = False
    except _Escaped:
        out["stopped_early"] = True
    out["escape_generation"] = None if level is None else first_above(out["returns"], level)
    return out
