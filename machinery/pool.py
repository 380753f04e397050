"""Evaluating a population on workers: the machinery under nes.evolve, none of the paper.

`Evaluator.evaluate` runs the episodes of theta and its m/2 antithetic pairs, in this
process or spread over a persistent pool of processes (the standard library's, which
notices a process that dies, or Ray's drop-in Pool).  Only
integer keys, scalars and theta cross a process boundary; each worker rebuilds its eps
from the keys (nes.perturbation, Algorithm 1).

Speed: each worker runs its share in lockstep (`rollouts`: one batched forward pass per
layer per step over the share's episodes) instead of one `nes.rollout` after another.
The numbers are the same bit for bit (tests/test_speed.py checks it), so a reader can
take `episodes` below (the readable path) as what happens.
"""
import concurrent.futures
import concurrent.futures.process      # BrokenProcessPool, named in the except clauses below
import multiprocessing
import os
import signal
import sys
import threading
import time
from typing import Callable, NamedTuple, Optional

import numpy as np

import nes
from machinery import navbatch


class Population(NamedTuple):
    """What every job of one evaluation shares, sent once per worker (not once per job)."""
    theta: np.ndarray          # (d,) the unperturbed parameters
    sigma: float               # the noise standard deviation
    seed: Optional[int]        # env.reset seed of every episode
    policy: Callable           # policy builder, e.g. nes.mlp_policy


# ---------------------------------------------------------------- the readable path
def episodes(env, pop, job):
    """One job: job = (key or None, task); None evaluates theta itself, a key the pair
    theta +- sigma eps.  Returns ([returns], [behaviours]) -- scalars and traces, never eps."""
    key, task = job
    env.set_task(task)
    if key is None:
        r, b = nes.rollout(env, pop.theta, pop.seed, pop.policy)
        return [r], [b]
    eps = nes.perturbation(key, pop.theta.size)
    r1, b1 = nes.rollout(env, pop.theta + pop.sigma * eps, pop.seed, pop.policy)
    r2, b2 = nes.rollout(env, pop.theta - pop.sigma * eps, pop.seed, pop.policy)
    return [r1, r2], [b1, b2]


# ---------------------------------------------------------------- the lockstep path
def stacked_layers(thetas, obs_dim, act_dim, hidden=nes.HIDDEN):
    """nes.unflatten for K thetas (K, d) at once: [(W (K, fan_in, fan_out), b (K, 1, fan_out))], views."""
    K, layers, k = len(thetas), [], 0
    for i, o in nes.layer_shapes(obs_dim, act_dim, hidden):
        layers.append((thetas[:, k:k + i * o].reshape(K, i, o),
                       thetas[:, k + i * o:k + i * o + o].reshape(K, 1, o)))
        k += i * o + o
    return layers


class Sequential:
    """K environments of any kind stepped one after another (navbatch.Batch's interface):
    each env.step as nes.rollout calls it."""

    def __init__(self, envs, seed):
        self.envs = envs
        self.obs = np.array([env.reset(seed=seed)[0] for env in envs], dtype=float)
        self.totals = [0.0] * len(envs)
        self.running = list(range(len(envs)))

    def step(self, actions):
        """The running episodes take actions (k, act_dim) -> (their observations, done (k,)),
        the done ones then left out."""
        obs, done = np.empty((len(self.running), self.obs.shape[1])), np.zeros(len(self.running), bool)
        for j, k in enumerate(self.running):
            obs[j], reward, terminated, truncated, _ = self.envs[k].step(actions[j])
            self.totals[k] += reward
            done[j] = terminated or truncated
        self.running = [k for k, d in zip(self.running, done) if not d]
        return obs[~done], done

    def results(self):
        return [(total, env.behaviour()) for total, env in zip(self.totals, self.envs)]


def rollouts(envs, thetas, seed):
    """The MLP's episodes of thetas (K, d) in lockstep, thetas[k] on envs[k]: the same
    [(return, behaviour)] as [nes.rollout(env, theta, seed) for ...], bit for bit, faster.

    Each step is one batched forward pass per layer, into preallocated buffers, over the
    episodes still running (restacked when one ends) instead of K separate passes.  Exact:
    np.matmul over the stack (k, 1, fan_in) @ (k, fan_in, fan_out) calls the same BLAS
    routine (gemv) on the same numbers per instance as nes.mlp's np.dot(x, W), and the
    bias, ReLU, tanh and bound are elementwise.  The environments step one by one
    (Sequential), or, for the navigation cases, all at once (navbatch.Batch: the same
    numbers as envs_nav's step)."""
    obs_dim, act_dim = envs[0].observation_space.shape[0], envs[0].action_space.shape[0]
    bound = envs[0].action_space.high
    episodes = (navbatch.Batch if navbatch.applies(envs) else Sequential)(envs, seed)
    running = np.arange(len(envs))
    x, layers = episodes.obs[:, None].copy(), None                      # (k, 1, obs_dim)
    while len(running):
        if layers is None or len(x) != len(layers[0][0]):   # the first step, or an episode ended
            layers = stacked_layers(thetas[running], obs_dim, act_dim)  # (k, ...) stacks
            hs = [np.empty((len(running), 1, o)) for _, o in nes.layer_shapes(obs_dim, act_dim)]
        h = x
        for (W, b), out in zip(layers[:-1], hs):                        # as mlp, k at once
            h = np.maximum(np.add(np.matmul(h, W, out=out), b, out=out), 0.0, out=out)
        (W, b), a = layers[-1], hs[-1]
        np.tanh(np.add(np.matmul(h, W, out=a), b, out=a), out=a)
        a *= bound                                                      # (k, 1, act_dim)
        obs, done = episodes.step(a[:, 0])
        running = running[~done]
        x = obs[:, None]
    return episodes.results()


def episodes_lockstep(envs, pop, jobs):
    """[episodes(env, pop, job) for job in jobs], every episode on its own environment
    of `envs` (one per episode), all in lockstep (`rollouts`): the same numbers."""
    ends = np.cumsum([1 if key is None else 2 for key, _ in jobs])
    thetas, tasks = np.empty((ends[-1], pop.theta.size)), []        # (K, d), filled in place
    for (key, task), j in zip(jobs, ends):
        if key is None:
            thetas[j - 1] = pop.theta
        else:
            step = pop.sigma * nes.perturbation(key, pop.theta.size)   # as episodes does
            np.add(pop.theta, step, out=thetas[j - 2])
            np.subtract(pop.theta, step, out=thetas[j - 1])
        tasks += [task] * (1 if key is None else 2)
    for env, task in zip(envs, tasks):
        env.set_task(task)
    results = rollouts(envs, thetas, pop.seed)
    return [([r for r, _ in results[i:j]], [b for _, b in results[i:j]])
            for i, j in zip([0, *ends], ends)]


def _grow(envs, make_env, n):
    """The first n of a process's environments, built from make_env when first needed and
    reused in every later generation."""
    while len(envs) < n:
        envs.append(make_env())
    return envs[:n]


def run_share(fn, shared, items, envs, make_env, lockstep):
    """[fn(env, shared, item) for item in items] in this process; the lockstep path where
    it applies: evaluate's episodes of the default MLP from a given reset seed."""
    if (lockstep and fn is episodes and shared.policy is nes.mlp_policy
            and shared.seed is not None):
        n = sum(1 if key is None else 2 for key, _ in items)
        return episodes_lockstep(_grow(envs, make_env, n), shared, items)
    return [fn(envs[0], shared, item) for item in items]


# ---------------------------------------------------------------- the workers
class WorkerDied(RuntimeError):
    """A pool process ended while the run needed it (e.g. the kernel's out-of-memory killer)."""


def watch_parent():
    """In a pool process: exit within a second of the process that started it ending,
    whatever ended it (SIGKILL included), so that no worker outlives its run."""
    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)
    threading.Thread(target=watch, daemon=True).start()


def init_process():
    """Every pool process: Ctrl-C is the parent's to handle, SIGTERM ends it at once (even
    if the parent's handler was inherited by fork), and it dies with its parent."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    except ValueError:                                  # not the main thread (a Ray actor's)
        return
    watch_parent()


def process_pool(n, start_method=None, initializer=init_process, initargs=()):
    """n worker processes: the standard library's process pool, which notices a process
    that dies (a multiprocessing.Pool would wait for its task forever) and then stops
    the others itself."""
    pool = concurrent.futures.ProcessPoolExecutor(
        n, multiprocessing.get_context(start_method), initializer=initializer, initargs=initargs)
    for f in [pool.submit(os.getpid) for _ in range(n)]:    # start them all now, initialised
        f.result()
    pool.procs = list(pool._processes.values())             # to name one that dies
    return pool


def died(pool):
    """WorkerDied naming the process of `pool` that ended (the pool stops the others with
    SIGTERM itself), e.g. killed by the kernel's out-of-memory killer (SIGKILL)."""
    procs, end = pool.procs, time.time() + 2
    # The pool's own thread may be reaping it: wait until one has ended otherwise than by
    # the pool's SIGTERM, or every one has ended (then a SIGTERM from outside is the cause).
    while (time.time() < end and all(p.exitcode in (None, -signal.SIGTERM) for p in procs)
           and any(p.exitcode is None for p in procs)):
        time.sleep(0.05)
    # The pool's thread then closes its pipes; stop's shutdown must not write to one as it
    # closes (Python 3.11's ProcessPoolExecutor races there: "Bad file descriptor").
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(max(0.0, end - time.time()))
    dead = [p for p in procs if p.exitcode not in (None, -signal.SIGTERM)] or \
           [p for p in procs if p.exitcode is not None]
    who, how = "", ""
    if dead:
        code = dead[0].exitcode
        who = f" {dead[0].pid}"
        how = f" (killed by {signal.Signals(-code).name})" if code < 0 else f" (exit code {code})"
    return WorkerDied(f"worker process{who} died{how}; the run stops, finished results are saved")


def results(pool, futures, ordered=True):
    """The results of `futures` (in order, or as they complete), a dead worker raised as
    WorkerDied."""
    try:
        for f in (futures if ordered else concurrent.futures.as_completed(futures)):
            yield f.result()
    except concurrent.futures.process.BrokenProcessPool:
        raise died(pool) from None


def submit(pool, fn, *args):
    """pool.submit(fn, *args), a pool already broken by a dead worker raised as WorkerDied."""
    try:
        return pool.submit(fn, *args)
    except concurrent.futures.process.BrokenProcessPool:
        raise died(pool) from None


def stop(pool):
    """Stop a process pool now: cancel what has not started, end what runs."""
    pool.shutdown(wait=False, cancel_futures=True)
    for p in pool.procs:
        p.terminate()
    end = time.time() + 5
    for p in pool.procs:
        p.join(max(0, end - time.time()))
        # The pool's own thread may reap the process at the same moment, so that this
        # join sees no exit code yet: wait until it has one, then join again to let
        # multiprocessing forget the process.
        while p.exitcode is None and time.time() < end:
            time.sleep(0.01)
        p.join(0)
    # The pool's thread closes its wake-up pipe once it sees the processes gone; at exit the
    # interpreter writes to that pipe unlocked (CPython 3.11's concurrent.futures), so a
    # close at the same moment is a traceback after Ctrl-C: let the thread finish here.
    thread = getattr(pool, "_executor_manager_thread", None)
    if thread is not None:
        thread.join(max(0.0, end - time.time()))


_make_env, _envs = None, []     # a worker's environment builder and the environments it built


def _init_worker(make_env):
    global _make_env, _envs
    init_process()
    nes.noise_table()                                   # built here, not in the first generation
    _make_env, _envs = make_env, [make_env()]


def _run_chunk(args):
    """A pool worker's share: (seconds it took, its results)."""
    fn, shared, items, lockstep = args
    start = time.perf_counter()
    out = run_share(fn, shared, items, _envs, _make_env, lockstep)
    return time.perf_counter() - start, out


def ray_pool(processes, initializer=None, initargs=()):
    """Ray's drop-in multiprocessing Pool (ray.util.multiprocessing.Pool) of `processes`
    actors, each running initializer(*initargs) (the Evaluator's: _init_worker) and then
    the same functions as a multiprocessing worker.  Ray is started here if it is not
    running: on the cluster named by RAY_ADDRESS (the repository shipped as the workers'
    working_dir), else a local Ray on this machine."""
    import ray                              # optional: requirements-ray.txt
    from ray.util.multiprocessing import Pool
    if not ray.is_initialized():
        here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))   # the repository
        if os.environ.get("RAY_ADDRESS"):
            ray.init(runtime_env={"working_dir": here, "excludes": [".git", "results", "runs"]},
                     log_to_driver=False)
        else:                # the actors import nes: the local Ray's processes, and so its
            old = os.environ.get("PYTHONPATH")      # workers, start with the repository on the path
            os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (here, old) if p)
            try:             # (not a runtime_env: its set-up processes cost ~1 s an actor pool)
                ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
            finally:
                if old is None:
                    del os.environ["PYTHONPATH"]
                else:
                    os.environ["PYTHONPATH"] = old
    return Pool(processes, initializer=initializer, initargs=initargs)


class Evaluator:
    """Evaluates theta and its antithetic population, in-process or on a persistent pool.

    make_env: a picklable callable returning an environment (the workers build their own).
    workers: 1 runs in this process; N > 1 starts one pool of N - 1 processes for the
    whole run (process_pool), and this process is the N-th worker: it evaluates the first
    share of the population while the pool evaluates the others, so the pool's round trip
    overlaps with useful work.  A pool process that dies raises WorkerDied.  start_method:
    None (the platform default), 'fork', 'spawn' or 'forkserver'.  pool: 'mp' (worker
    processes) or 'ray' (Ray's Pool, see ray_pool; the same functions, the same results).  lockstep: evaluate each share with
    `rollouts` where it applies (the default MLP; other policies take the readable path);
    False always takes the readable path.  Use as a context manager so the pool never
    outlives the run.
    busy_seconds: per map (or evaluate) call, the seconds its slowest worker spent evaluating
    (rollouts and their perturbations), for benchmark.py."""

    def __init__(self, make_env, workers=1, start_method=None, policy=nes.mlp_policy,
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
            nes.noise_table()    # built before the workers start, so 'fork' shares it
            # The pool's handler threads need the GIL to send tasks and take results while
            # this process computes its share; a 1 ms switch interval (default 5 ms) lets
            # them in promptly, which halves the pool's overhead per generation here.
            sys.setswitchinterval(1e-3)
            if pool == "ray":
                self.pool = ray_pool(workers - 1, _init_worker, (make_env,))
            else:
                self.pool = process_pool(workers - 1, start_method, _init_worker, (make_env,))
        self.ray = pool == "ray"

    def map(self, fn, shared, items):
        """[fn(env, shared, item) for item in items], item i on worker i mod N (worker 0 is
        this process); results in item order.  fn: a module-level function (it pickles by
        name); shared: sent once per worker, not once per item."""
        n = min(self.workers, len(items)) if self.pool else 1
        chunks = [(fn, shared, items[c::n], self.lockstep) for c in range(n)]
        if n == 1:
            pending = []
        elif self.ray:
            pending = self.pool.map_async(_run_chunk, chunks[1:], chunksize=1)
        else:
            pending = [submit(self.pool, _run_chunk, chunk) for chunk in chunks[1:]]
        start = time.perf_counter()
        mine = run_share(fn, shared, chunks[0][2], self.envs, self.make_env, self.lockstep)
        theirs = pending.get() if self.ray and n > 1 else list(results(self.pool, pending))
        parts = [(time.perf_counter() - start, mine)] + theirs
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
        pop = Population(theta, sigma, seed, self.policy)
        results = self.map(episodes, pop, list(zip([None, *keys], tasks)))
        ([r_theta], [b_theta]), pairs = results[0], results[1:]
        f = np.array([r for rs, _ in pairs for r in rs], dtype=float)
        b = np.array([x for _, bs in pairs for x in bs])
        return r_theta, b_theta, f, b

    def close(self):
        if self.pool is not None:
            if self.ray:
                self.pool.terminate()
                self.pool.join()
            else:
                stop(self.pool)
            self.pool = None
            sys.setswitchinterval(self._switch)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
