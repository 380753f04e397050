"""Natural evolution strategies with instance weights: the paper's Sections II-A and III.

The policy is a numpy MLP, obs -> 128 -> ReLU -> 128 -> ReLU -> act -> tanh * bound,
stored as one flat parameter vector theta.  Eqs. (7)-(8): the Gaussian-perturbation
gradient estimator; eq. (13): its instance-weighted form; `evolve`: generations of NES,
the loop of Algorithm 1 (the incremental framework), its perturbations rebuilt from
known integer seeds (the banner "seeds"), so only seeds and scalars (plus theta, once
per generation) cross a process boundary; `iwies`: Algorithm 2 (IW-IES), pre-training
and the changes.  The fitness fed to eq. (13) is the rank
utility of the authors' code (see `rank_utility`), not the raw return.

Evaluating a population is any object with the method
evaluate(theta, task, keys, sigma, seed) -> (r_theta, b_theta, f (m,), b (m, ...)):
pool.Evaluator runs it on worker processes; nothing here depends on how.
"""
import warnings

import numpy as np

import weights

HIDDEN = (128, 128)


# ---------------------------------------------------------------- the policy
def layer_shapes(obs_dim, act_dim, hidden=HIDDEN):
    """[(fan_in, fan_out), ...] of the MLP's affine layers."""
    sizes = [obs_dim, *hidden, act_dim]
    return list(zip(sizes[:-1], sizes[1:]))


def num_params(obs_dim, act_dim, hidden=HIDDEN):
    """d = len(theta); 17,154 for navigation (2 -> 128 -> 128 -> 2)."""
    return sum(i * o + o for i, o in layer_shapes(obs_dim, act_dim, hidden))


def init_theta(obs_dim, act_dim, rng, hidden=HIDDEN):
    """A random theta: each weight and bias uniform in +-1/sqrt(fan_in) (PyTorch's default)."""
    parts = []
    for i, o in layer_shapes(obs_dim, act_dim, hidden):
        bound = 1.0 / np.sqrt(i)
        parts.append(rng.uniform(-bound, bound, size=i * o + o))
    return np.concatenate(parts)


def unflatten(theta, obs_dim, act_dim, hidden=HIDDEN):
    """Views [(W (fan_in, fan_out), b (fan_out,)), ...] into the flat theta (no copy)."""
    layers, k = [], 0
    for i, o in layer_shapes(obs_dim, act_dim, hidden):
        W = theta[k:k + i * o].reshape(i, o)
        b = theta[k + i * o:k + i * o + o]
        layers.append((W, b))
        k += i * o + o
    return layers


def mlp(layers, obs, bound):
    """The policy's action for one observation: tanh of the last layer, times `bound`.
    np.dot(x, W) is x @ W (the same BLAS call, the same numbers) with less dispatch."""
    x = obs
    for W, b in layers[:-1]:
        x = np.maximum(np.dot(x, W) + b, 0.0)   # ReLU
    W, b = layers[-1]
    return np.tanh(np.dot(x, W) + b) * bound


def mlp_policy(theta, env):
    """The MLP as a policy for `env`: theta -> act(obs).  A policy builder (module-level, so
    it pickles) as rollout and pool.Evaluator take; the baselines' Hist LSTM is another."""
    layers = unflatten(theta, env.observation_space.shape[0], env.action_space.shape[0])
    bound = env.action_space.high
    return lambda obs: mlp(layers, obs, bound)


# ---------------------------------------------------------------- the estimator, eqs. (7)-(8), (12)-(13)
def rank_utility(f):
    """The fitness shaping of the authors' code: f (m,) returns -> u (m,) utilities.

    u_k = max(0, log2(m/2 + 1) - log2 k) / sum_j max(0, log2(m/2 + 1) - log2 j) + 1/m,
    k = 1 for the best return.  Every u_k > 0 and sum(u) = 2.  Non-finite returns rank
    worst (ties among them broken by index, so the result is deterministic)."""
    f = np.asarray(f, dtype=float)
    m = len(f)
    key = np.where(np.isfinite(f), f, -np.inf)
    order = np.argsort(-key, kind="stable")     # best first
    k = np.arange(1, m + 1)
    raw = np.maximum(0.0, np.log2(m / 2 + 1) - np.log2(k))
    u = np.empty(m)
    u[order] = raw / raw.sum() + 1.0 / m
    return u


def weighted_gradient(eps, f, w, sigma):
    """Eq. (13): grad J ~ 1/(m sigma) sum_i w_i f_i eps_i, the gradient of eq. (12)'s
    weighted objective J(theta) = E[w(z) f(z)], estimated from the m instances.

    With w = 1 it is eq. (8), the sample estimate of eq. (7): the gradient of the Gaussian
    smoothing E_eps[f(theta + sigma eps)] equals E_eps[f(theta + sigma eps) eps] / sigma.
    eps (m, d) perturbations, f (m,) fitness (here: rank utilities), w (m,) weights."""
    m = len(f)
    return (np.asarray(w) * np.asarray(f)) @ eps / (m * sigma)


def gradient_step(theta, grad, lr):
    """theta <- theta + alpha * grad (Algorithms 1-2, plain gradient ascent)."""
    return theta + lr * grad


def antithetic(eps_half):
    """(m/2, d) -> (m, d): rows eps_1, -eps_1, eps_2, -eps_2, ... (mirrored sampling)."""
    return np.stack([eps_half, -eps_half], axis=1).reshape(-1, eps_half.shape[1])


# ---------------------------------------------------------------- seeds: rebuilding eps anywhere
# Not the paper's math: how every process draws the same perturbations and episode
# starts from integer keys, so that only seeds and scalars cross a process boundary.
NOISE_SIZE = 2 ** 23          # float32 numbers: 32 MB, built once per process
_noise = None


def noise_table():
    """The shared noise table of Salimans et al. (2017): NOISE_SIZE draws from N(0, 1),
    the same in every process because it comes from one fixed seed."""
    global _noise
    if _noise is None:
        _noise = np.random.default_rng(2022).standard_normal(NOISE_SIZE, dtype=np.float32)
        _noise.flags.writeable = False
    return _noise


def hash_key(key):
    """A 64-bit mix (splitmix64) of a tuple of non-negative ints."""
    h = 0x9E3779B97F4A7C15
    for k in key:
        h = (h ^ int(k)) * 0xBF58476D1CE4E5B9 & 0xFFFFFFFFFFFFFFFF
        h ^= h >> 31
    return h


def reset_seed(seed_key, g):
    """The env.reset seed of every episode of generation g of a run keyed by seed_key."""
    return hash_key(tuple(seed_key) + (g,)) >> 32


def perturbation(key, d):
    """eps ~ N(0, I_d), rebuilt on any process from its integer seed `key` (Algorithms
    1-2: "reconstruct all perturbations using known random seeds").

    `key` is a tuple of non-negative ints (run seed, stream, change, generation, pair).
    eps is the slice of the shared noise table at an offset hashed from the key (a
    read-only float32 view): the same key gives the same eps on every worker, whatever
    the worker count, and drawing it costs no random numbers."""
    table = noise_table()
    if d > table.size:
        raise ValueError(f"d = {d} exceeds the noise table ({table.size})")
    offset = hash_key(key) % (table.size - d + 1)
    return table[offset:offset + d]


START = ("varied", "fixed")


def start_seeds(seed_key, start="varied"):
    """g -> the env.reset seed of generation g's episodes: reset_seed(seed_key, g) ('varied'),
    or generation 0's for every g ('fixed')."""
    if start not in START:
        raise ValueError(f"unknown episode start {start!r}; choose from {START}")
    return (lambda g: reset_seed(seed_key, 0)) if start == "fixed" else (lambda g: reset_seed(seed_key, g))


def generation_keys(seed_key, g, pop):
    """The m/2 keys of generation g: pair k uses perturbation(seed_key + (g, k))."""
    return [tuple(seed_key) + (g, k) for k in range(pop // 2)]


def generation_eps(keys, d):
    """(m, d): the antithetic population eps_1, -eps_1, eps_2, -eps_2, ... of `keys`."""
    return antithetic(np.array([perturbation(key, d) for key in keys]))


# ---------------------------------------------------------------- the episode
def rollout(env, theta, seed=None, policy=mlp_policy):
    """One episode of the deterministic policy theta: (return, behaviour b(pi_theta)).

    seed: passed to env.reset, so every instance of a generation starts from the same
    state on whichever worker.  policy: the policy builder, called once per episode."""
    act = policy(theta, env)
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        total += reward
        if terminated or truncated:
            return total, env.behaviour()


# ---------------------------------------------------------------- Algorithm 1
def evolve(evaluator, theta, task, generations, lr, sigma, pop, seed_key,
           weight_fn=None, fitness="utility", hook=None, start="varied"):
    """Algorithm 1 (the incremental framework's inner loop): `generations` generations of
    (instance-weighted) NES from theta on `task`.  Each evaluates theta and its m/2
    antithetic pairs, turns the returns into fitness, weights the instances and steps
    along eq. (13) (eq. (8) when w = 1).

    task: the task of every episode, or task(g) -> m/2 + 1 tasks for generation g (theta's,
    then one per pair: NES over a distribution, as the baselines pre-train).
    sigma: a number, or sigma(g) for generation g's (the escape study's remedy; eq. (13)
    divides by the sigma that drew the perturbations).
    weight_fn(g, f (m,), b (m, ...)) -> w (m,), or None for w = 1.
    fitness: 'utility' (rank_utility, the authors' code) or 'return' (raw returns as
    printed; a non-finite one counts as the worst, weights.quality's rule).
    seed_key: a tuple of ints (generation_keys; every episode of generation g starts from
    env.reset(seed=reset_seed(seed_key, g))).
    start: 'varied' (as just said) or 'fixed' (every generation's episodes start from
    generation 0's state: one start per run, as the authors' forked rollouts, whose env
    RNG never advances; a navigation episode starts at one place either way).
    hook(g, info): after each generation's step, for whoever watches (progress lines,
    pictures, the escape study), info = dict(theta (before the step), r_theta, f (m,)
    returns, u (m,) fitness, w, b, eps, sigma, grad (eq. (13))); it may raise to stop.
    Returns theta, the unperturbed theta's return per generation (before its update),
    the final behaviour."""
    if pop % 2 or pop <= 0:
        raise ValueError(f"population must be even and positive, got {pop}")
    episode = start_seeds(seed_key, start)
    returns = []
    for g in range(generations):
        keys = generation_keys(seed_key, g, pop)
        tasks = task(g) if callable(task) else task
        s = sigma(g) if callable(sigma) else sigma
        r_theta, _, f, b = evaluator.evaluate(theta, tasks, keys, s, episode(g))
        if not np.isfinite(f).all():
            warnings.warn(f"generation {g}: {(~np.isfinite(f)).sum()} instance(s) returned a "
                          "non-finite return; ranked worst", RuntimeWarning, stacklevel=2)
        u = rank_utility(f) if fitness == "utility" else weights.quality(f)
        w = np.ones(pop) if weight_fn is None else weight_fn(g, f, b)
        eps = generation_eps(keys, theta.size)
        grad = weighted_gradient(eps, u, w, s)
        theta, before = gradient_step(theta, grad, lr), theta
        returns.append(float(r_theta))
        if hook is not None:
            hook(g, dict(theta=before, r_theta=float(r_theta), f=f, u=u, w=w, b=b, eps=eps,
                         sigma=s, grad=grad))
    final = task(generations)[:1] if callable(task) else task
    _, b_final, _, _ = evaluator.evaluate(theta, final, [], 0.0, episode(generations))
    return theta, returns, b_final


def reporting(progress):
    """The evolve hook that calls progress(g, r_theta) after each generation (None: none)."""
    return None if progress is None else (lambda g, info: progress(g, info["r_theta"]))


# ---------------------------------------------------------------- Algorithm 2
def random_theta(env, seed_key):
    """A fresh theta for `env`'s observation and action sizes, from the seed key's stream."""
    return init_theta(env.observation_space.shape[0], env.action_space.shape[0],
                      np.random.default_rng(list(seed_key)))


def pretrain(evaluator, task, hp, seed, hook=None):
    """Algorithm 2, t = 1: theta*_1 by plain NES (eq. (8)) in M_1 from a random theta.

    hp: pop, sigma, pretrain_generations, pretrain_lr, fitness (e.g. a config.Config);
    hook: evolve's.  Returns theta*_1, b(pi_theta*_1) and the returns per generation."""
    theta = random_theta(evaluator.env, (seed, 3))
    theta, returns, b = evolve(evaluator, theta, task, hp.pretrain_generations, hp.pretrain_lr,
                               hp.sigma, hp.pop, (seed, 0, 0), fitness=hp.fitness, hook=hook)
    return theta, b, returns


NOVELTY_REFS = ("old", "new")


def novelty_reference(evaluator, theta, b_old, task, seed_key, where="old"):
    """The b(pi_theta*_{t-1}) that eq. (14) measures novelty against.  'old' (the paper's):
    theta*'s behaviour in the environment it was learned in, b_old.  'new' (beyond the
    paper, docs/case2.md): theta*'s behaviour in the new environment M_t, one episode
    from generation 0's start: where theta* freezes in front of Case II's square, the
    population's behaviours differ from that trace, not from the old one."""
    if where == "old":
        return b_old
    if where != "new":
        raise ValueError(f"unknown novelty reference {where!r}; choose from {NOVELTY_REFS}")
    return evaluator.evaluate(theta, task, [], 0.0, reset_seed(seed_key, 0))[1]


def iwies(evaluator, tasks, metric, hp, seed, start=None, hook=None,
          make_weight_fn=weights.make_weight_fn):
    """Algorithm 2 (IW-IES): learn in M_1, then adapt to each change M_2, M_3, ... in turn.

    tasks: [task of M_1, ..., task of M_{K+1}]; metric: fs, ca, n, qu or mix; hp: the
    settings (e.g. a config.Config; hp.novelty_ref, default 'old', picks the reference of
    eq. (14), see novelty_reference); seed: the ES seed; start: (theta*_1, b*_1) if
    pre-training is done (experiment.py caches it); hook(k) -> evolve's hook for
    pre-training (k = 0) or change k, or None.  Yields (k, theta*_{k+1}, returns per
    generation, b(pi_theta*_{k+1})) after change k, for the caller to save."""
    theta, b = start if start is not None else pretrain(    # t = 1: theta*_1, b(pi_theta*_1)
        evaluator, tasks[0], hp, seed, hook and hook(0))[:2]
    where = getattr(hp, "novelty_ref", "old") if metric in ("n", "mix") else "old"
    for k in range(1, len(tasks)):                          # the environment changes to M_{k+1}
        if metric == "fs":                                  # FS: learn from scratch instead
            theta = random_theta(evaluator.env, (seed, 2, k))
        b_ref = novelty_reference(evaluator, theta, b, tasks[k], (seed, 1, k), where)
        weight_fn = make_weight_fn(metric, b_ref, hp)       # w from b(pi_theta*_k): eqs. (14)-(18)
        theta, returns, b = evolve(                         # NES with eq. (13), from theta*_k
            evaluator, theta, tasks[k], hp.generations, hp.lr, hp.sigma, hp.pop, (seed, 1, k),
            weight_fn, hp.fitness, hook and hook(k), getattr(hp, "episode_start", "varied"))
        yield k, theta, returns, b                          # theta*_{k+1} and b(pi_theta*_{k+1})
