"""The paper's four baselines (Section IV-A, Tables II, III, VI, VII; docs/paper-notes.md).

Each one pre-trains a universal policy over a *distribution* of environments with the same
NES as IW-IES (nes.evolve, each antithetic pair on its own sampled task), then meets the
new environment with as many generations (and episodes) as IW-IES adapts:

    Robust   the MLP; fine-tuned in the new environment with plain NES (domain randomisation)
    SO-CMA   the MLP over [s, mu], trained with the true feature mu; in the new environment
             theta is frozen and CMA-ES (the `cma` package) searches mu alone
    Hist     an LSTM over the last 5 observations; fine-tuned with plain NES
    ES-MAML  the MLP meta-trained by zero-order MAML (each perturbed instance takes one
             inner NES step on its task before its return counts); fine-tuned with plain NES

`METHODS[name]` gives each method's pieces (its policy, its environment, how it pre-trains
and how it transfers); experiment.py drives them like the IW-IES metrics.
"""
import functools

import gymnasium
import numpy as np

import nes
import weights
from names import BASELINE_NAMES, BASELINES, CASE_DEFAULTS, ROBOTS, TRAIN_VELOCITIES_BEFORE, velocity_range

# ---------------------------------------------------------------- the distributions
# Pre-training tasks (docs/paper-notes.md, the baselines): Case I goals in U(-0.5, 0.5)^2 (the paper's "same
# distribution" setting; the discrepancy study trains on the first quadrant), Case II
# obstacle centres in U(-0.5, 0.5)^2, complex tasks from the environment's own sampler
# (puddles clear of start and goal), goal velocities over the robots' default ranges
# (names.CASE_DEFAULTS' train_velocities: run.py's --train-velocities).
def velocity_box(text):
    """'LO,HI' as the box ((LO,), (HI,)) of a goal velocity drawn from U(LO, HI)."""
    lo, hi = velocity_range(text)
    return (lo,), (hi,)


TRAIN = {"1": ((-0.5, -0.5), (0.5, 0.5)), "2": ((-0.5, -0.5), (0.5, 0.5)), "3": None,
         **{robot: velocity_box(CASE_DEFAULTS[robot]["train_velocities"]) for robot in ROBOTS}}
TRAIN_BEFORE = {robot: velocity_box(text) for robot, text in TRAIN_VELOCITIES_BEFORE.items()}
# The authors' env files give each baseline its own range, toggled by hand (a comment names
# the baseline; the active line is U(0.3, 0.7) for Hopper, U(0.45, 0.55) for HalfCheetah):
# --train-velocities authors takes these.
AUTHORS_TRAIN = {"swimmer": dict.fromkeys(BASELINES, ((0.0,), (0.5,))),
                 "hopper": {**dict.fromkeys(BASELINES, ((0.3,), (0.7,))), "so-cma": ((0.5,), (1.0,))},
                 "halfcheetah": {**dict.fromkeys(BASELINES, ((0.3,), (0.7,))), "hist": ((0.45,), (0.55,)),
                                 "so-cma": ((0.5,), (2.0,))}}
FIRST_QUADRANT, THIRD_QUADRANT = ((0.0, 0.0), (0.5, 0.5)), ((-0.5, -0.5), (0.0, 0.0))

# Where SO-CMA searches the feature mu (docs/paper-notes.md, the baselines).
FEATURE_BOUNDS = {"1": (-0.5, 0.5), "2": (-0.1, 0.1), "3": (-0.5, 0.5),
                  "swimmer": (0.0, 0.5), "hopper": (0.0, 1.0), "halfcheetah": (0.0, 2.0)}


def train_sampler(case, env, discrepancy=False, box=None):
    """rng -> one task of the pre-training distribution of `case` (or uniform over `box`,
    ((lo, ...), (hi, ...)): run.py's --train-velocities)."""
    box = box or (FIRST_QUADRANT if discrepancy else TRAIN[case])
    if box is None:
        return env.sample_task
    lo, hi = map(np.array, box)
    return lambda rng: rng.uniform(lo, hi)


def authors_train(case, method):
    """The box a baseline's universal policy pre-trains over in the authors' env files."""
    return AUTHORS_TRAIN[case][method]


def discrepancy_tasks(rng, changes):
    """Table III's environments: the original goal in the first quadrant (where the
    baselines trained), the new goals in the third."""
    return [rng.uniform(*FIRST_QUADRANT)] + [rng.uniform(*THIRD_QUADRANT) for _ in range(changes)]


def task_stream(sampler, pop, seed_key):
    """task(g) for nes.evolve: m/2 + 1 tasks for generation g (theta's, then one per
    antithetic pair; both members of a pair share theirs), each drawn from `sampler` with
    a seed derived from (seed_key, g, k), so the stream repeats on any worker count."""
    def tasks(g):
        return [sampler(np.random.default_rng([*seed_key, g, k])) for k in range(pop // 2 + 1)]
    return tasks


# ---------------------------------------------------------------- SO-CMA
class WithFeature(gymnasium.Wrapper):
    """SO-CMA's policy input: the observation with the environment feature mu appended.
    mu is the true feature (env.task_feature()) unless `self.mu` holds a candidate."""

    def __init__(self, env):
        super().__init__(env)
        self.mu = None
        n = env.observation_space.shape[0] + len(env.task_feature())
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (n,), np.float64)

    def _with_mu(self, obs):
        return np.concatenate((obs, self.env.task_feature() if self.mu is None else self.mu))

    def reset(self, **kw):
        obs, info = self.env.reset(**kw)
        return self._with_mu(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._with_mu(obs), reward, terminated, truncated, info

    def set_task(self, task):
        self.env.set_task(task)

    def task_feature(self):
        return self.env.task_feature()

    def sample_task(self, rng):
        return self.env.sample_task(rng)

    def behaviour(self):
        return self.env.behaviour()


def with_feature(make_env):
    return WithFeature(make_env())


def _feature_episode(env, shared, mu):
    """One CMA-ES candidate: an episode of the frozen theta with mu in place of the feature."""
    theta, task, seed = shared
    env.set_task(task)
    env.mu = np.asarray(mu, dtype=float)
    try:
        return nes.rollout(env, theta, seed)[0]
    finally:
        env.mu = None


def so_cma_search(evaluator, theta, task, generations, bounds, seed_key, popsize=16,
                  sigma0=0.05, progress=None, start="varied"):
    """SO-CMA's transfer: CMA-ES over mu in `bounds` (lo, hi per coordinate, or one pair
    for all), x0 = 0, one ask/tell per generation, a candidate's fitness the return of one
    episode.  A 1-D mu is searched as 2-D with a coordinate the policy never sees: pycma
    4.6 cannot run a bounded 1-D problem (its `tell` raises), as the authors found too.
    start: nes.evolve's (which episode start each generation's candidates share).
    Returns the mean return of the candidates per generation (the paper's curve) and the
    best mu seen."""
    import cma
    dim = len(evaluator.env.task_feature())
    lo, hi = (np.broadcast_to(np.asarray(b, dtype=float), (dim,)) for b in bounds)
    n = max(dim, 2)
    lo_n, hi_n = np.append(lo, [0.0] * (n - dim)), np.append(hi, [1.0] * (n - dim))
    es = cma.CMAEvolutionStrategy(np.clip(np.zeros(n), lo_n, hi_n), sigma0, {
        "popsize": popsize, "bounds": [list(lo_n), list(hi_n)], "verbose": -9,
        "seed": 1 + nes.hash_key(tuple(seed_key)) % (2 ** 31 - 1)})
    returns, best = [], (-np.inf, None)
    episode = nes.start_seeds(seed_key, start)
    for g in range(generations):
        X = es.ask()
        mus = [np.asarray(x[:dim]) for x in X]
        R = np.array(evaluator.map(_feature_episode, (theta, task, episode(g)), mus))
        Qu = weights.quality(R)                                  # non-finite: the worst return
        es.tell(X, list(-Qu))                                    # pycma minimises
        k = int(np.argmax(Qu))
        if R[k] > best[0]:
            best = (float(R[k]), mus[k])
        returns.append(float(np.mean(R)))
        if progress is not None:
            progress(g, returns[-1])
    return returns, best[1]


# ---------------------------------------------------------------- Hist
WINDOW, EMBED, CELLS = 5, 64, 64


def hist_shapes(obs_dim, act_dim):
    """The LSTM policy's parameters in theta's order: name -> shape."""
    return {"We": (obs_dim, EMBED), "be": (EMBED,), "Wx": (EMBED, 4 * CELLS),
            "Wh": (CELLS, 4 * CELLS), "b": (4 * CELLS,), "Wo": (CELLS, act_dim), "bo": (act_dim,)}


def hist_num_params(obs_dim, act_dim):
    """33,346 for navigation (the MLP has 17,154)."""
    return sum(int(np.prod(s)) for s in hist_shapes(obs_dim, act_dim).values())


def unflatten_hist(theta, obs_dim, act_dim):
    p, k = {}, 0
    for name, shape in hist_shapes(obs_dim, act_dim).items():
        size = int(np.prod(shape))
        p[name] = theta[k:k + size].reshape(shape)
        k += size
    return p


def init_hist(obs_dim, act_dim, rng):
    """Uniform in +-1/sqrt(fan_in) (+-1/sqrt(64) for the LSTM, as PyTorch initialises it)."""
    fan_in = {"We": obs_dim, "be": obs_dim, "Wo": CELLS, "bo": CELLS}
    parts = [rng.uniform(-1, 1, int(np.prod(s))) / np.sqrt(fan_in.get(name, CELLS))
             for name, s in hist_shapes(obs_dim, act_dim).items()]
    return np.concatenate(parts)


def _sigmoid(x):
    return 0.5 * (1.0 + np.tanh(0.5 * x))       # = 1 / (1 + e^-x), without overflow


def lstm_forward(p, window, bound):
    """Hist's action for a window (T, obs_dim) of the last T <= 5 observations, oldest first:

        e_t          = ReLU(x_t W_e + b_e)                      64 units
        [i, f, g, o] = e_t W_x + h_{t-1} W_h + b                4 x 64, h_0 = c_0 = 0
        c_t          = sigmoid(f) * c_{t-1} + sigmoid(i) * tanh(g)
        h_t          = sigmoid(o) * tanh(c_t)
        a            = tanh(ReLU(h_T) W_o + b_o) * bound
    """
    return lstm_run(p, lstm_inputs(p, window), bound)


def lstm_inputs(p, window):
    """The first two lines' input part, e_t W_x + b, for every row of the window at once."""
    return np.maximum(window @ p["We"] + p["be"], 0.0) @ p["Wx"] + p["b"]


def lstm_run(p, Z, bound):
    """The recurrence over the input parts Z (T, 256) from a zero state, and the action."""
    h = c = np.zeros(CELLS)
    for z in Z:
        z = z + h @ p["Wh"]
        s = _sigmoid(z)                              # the i, f and o gates (g's part unused)
        c = s[CELLS:2 * CELLS] * c + s[:CELLS] * np.tanh(z[2 * CELLS:3 * CELLS])
        h = s[3 * CELLS:] * np.tanh(c)
    return np.tanh(np.maximum(h, 0.0) @ p["Wo"] + p["bo"]) * bound


def hist_policy(theta, env):
    """A policy builder for nes.rollout.  The window is re-encoded from a zero state at
    every step (no memory beyond 5 steps); it keeps each observation's input part, which
    does not change while the observation stays in the window."""
    p = unflatten_hist(theta, env.observation_space.shape[0], env.action_space.shape[0])
    bound, window = env.action_space.high, []

    def act(obs):
        window.append(lstm_inputs(p, np.asarray(obs, dtype=float)))
        del window[:-WINDOW]
        return lstm_run(p, window, bound)
    return act


# ---------------------------------------------------------------- ES-MAML
def inner_step(env, theta, task, sigma, pop, lr, seed_key, policy=nes.mlp_policy):
    """One plain NES step (eq. (8), rank utility) of theta on `task`, in this process: the
    inner loop of ES-MAML.  It uses the perturbations and reset seed of generation 0 of
    nes.evolve(..., seed_key), so it equals one generation of that."""
    eps = nes.generation_eps(nes.generation_keys(seed_key, 0, pop), theta.size)
    seed = nes.reset_seed(seed_key, 0)
    env.set_task(task)
    f = [nes.rollout(env, theta + sigma * e, seed, policy)[0] for e in eps]
    grad = nes.weighted_gradient(eps, nes.rank_utility(f), np.ones(pop), sigma)
    return nes.gradient_step(theta, grad, lr)


def _maml_instance(env, shared, item):
    """One outer instance: theta + sign sigma eps takes its inner step on its task, then one
    episode of the adapted vector is its return.  key None: theta itself, no inner step."""
    theta, sigma, lr, pop, seed = shared
    key, sign, task, inner_key = item
    if key is None:
        env.set_task(task)
        return nes.rollout(env, theta, seed)[0]
    phi = theta + sign * sigma * nes.perturbation(key, theta.size)
    adapted = inner_step(env, phi, task, sigma, pop, lr, inner_key)
    env.set_task(task)
    return nes.rollout(env, adapted, seed)[0]


def meta_train(evaluator, theta, tasks, generations, lr, sigma, pop, seed_key, progress=None):
    """Zero-order MAML (ES-MAML without Hessians): per generation m/2 antithetic pairs, each
    pair on its own task from tasks(g); each of the m perturbed vectors adapts by
    inner_step (m fresh inner perturbations, the same lr), and the outer NES step ranks the
    adapted vectors' returns.  m (m + 1) + 1 episodes per generation.  Returns theta and
    the return of the unadapted theta per generation (on its own sampled task)."""
    returns = []
    for g in range(generations):
        keys = nes.generation_keys(seed_key, g, pop)
        task_g = tasks(g)
        items = [(None, 0, task_g[0], None)] + [
            (key, sign, task_g[k + 1], tuple(seed_key) + (g, k, s))
            for k, key in enumerate(keys) for s, sign in enumerate((1.0, -1.0))]
        R = evaluator.map(_maml_instance, (theta, sigma, lr, pop, nes.reset_seed(seed_key, g)), items)
        f = np.array(R[1:], dtype=float)
        eps = nes.generation_eps(keys, theta.size)
        theta = nes.gradient_step(theta, nes.weighted_gradient(eps, nes.rank_utility(f), np.ones(pop), sigma), lr)
        returns.append(float(R[0]))
        if progress is not None:
            progress(g, returns[-1])
    return theta, returns


# ---------------------------------------------------------------- the four methods
class Robust:
    """Domain randomisation: the MLP pre-trained over the distribution, then fine-tuned.

    cfg: config.Config (case, pop, sigma, generations, lr, pretrain_lr).  Pre-training runs
    cfg.generations generations at cfg.pretrain_lr, as the authors' scripts (as many as
    the fine-tuning); transfer runs cfg.generations at cfg.lr."""
    name = "robust"
    label = BASELINE_NAMES[name]
    policy = staticmethod(nes.mlp_policy)

    def env_factory(self, make_env):
        return make_env

    def init_theta(self, env, rng):
        return nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0], rng)

    def pretrain(self, evaluator, theta, tasks, cfg, seed_key, progress=None):
        theta, returns, _ = nes.evolve(evaluator, theta, tasks, cfg.generations, cfg.pretrain_lr,
                                       cfg.sigma, cfg.pop, seed_key, hook=nes.reporting(progress))
        return theta, returns

    def transfer(self, evaluator, theta, task, cfg, seed_key, progress=None):
        """Fine-tune in the new environment: the unperturbed theta's return per generation."""
        return nes.evolve(evaluator, theta, task, cfg.generations, cfg.lr, cfg.sigma, cfg.pop,
                          seed_key, hook=nes.reporting(progress), start=getattr(cfg, "episode_start", "varied"))[1]


class Hist(Robust):
    """The LSTM over the last 5 observations, pre-trained over the distribution, fine-tuned."""
    name = "hist"
    label = BASELINE_NAMES[name]
    policy = staticmethod(hist_policy)

    def init_theta(self, env, rng):
        return init_hist(env.observation_space.shape[0], env.action_space.shape[0], rng)


class SOCMA(Robust):
    """Strategy optimisation: the MLP over [s, mu]; CMA-ES searches mu in the new environment."""
    name = "so-cma"
    label = BASELINE_NAMES[name]

    def env_factory(self, make_env):
        return functools.partial(with_feature, make_env)

    def transfer(self, evaluator, theta, task, cfg, seed_key, progress=None):
        return so_cma_search(evaluator, theta, task, cfg.generations, FEATURE_BOUNDS[cfg.case],
                             seed_key, popsize=cfg.pop, progress=progress, start=getattr(cfg, "episode_start", "varied"))[0]


class ESMAML(Robust):
    """Zero-order MAML meta-training, then fine-tuning with plain NES."""
    name = "es-maml"
    label = BASELINE_NAMES[name]

    def pretrain(self, evaluator, theta, tasks, cfg, seed_key, progress=None):
        return meta_train(evaluator, theta, tasks, cfg.generations, cfg.pretrain_lr, cfg.sigma,
                          cfg.pop, seed_key, progress)


METHODS = {m.name: m for m in (Robust(), SOCMA(), Hist(), ESMAML())}
assert tuple(METHODS) == BASELINES
