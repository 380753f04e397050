"""Natural evolution strategies with instance weights (paper Sections II-A and III).

Eqs. (7)-(8): the Gaussian-perturbation gradient estimator; eq. (13): its weighted form;
Algorithm 1: perturbations rebuilt from integer seeds, so only seeds and scalars (plus
theta, broadcast once per generation, as the paper's Remark on scalability says) cross a
process boundary; Algorithm 2: one ES generation, run by `evolve`.

The policy is a numpy MLP, obs -> 128 -> ReLU -> 128 -> ReLU -> act -> tanh * bound,
stored as one flat parameter vector theta.  The fitness fed to eq. (13) is the rank
utility of the authors' code (see `rank_utility`), not the raw return.

Speed: `rollout` is the readable episode; `rollouts` runs a worker's share of the
population in lockstep (one batched forward pass per layer per step) and gives the same
numbers bit for bit.  `Evaluator` runs the shares on a multiprocessing Pool or, with
pool="ray", on Ray's drop-in Pool (a local Ray, or the cluster named by RAY_ADDRESS).
"""
import multiprocessing
import os
import signal
import sys
import time
import warnings

import numpy as np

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
    """The MLP as a policy for `env`: theta -> act(obs).  A policy builder like this one
    (a module-level function, so it pickles) is what rollout and Evaluator take; the
    baselines' Hist LSTM is another."""
    layers = unflatten(theta, env.observation_space.shape[0], env.action_space.shape[0])
    bound = env.action_space.high
    return lambda obs: mlp(layers, obs, bound)


def rollout(env, theta, seed=None, policy=mlp_policy):
    """One episode of the deterministic policy theta: (return, behaviour b(pi_theta)).

    seed: passed to env.reset, so an environment with a random initial state starts
    every instance of a generation from the same state on whichever worker.
    policy: the policy builder (default: the MLP), called once per episode."""
    act = policy(theta, env)
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        total += reward
        if terminated or truncated:
            return total, env.behaviour()


def stacked_layers(thetas, obs_dim, act_dim, hidden=HIDDEN):
    """unflatten for K thetas (K, d) at once: [(W (K, fan_in, fan_out), b (K, 1, fan_out))], views."""
    K, layers, k = len(thetas), [], 0
    for i, o in layer_shapes(obs_dim, act_dim, hidden):
        layers.append((thetas[:, k:k + i * o].reshape(K, i, o),
                       thetas[:, k + i * o:k + i * o + o].reshape(K, 1, o)))
        k += i * o + o
    return layers


def rollouts(envs, thetas, seed):
    """The MLP's episodes of thetas (K, d) in lockstep, thetas[k] on envs[k]: the same
    [(return, behaviour)] as [rollout(env, theta, seed) for ...], bit for bit, faster.

    Each step is one batched forward pass per layer, into preallocated buffers, over the
    episodes still running (restacked when one ends) instead of K separate passes.  Exact:
    np.matmul over the stack (k, 1, fan_in) @ (k, fan_in, fan_out) calls the same BLAS
    routine (gemv) on the same numbers per instance as mlp's obs @ W, and the bias, ReLU,
    tanh and bound are elementwise."""
    obs_dim, act_dim = envs[0].observation_space.shape[0], envs[0].action_space.shape[0]
    bound = envs[0].action_space.high
    obs = [env.reset(seed=seed)[0] for env in envs]
    totals, running, batch = [0.0] * len(envs), list(range(len(envs))), None
    while running:
        if running != batch:                    # the first step, or an episode ended
            batch = running
            layers = stacked_layers(thetas[batch], obs_dim, act_dim)    # (k, ...) stacks
            x = np.array([obs[k] for k in batch], dtype=float)[:, None]  # (k, 1, obs_dim)
            hs = [np.empty((len(batch), 1, o)) for _, o in layer_shapes(obs_dim, act_dim)]
        h = x
        for (W, b), out in zip(layers[:-1], hs):                        # as mlp, k at once
            h = np.maximum(np.add(np.matmul(h, W, out=out), b, out=out), 0.0, out=out)
        (W, b), a = layers[-1], hs[-1]
        np.tanh(np.add(np.matmul(h, W, out=a), b, out=a), out=a)
        a *= bound                                                      # (k, 1, act_dim)
        running = []
        for j, k in enumerate(batch):
            obs[k], reward, terminated, truncated, _ = envs[k].step(a[j, 0])
            totals[k] += reward
            if not (terminated or truncated):
                x[j, 0] = obs[k]
                running.append(k)
    return [(total, env.behaviour()) for total, env in zip(totals, envs)]


# ---------------------------------------------------------------- the estimator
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
    """Algorithm 1: eps ~ N(0, I_d), rebuilt on any process from its integer seed `key`.

    `key` is a tuple of non-negative ints (run seed, stream, change, generation, pair).
    eps is the slice of the shared noise table at an offset hashed from the key (a
    read-only float32 view): the same key gives the same eps on every worker, whatever
    the worker count, and drawing it costs no random numbers."""
    table = noise_table()
    if d > table.size:
        raise ValueError(f"d = {d} exceeds the noise table ({table.size})")
    offset = hash_key(key) % (table.size - d + 1)
    return table[offset:offset + d]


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
    """Eq. (13): grad J ~ 1/(m sigma) sum_i w_i f_i eps_i.  Eq. (8) is the case w = 1.

    eps (m, d) perturbations, f (m,) fitness (here: rank utilities), w (m,) weights."""
    m = len(f)
    return (np.asarray(w) * np.asarray(f)) @ eps / (m * sigma)


def gradient_step(theta, grad, lr):
    """theta <- theta + alpha * grad (Algorithms 1-2, plain gradient ascent)."""
    return theta + lr * grad


def antithetic(eps_half):
    """(m/2, d) -> (m, d): rows eps_1, -eps_1, eps_2, -eps_2, ... (mirrored sampling)."""
    return np.stack([eps_half, -eps_half], axis=1).reshape(-1, eps_half.shape[1])


# ---------------------------------------------------------------- the workers
_make_env, _envs = None, []     # a worker's environment builder and the environments it built


def _init_worker(make_env):
    global _make_env, _envs
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C is the parent's to handle
    except ValueError:                                  # not the main thread (a Ray actor's)
        pass
    noise_table()                                       # built here, not in the first generation
    _make_env, _envs = make_env, [make_env()]


def _grow(envs, make_env, n):
    """The first n of a process's environments, built from make_env when first needed and
    reused in every later generation."""
    while len(envs) < n:
        envs.append(make_env())
    return envs[:n]


def episodes(env, shared, job):
    """One job of `Evaluator.evaluate`: job = (key or None, task); None evaluates theta
    itself, a key the pair theta +- sigma eps.  Every episode starts from
    env.reset(seed=seed).  Returns ([returns], [behaviours]) -- scalars and traces, never eps."""
    theta, sigma, seed, policy = shared
    key, task = job
    env.set_task(task)
    if key is None:
        r, b = rollout(env, theta, seed, policy)
        return [r], [b]
    eps = perturbation(key, theta.size)
    r1, b1 = rollout(env, theta + sigma * eps, seed, policy)
    r2, b2 = rollout(env, theta - sigma * eps, seed, policy)
    return [r1, r2], [b1, b2]


def episodes_lockstep(envs, shared, jobs):
    """[episodes(env, shared, job) for job in jobs], every episode on its own environment
    of `envs` (one per episode), all in lockstep (`rollouts`): the same numbers."""
    theta, sigma, seed, _ = shared
    thetas, tasks, ends = [], [], []
    for key, task in jobs:
        if key is None:
            members = [theta]
        else:
            eps = perturbation(key, theta.size)
            members = [theta + sigma * eps, theta - sigma * eps]    # as episodes computes them
        thetas += members
        tasks += [task] * len(members)
        ends.append(len(thetas))
    for env, task in zip(envs, tasks):
        env.set_task(task)
    results = rollouts(envs, np.array(thetas), seed)                # thetas (K, d)
    return [([r for r, _ in results[i:j]], [b for _, b in results[i:j]])
            for i, j in zip([0, *ends], ends)]


def _run(fn, shared, items, envs, make_env, lockstep):
    """[fn(env, shared, item) for item in items] in this process; the lockstep path when it
    applies: evaluate's episodes of the default MLP from a given reset seed."""
    if lockstep and fn is episodes and shared[3] is mlp_policy and shared[2] is not None:
        n = sum(1 if key is None else 2 for key, _ in items)
        return episodes_lockstep(_grow(envs, make_env, n), shared, items)
    return [fn(envs[0], shared, item) for item in items]


def _run_chunk(args):
    """A pool worker's share: (seconds it took, its results)."""
    fn, shared, items, lockstep = args
    start = time.perf_counter()
    out = _run(fn, shared, items, _envs, _make_env, lockstep)
    return time.perf_counter() - start, out


def ray_pool(processes, initializer=None, initargs=()):
    """Ray's drop-in multiprocessing Pool (ray.util.multiprocessing.Pool) of `processes`
    actors, each running initializer(*initargs) (the Evaluator's: _init_worker) and then
    the same functions as a multiprocessing worker.  Ray is started here if it is not running: on the cluster named by RAY_ADDRESS
    (this directory shipped as the workers' working_dir), else a local Ray on this machine."""
    import ray                              # optional: requirements-ray.txt
    from ray.util.multiprocessing import Pool
    if not ray.is_initialized():
        here = os.path.dirname(os.path.abspath(__file__))
        if os.environ.get("RAY_ADDRESS"):
            ray.init(runtime_env={"working_dir": here, "excludes": [".git", "results", "runs"]},
                     log_to_driver=False)
        else:
            path = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p)
            ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {"PYTHONPATH": path}})    # the actors import nes
    return Pool(processes, initializer=initializer, initargs=initargs)


class Evaluator:
    """Evaluates theta and its antithetic population, in-process or on a persistent Pool.

    make_env: a picklable callable returning an environment (the workers build their own).
    workers: 1 runs in this process; N > 1 starts one Pool of N - 1 processes for the
    whole run, and this process is the N-th worker: it evaluates the first share of the
    population while the pool evaluates the others, so the pool's round trip overlaps
    with useful work.  start_method: None (the platform default), 'fork', 'spawn' or
    'forkserver'.  pool: 'mp' (multiprocessing) or 'ray' (Ray's Pool, see ray_pool; the
    same worker functions, the same results).  lockstep: evaluate each share with
    `rollouts` where it applies (the default MLP; other policies take the readable path);
    False always takes the readable path.  Use as a context manager so the pool never
    outlives the run.
    busy_seconds: per map (or evaluate) call, the seconds its slowest worker spent evaluating
    (rollouts and their perturbations), for benchmark.py."""

    def __init__(self, make_env, workers=1, start_method=None, policy=mlp_policy,
                 pool="mp", lockstep=True):
        if pool not in ("mp", "ray"):
            raise ValueError(f"pool must be 'mp' or 'ray', got {pool!r}")
        self.workers = workers
        self.policy = policy
        self.lockstep = lockstep
        self.make_env = make_env
        self.env = make_env()
        self.envs = [self.env]              # this process's environments (lockstep: one per episode)
        self.pool = None
        self.busy_seconds = []
        self._switch = sys.getswitchinterval()
        if workers > 1:
            noise_table()        # built before the workers start, so 'fork' shares it
            # The pool's handler threads need the GIL to send tasks and take results while
            # this process computes its share; a 1 ms switch interval (default 5 ms) lets
            # them in promptly, which halves the pool's overhead per generation here.
            sys.setswitchinterval(1e-3)
            if pool == "ray":
                self.pool = ray_pool(workers - 1, _init_worker, (make_env,))
            else:
                ctx = multiprocessing.get_context(start_method)
                self.pool = ctx.Pool(workers - 1, initializer=_init_worker, initargs=(make_env,))

    def map(self, fn, shared, items):
        """[fn(env, shared, item) for item in items], item i on worker i mod N (worker 0 is
        this process); results in item order.  fn: a module-level function (it pickles by
        name); shared: sent once per worker, not once per item."""
        n = min(self.workers, len(items)) if self.pool else 1
        chunks = [(fn, shared, items[c::n], self.lockstep) for c in range(n)]
        pending = self.pool.map_async(_run_chunk, chunks[1:], chunksize=1) if n > 1 else None
        start = time.perf_counter()
        mine = _run(fn, shared, chunks[0][2], self.envs, self.make_env, self.lockstep)
        parts = [(time.perf_counter() - start, mine)] + (pending.get() if pending else [])
        self.busy_seconds.append(max(seconds for seconds, _ in parts))
        out = [None] * len(items)
        for c, (_, part) in enumerate(parts):
            out[c::n] = part
        return out

    def evaluate(self, theta, task, keys, sigma, seed=None):
        """theta (d,), keys: m/2 seed keys -> (r_theta, b_theta, f (m,), b (m, ...)).

        Row 2k of f is theta + sigma eps_k, row 2k+1 is theta - sigma eps_k; seed is the
        env.reset seed of every episode.  task: one task for every episode, or a list of
        m/2 + 1 tasks (theta's, then one per pair: pre-training over a distribution)."""
        tasks = task if isinstance(task, list) else [task] * (len(keys) + 1)
        if len(tasks) != len(keys) + 1:
            raise ValueError(f"{len(tasks)} tasks for {len(keys)} pairs and theta")
        results = self.map(episodes, (theta, sigma, seed, self.policy), list(zip([None, *keys], tasks)))
        ([r_theta], [b_theta]), pairs = results[0], results[1:]
        f = np.array([r for rs, _ in pairs for r in rs], dtype=float)
        b = np.array([x for _, bs in pairs for x in bs])
        return r_theta, b_theta, f, b

    def close(self):
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
            self.pool = None
            sys.setswitchinterval(self._switch)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ---------------------------------------------------------------- Algorithm 2
def evolve(evaluator, theta, task, generations, lr, sigma, pop, seed_key,
           weight_fn=None, progress=None, fitness="utility", monitor=None, sigma_fn=None):
    """Run `generations` generations of (instance-weighted) NES from theta on `task`.

    task: the task of every episode, or a callable task(g) -> a list of m/2 + 1 tasks for
    generation g (theta's, then one per antithetic pair): NES over a distribution of
    environments, as the baselines pre-train (the final evaluation uses task(generations)[0]).
    weight_fn(g, f (m,), b (m, ...)) -> w (m,), or None for w = 1 (plain NES, eq. (8)).
    seed_key: a tuple of ints; generation g, pair k uses perturbation(seed_key + (g, k)),
    and every episode of generation g starts from env.reset(seed=hash(seed_key + (g,))).
    progress(g, r_theta) is called after each generation.
    monitor(g, info), if given, is called before each update with info = dict(theta (the
    theta before the update), r_theta, f (m,) returns, u (m,) fitness fed to eq. (13),
    w (m,) weights, b (m, ...) behaviours, grad (eq. (13) with w), grad_plain (eq. (8),
    w = 1)), for telemetry and pictures; it costs one more (m, d) product.
    fitness: 'utility' (rank_utility of the returns, the authors' code) or 'return' (the
    raw returns, eqs. (8) and (13) as printed; a non-finite return counts as the worst).
    sigma_fn(g) -> the sigma of generation g (perturbations and eq. (13) alike), or None
    for the constant `sigma` (escape.py's diversity remedy raises it while behaviours coincide).
    Returns theta, the per-generation return of the unperturbed theta (before its update),
    and the behaviour of the final theta."""
    if pop % 2 or pop <= 0:
        raise ValueError(f"population must be even and positive, got {pop}")
    returns = []
    for g in range(generations):
        keys = [tuple(seed_key) + (g, k) for k in range(pop // 2)]
        tasks = task(g) if callable(task) else task
        sigma_g = sigma if sigma_fn is None else sigma_fn(g)
        r_theta, _, f, b = evaluator.evaluate(theta, tasks, keys, sigma_g, reset_seed(seed_key, g))
        bad = ~np.isfinite(f)
        if bad.any():
            warnings.warn(f"generation {g}: {bad.sum()} instance(s) returned a non-finite "
                          "return; ranked worst", RuntimeWarning, stacklevel=2)
        if fitness == "utility":
            u = rank_utility(f)
        else:
            u = np.where(bad, f[~bad].min() if (~bad).any() else 0.0, f)
        w = np.ones(pop) if weight_fn is None else weight_fn(g, f, b)
        eps = antithetic(np.array([perturbation(key, theta.size) for key in keys]))
        grad = weighted_gradient(eps, u, w, sigma_g)
        if monitor is not None:
            monitor(g, dict(theta=theta, r_theta=float(r_theta), f=f, u=u, w=w, b=b, grad=grad,
                            grad_plain=weighted_gradient(eps, u, np.ones(pop), sigma_g)))
        theta = gradient_step(theta, grad, lr)
        returns.append(float(r_theta))
        if progress is not None:
            progress(g, r_theta)
    final = task(generations)[:1] if callable(task) else task
    r_final, b_final, _, _ = evaluator.evaluate(theta, final, [], sigma, reset_seed(seed_key, generations))
    return theta, returns, b_final
