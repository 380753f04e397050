"""Case II, the escape study: does the adapted policy get round the moved square?

    python escape.py trap  --theta seed:0 --out results/escape/trap          # no ES: where theta* freezes
    python escape.py draws --theta seed:0 --n 30 --methods n --out results/escape/draws/n
    python escape.py draws --theta seed:0 --n 30 --methods n --remedy sigma --out results/escape/draws/n-sigma
    python escape.py map   --theta seed:0 --grid 5 --seeds 1 --methods ca,n,mix --out results/escape/map
    python escape.py cases --case 1 --seeds 0-9 --methods n,mix --remedy sigma --out results/escape/case1/sigma
    python escape.py summary results/escape/draws/*                        # k/n escapes, Wilson 95%
    python escape.py mechanism results/escape/draws/seed0/n                # the trap, run by run
    python escape.py paired results/escape/case1/none results/escape/case1/sigma   # same seeds, paired
    python escape.py probe --theta seed:0 --draw 1 --generations 200       # sigma needed to unfreeze the trap

Case II (`envs_nav.ObstacleNav`): start (0, -0.5), goal (0, 0.5), a 0.6 x 0.6 square whose
centre the new environments draw from U(-0.1, 0.1)^2.  A run *escapes* when the return of
the unperturbed theta passes ESCAPE_LEVEL (-50) at some generation: an agent that stays
below the square is at least 0.7 from the goal for most of its 100 steps and cannot.

--theta: `seed:S` is this project's theta* (pre-trained as `run.py --case 2 --seed S`
does, cached in --cache), or the path of an .npz file holding `theta` (d,) (the MLP
2 -> 128 -> 128 -> 2 as one flat vector, per layer W (fan_in, fan_out) row-major, then its
bias, as `nes.unflatten` reads it) and `b_star` (H, 2) (its behaviour, eq. (19), in the
original environment, square at (0.5, 0.5)).

Remedies (beyond the paper; each an option, none changes run.py's defaults), --remedy:
  none    the paper's novelty, eq. (14) against b(pi_theta*) in the old environment;
  newref  novelty against theta*'s behaviour in the *new* environment (where it freezes);
  knn     NS-ES novelty: mean distance to the k = 10 nearest of an archive holding b* and
          the unperturbed theta's behaviour of every past generation (weights.knn_novelty);
  sigma   the paper's novelty, and while the population's behaviours coincide
          (the spread of some behaviour feature, weights.feature_spread, < COLLAPSED) sigma
          doubles each generation (up to 16 sigma), halving back towards sigma once they
          differ (DiversityRestorer);
  sigma+newref  both.
Every result is one JSON file, written as soon as its run ends; existing files are skipped,
so every command resumes.  --stop-on-escape (draws and map; on by default there) ends a
run at its escape generation: its escape counts, its average return is not reported.
"""
import argparse
import glob
import json
import os
import sys
import time

import numpy as np

import config
import experiment
import nes
import pool
import store
import weights
from names import METHOD_NAMES
from tables import ESCAPED as ESCAPE_LEVEL, first_above, wilson_interval

COLLAPSED = 1e-3          # feature spread (weights.feature_spread) below which behaviours "coincide" in that feature
REMEDIES = ("none", "newref", "knn", "sigma", "sigma+newref")


# ---------------------------------------------------------------- counting escapes
def escape_generation(returns, level=ESCAPE_LEVEL):
    """1-based generation of the first return above `level`, or None (never escaped):
    tables.first_above, whose None entries (non-finite returns) never count."""
    return first_above(returns, level)


def count_escapes(curves, level=ESCAPE_LEVEL):
    """(runs that escaped, runs) over a list of return curves."""
    hits = [escape_generation(c, level) is not None for c in curves]
    return sum(hits), len(hits)


# ---------------------------------------------------------------- the squares
def paper_squares(n, seed=0):
    """n square centres from the paper's distribution U(-0.1, 0.1)^2 (the same n for every
    method: draw j is row j of one generator's output)."""
    return np.random.default_rng([seed, 12]).uniform(-0.1, 0.1, size=(n, 2))


def grid_squares(k):
    """The k x k grid of centres on [-0.1, 0.1]^2, corners included: [(i, j, centre)], i
    the column (x), j the row (y)."""
    xs = np.linspace(-0.1, 0.1, k) if k > 1 else np.zeros(1)
    return [(i, j, np.array([xs[i], xs[j]])) for j in range(k) for i in range(k)]


def freeze_step(trace, tol=1e-12):
    """Steps a deterministic navigation trace (H, 2) moves before it stops for good: a
    refused move leaves the observation, hence the action, unchanged, so once the agent
    stands still it stands still to the end.  H when it never stops."""
    moved = np.flatnonzero(np.abs(np.diff(trace, axis=0)).max(axis=1) > tol)
    return int(moved[-1]) + 1 if len(moved) else 0


def trapped(theta, square, horizon=100):
    """(True when theta freezes after its first step in the square at `square`, the freeze
    step, the final position): the first-step trap of docs/case2.md."""
    env = experiment.env_factory("2", horizon)()
    env.set_task(square)
    _, trace = nes.rollout(env, theta, seed=0)
    k = freeze_step(trace)
    return k <= 1, k, trace[-1]


# ---------------------------------------------------------------- theta*
def load_theta(spec, cache, log=lambda *a: None):
    """theta*, b(pi_theta*) from `seed:S` (run.py's Case II pre-training, cached) or a path."""
    if spec.startswith("seed:"):
        cfg = case_config(2, ["--seed", spec[5:], "--cache", cache])
        with pool.Evaluator(experiment.env_factory("2", cfg.horizon), workers=1) as ev:
            theta, b, _ = experiment.pretrained(cfg, ev, cfg.tasks[0], log)
        return theta, b
    with np.load(spec) as z:
        return np.array(z["theta"], dtype=float), np.array(z["b_star"], dtype=float)


# ---------------------------------------------------------------- the remedies
class DiversityRestorer:
    """Raise sigma while the population's behaviours coincide, then return to sigma.

    observe(b) after each generation: when the smallest weights.feature_spread(b) is below
    threshold (the instances coincide in some feature of their behaviour) the level k
    rises by one (at most k_max), else falls by one (at least 0); sigma(g) = sigma0 * 2^k.
    In Case II's trap only y coincides (every instance stops at y = -0.4; x still differs
    by 2-3 cm), so a detector on whole traces (weights.behaviour_spread) would not fire;
    tanh's input for y is about 4.4 there, and only sigma >= 0.4 moves the first step's y.  A per-generation sigma for nes.evolve(sigma_fn=...): eq. (13) divides
    by the sigma that drew the perturbations, so each step stays an unbiased estimate of
    the gradient of the (wider) Gaussian smoothing."""

    def __init__(self, sigma0, threshold=COLLAPSED, k_max=4):
        self.sigma0, self.threshold, self.k_max, self.k = sigma0, threshold, k_max, 0

    def observe(self, b):
        collapsed = weights.feature_spread(b).min() < self.threshold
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
    environment; 'knn': novelty = weights.knn_novelty against an archive that starts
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
        N = weights.knn_novelty(b, np.array(archive), k)
        if metric == "n":
            return weights.novelty_weights(N, rho_n(g))
        return weights.product_mixing_weights(N, weights.quality(f), rho_n(g), rho_q(g))
    return weight_fn


# ---------------------------------------------------------------- one adaptation
class _Escaped(Exception):
    pass


def adapt(cfg, evaluator, metric, theta_star, b_star, task, seed_key, remedy="none",
          stop_on_escape=False, level=ESCAPE_LEVEL):
    """Adapt theta* to `task` with `metric` and `remedy`, as change 1 of nes.iwies does
    (same keys, same schedule from cfg; remedy 'none' gives its returns bit for bit).

    Returns a dict: returns (per generation), escape_generation, stopped_early, spread
    (weights.behaviour_spread per generation), sigma (per generation), first_move_sd
    (standard deviation over the population of the first move's x and y), start_preact
    (start_preactivation of theta at the start, per generation; navigation only)."""
    if metric == "fs":
        env = evaluator.env
        theta_star = nes.init_theta(env.observation_space.shape[0], env.action_space.shape[0],
                                    np.random.default_rng([seed_key[0], 2, seed_key[2]]))
    b_new = None
    if "newref" in remedy:
        env = experiment.env_factory(cfg.case, cfg.horizon)()
        env.set_task(task)
        _, b_new = nes.rollout(env, theta_star, seed=nes.reset_seed(seed_key, 0))
    rec = RecordingEvaluator(evaluator)
    weight_fn = remedy_weight_fn(metric, b_star, cfg, remedy, b_new, rec)
    restorer = DiversityRestorer(cfg.sigma) if "sigma" in remedy.split("+") else None
    out = dict(returns=[], spread=[], feature_spread=[], sigma=[], first_move_sd=[], start_preact=[])
    start = evaluator.env.reset(seed=0)[0]

    def monitor(g, info):
        out["start_preact"].append(start_preactivation(info["theta"], start))

    def weighted(g, f, b):
        out["spread"].append(weights.behaviour_spread(b))
        out["feature_spread"].append(weights.feature_spread(b).tolist())
        out["sigma"].append(cfg.sigma if restorer is None else restorer.sigma(g))
        out["first_move_sd"].append(np.std(b[:, 1] - b[:, 0], axis=0).tolist())
        w = np.ones(len(f)) if weight_fn is None else weight_fn(g, f, b)
        if restorer is not None:
            restorer.observe(b)
        return w

    def progress(g, r):
        out["returns"].append(float(r))
        if stop_on_escape and r > level:
            raise _Escaped

    try:
        nes.evolve(rec, theta_star, task, cfg.generations, cfg.lr, cfg.sigma, cfg.pop, seed_key,
                   weight_fn=weighted, progress=progress, fitness=cfg.fitness, monitor=monitor,
                   sigma_fn=None if restorer is None else restorer.sigma)
        out["stopped_early"] = False
    except _Escaped:
        out["stopped_early"] = True
    out["escape_generation"] = escape_generation(out["returns"], level)
    return out


def case_config(case, extra=()):
    """run.py's configuration of `case` at --workers 1 (plus any run.py flags in extra),
    with cfg.tasks = [M_1's task, M_2's task] drawn as run.py draws them from --seed."""
    cfg = config.parse_config(["--case", str(case), "--workers", "1", *extra])
    cfg.tasks = experiment.draw_tasks(cfg, experiment.env_factory(cfg.case, cfg.horizon)())
    return cfg


def _rounded(x):
    """Floats to 6 significant digits (the telemetry keeps its shape, the file shrinks)."""
    if isinstance(x, float):
        return float(f"{x:.6g}")
    if isinstance(x, list):
        return [_rounded(v) for v in x]
    return x


def save(path, record):
    """Atomically, as one compact line of JSON; returns keep full precision."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    record = {k: v if k == "returns" else _rounded(v) for k, v in record.items()}
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        json.dump(record, fh, separators=(",", ":"))
    os.replace(tmp, path)


def run_case2(path, cfg, evaluator, metric, theta, b_star, square, seed_key, remedy, stop, meta):
    """One Case II adaptation, saved to `path` unless it exists already."""
    if os.path.exists(path):
        return None
    start = time.perf_counter()
    out = adapt(cfg, evaluator, metric, theta, b_star, np.asarray(square, float), seed_key,
                remedy, stop_on_escape=stop)
    is_trap = trapped(theta, square, cfg.horizon)
    record = dict(case="2", metric=metric, remedy=remedy, square=list(map(float, square)),
                  seed_key=list(seed_key), decay_n=cfg.decay_n, generations=cfg.generations,
                  theta_star_trapped=bool(is_trap[0]), theta_star_freeze_step=is_trap[1],
                  seconds=time.perf_counter() - start, **meta, **out)
    if not out["stopped_early"]:
        record["average_return"] = float(np.mean(out["returns"]))
    save(path, record)
    return record


def _log(quiet):
    return (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))


# ---------------------------------------------------------------- commands
def cmd_draws(a):
    """--n draws from U(-0.1, 0.1)^2, each method (and the remedy) on every draw; draw j
    uses the ES key (es_seed, 12, j) for every method (common random numbers)."""
    log = _log(a.quiet)
    theta, b_star = load_theta(a.theta, a.cache, log)
    cfg = case_config(2, a.run_args)
    squares = paper_squares(a.n, a.draw_seed)
    if a.squares_from:                        # e.g. the authors' ten rows: an .npz with tasks (n, 2)
        with np.load(a.squares_from) as z:
            squares = np.array(z["tasks"], dtype=float)
    with pool.Evaluator(experiment.env_factory("2", cfg.horizon), workers=1) as ev:
        for s in a.seed_list:
            for j, sq in enumerate(squares):
                for m in a.method_list:
                    path = os.path.join(a.out, f"draw{j:03d}_{m}_seed{s}.json")
                    r = run_case2(path, cfg, ev, m, theta, b_star, sq, (s, 12, j), a.remedy,
                                  a.stop_on_escape, dict(theta=a.label, draw=j, draw_seed=a.draw_seed))
                    if r:
                        log(f"draw {j} {m} seed {s} {sq.round(3)}: escape {r['escape_generation']} "
                            f"({r['seconds']:.0f} s)")


def cmd_map(a):
    """The escape map: every cell of a --grid x --grid grid, each method, --seeds ES seeds
    (key (s, 13, cell)), one file per cell/method/seed, then the picture."""
    log = _log(a.quiet)
    theta, b_star = load_theta(a.theta, a.cache, log)
    cfg = case_config(2, a.run_args)
    with pool.Evaluator(experiment.env_factory("2", cfg.horizon), workers=1) as ev:
        for s in a.seed_list:
            for i, j, sq in grid_squares(a.grid):
                for m in a.method_list:
                    path = os.path.join(a.out, f"cell{i}_{j}_{m}_seed{s}.json")
                    r = run_case2(path, cfg, ev, m, theta, b_star, sq, (s, 13, j * a.grid + i),
                                  a.remedy, a.stop_on_escape, dict(theta=a.label, cell=[i, j], grid=a.grid))
                    if r:
                        log(f"cell {i},{j} {m} seed {s}: escape {r['escape_generation']} ({r['seconds']:.0f} s)")
    png = draw_map(a.out, theta, a.grid, a.method_list, cfg.horizon)
    print(map_table(a.out, a.grid, a.method_list, theta, cfg.horizon))
    log(f"saved {png}")


def map_table(directory, k, methods, theta, horizon=100):
    """Markdown: one row per grid cell, its centre, whether theta* is trapped there, and
    per method the escapes over its seeds (with the escape generations)."""
    lines = ["| cell | centre | trapped | " + " | ".join(METHOD_NAMES[m] for m in methods) + " |",
             "| --- | --- | --- |" + " ---: |" * len(methods)]
    for i, j, sq in grid_squares(k):
        cells = []
        for m in methods:
            gens = [json.load(open(p))["escape_generation"]
                    for p in sorted(glob.glob(os.path.join(directory, f"cell{i}_{j}_{m}_seed*.json")))]
            hit = [g for g in gens if g]
            cells.append(f"{len(hit)}/{len(gens)}" + (f" ({', '.join(map(str, hit))})" if hit else ""))
        lines.append(f"| {i},{j} | ({sq[0]:.3f}, {sq[1]:.3f}) | {'yes' if trapped(theta, sq, horizon)[0] else 'no'} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def draw_map(directory, theta, k, methods, horizon=100, fine=41):
    """escape_map.png in `directory`: one panel per method, each cell's escape rate over
    its seeds (grey: not run), the first-step trap region (theta* freezes after one step,
    from `fine` x `fine` rollouts of theta*) hatched."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    xs = np.linspace(-0.1, 0.1, fine)
    trap = np.array([[trapped(theta, np.array([x, y]), horizon)[0] for x in xs] for y in xs])
    half = 0.1 / (k - 1) if k > 1 else 0.1
    fig, axes = plt.subplots(1, len(methods), figsize=(max(5.5, 3.6 * len(methods) + 1.2), 4.0), squeeze=False)
    for ax, m in zip(axes[0], methods):
        rate, labels, remedies = np.full((k, k), np.nan), [], set()
        for i, j, sq in grid_squares(k):
            rs = [json.load(open(p)) for p in glob.glob(os.path.join(directory, f"cell{i}_{j}_{m}_seed*.json"))]
            hits = [r["escape_generation"] is not None for r in rs]
            remedies |= {r.get("remedy", "none") for r in rs}
            if hits:
                rate[j, i] = np.mean(hits)
                labels.append((sq, f"{sum(hits)}/{len(hits)}"))
        im = ax.imshow(rate, origin="lower", extent=[-0.1 - half, 0.1 + half] * 2, vmin=0, vmax=1,
                       cmap="viridis")
        ax.contourf(xs, xs, trap.astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"])
        ax.contour(xs, xs, trap.astype(float), levels=[0.5], colors="white", linewidths=1.2)
        for sq, text in labels:
            ax.text(sq[0], sq[1], text, ha="center", va="center", fontsize=7, color="red")
        extra = ", ".join(sorted(remedies - {"none"}))
        ax.set(title=METHOD_NAMES[m] + (f" + {extra}" if extra else ""), xlabel="square centre x")
    axes[0][0].set_ylabel("square centre y")
    fig.colorbar(im, ax=axes[0].tolist(), label="escape rate", shrink=0.85)
    fig.suptitle("Case II escapes per square centre (k/n: escapes / ES seeds)\n"
                 "hatched: theta* freezes after its first step", fontsize=9, y=1.04)
    path = os.path.join(directory, "escape_map.png")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def cmd_trap(a):
    """No ES: theta*'s freeze step on a fine grid, the share of trapped squares among
    --n draws from U(-0.1, 0.1)^2, and the trap picture."""
    theta, b_star = load_theta(a.theta, a.cache, _log(a.quiet))
    squares = paper_squares(a.n, a.draw_seed)
    res = [trapped(theta, sq) for sq in squares]
    k = sum(t for t, _, _ in res)
    lo, hi = wilson_interval(k, len(res))
    b_end = b_star[-1]
    env = experiment.env_factory("2", len(b_star))()
    env.set_task(env.original_task(None))                 # the square at (0.5, 0.5)
    r_orig, trace = nes.rollout(env, theta, seed=0)
    env.set_task(np.array([5.0, 5.0]))                   # no square in the world: theta*'s free path
    _, free = nes.rollout(env, theta, seed=0)
    summary = dict(theta=a.label, original_return=r_orig, free_path_first_steps=free[:4].tolist(),
                   band_edges=band_edges(theta),
                   b_star_reproduced=float(np.abs(trace - b_star).max()), n=len(res), trapped=k, share=k / len(res), wilson95=[lo, hi],
                   freeze_steps=np.bincount([s for _, s, _ in res]).tolist(),
                   b_star_final=b_end.tolist(), b_star_goal_distance=float(np.hypot(*(b_end - (0, 0.5)))),
                   b_star_freeze_step=freeze_step(b_star))
    os.makedirs(a.out, exist_ok=True)
    store.write_json(os.path.join(a.out, "trap.json"), summary)
    draw_freeze(os.path.join(a.out, "freeze.png"), theta, paper_squares(30, a.draw_seed), a.label)
    print(json.dumps(summary))


def band_edges(theta, cxs=(-0.1, 0.0, 0.1), n=2001):
    """{cx: [(cy, freeze step below, freeze step above), ...]}: where theta*'s freeze
    step changes along the square-centre height cy in [-0.1, 0.1], scanned at n heights."""
    ys = np.linspace(-0.1, 0.1, n)
    out = {}
    for cx in cxs:
        steps = np.array([trapped(theta, np.array([cx, y]))[1] for y in ys])
        out[str(cx)] = [(float(ys[i]), int(steps[i]), int(steps[i + 1])) for i in np.flatnonzero(np.diff(steps))]
    return out


def cmd_probe(a):
    """The trap probed: adapt with -N for --generations on draw --draw, then the spread
    of the population's first moves at several sigmas (one evaluation each, no update)."""
    theta, b_star = load_theta(a.theta, a.cache)
    cfg = case_config(2, a.run_args)
    sq = paper_squares(a.n, a.draw_seed)[a.draw]
    with pool.Evaluator(experiment.env_factory("2", cfg.horizon), workers=1) as ev:
        th, rets, _ = nes.evolve(ev, theta, sq, cfg.generations, cfg.lr, cfg.sigma, cfg.pop, (0, 12, a.draw),
                                 weight_fn=weights.make_weight_fn("n", b_star, case_config(2)))
        print(f"draw {a.draw} {sq.round(3)}: after {cfg.generations} generations return {rets[-1]:.2f}, "
              f"tanh input at the start {np.round(start_preactivation(th, ev.env.start), 2)}")
        for s in (0.05, 0.1, 0.2, 0.4, 0.8):
            _, _, f, b = ev.evaluate(th, sq, [(0, 14, k) for k in range(cfg.pop // 2)], s, 0)
            move = b[:, 1] - b[:, 0]
            print(f"sigma {s}: first-move sd (x, y) {move.std(axis=0).round(4)}, feature spread "
                  f"{weights.feature_spread(b).round(4)}, returns {f.min():.1f} to {f.max():.1f}")


def draw_freeze(path, theta, marks, label, fine=81):
    """freeze.png: theta*'s freeze step (how many steps it moves before a refused move
    stops it for good) for every square centre of a fine grid on [-0.1, 0.1]^2, the 30
    draws of `draws` marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    xs = np.linspace(-0.1, 0.1, fine)
    steps = np.array([[trapped(theta, np.array([x, y]))[1] for x in xs] for y in xs])
    fig, ax = plt.subplots(figsize=(4.6, 3.8))
    im = ax.imshow(steps, origin="lower", extent=[-0.1, 0.1, -0.1, 0.1], cmap="magma",
                   vmin=0, vmax=max(3, steps.max()))
    ax.contour(xs, xs, (steps <= 1).astype(float), levels=[0.5], colors="cyan", linewidths=1.2)
    ax.plot(marks[:, 0], marks[:, 1], "w+", ms=6, label="the 30 draws")
    fig.colorbar(im, ax=ax, label="steps before theta* freezes")
    ax.set(xlabel="square centre x", ylabel="square centre y",
           title=f"theta* ({label}): freeze step (cyan: first-step trap)")
    ax.title.set_fontsize(8)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_cases(a):
    """Case I or the complex case, --seeds as run.py's --seed (same M_1 -> M_2, same ES keys
    as run.py), each method with the remedy: are the paper's averages kept?"""
    log = _log(a.quiet)
    for s in a.seed_list:
        cfg = case_config(a.case, ["--seed", str(s), "--cache", a.cache, *a.run_args])
        with pool.Evaluator(experiment.env_factory(cfg.case, cfg.horizon), workers=1) as ev:
            theta, b_star, _ = experiment.pretrained(cfg, ev, cfg.tasks[0], log)
            for m in a.method_list:
                path = os.path.join(a.out, f"case{cfg.case}_{m}_seed{s}.json")
                if os.path.exists(path):
                    continue
                start = time.perf_counter()
                out = adapt(cfg, ev, m, theta, b_star, cfg.tasks[1], (s, 1, 1), a.remedy)
                save(path, dict(case=cfg.case, metric=m, remedy=a.remedy, seed=s, decay_n=cfg.decay_n,
                                average_return=float(np.mean(out["returns"])),
                                seconds=time.perf_counter() - start, **out))
                log(f"case {cfg.case} {m} seed {s}: {np.mean(out['returns']):.2f}")


def summary(directories, level=ESCAPE_LEVEL):
    """Markdown: per directory and method, escapes k/n with Wilson's 95% interval, on
    theta*-trapped and escapable squares, the mean average return of the runs that ran
    to the end, and the mean seconds per run."""
    lines = ["| results | method | escapes | Wilson 95% | trapped squares | other squares | "
             "median escape gen | average return (runs not stopped early) | s/run |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for d in directories:
        rs = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(d, "*.json")))
              if not p.endswith("trap.json")]
        for m in METHOD_NAMES:
            mine = [r for r in rs if r.get("metric") == m]
            if not mine:
                continue
            if "square" not in mine[0]:          # cmd_cases' files: averages only
                mean, se = np.mean([r["average_return"] for r in mine]), \
                    np.std([r["average_return"] for r in mine], ddof=1) / np.sqrt(len(mine))
                lines.append(f"| {d} | {METHOD_NAMES[m]} | - | - | - | - | - | "
                             f"{mean:.2f} +- {se:.2f} (n={len(mine)}) | {np.mean([r['seconds'] for r in mine]):.1f} |")
                continue
            esc = [r["escape_generation"] is not None for r in mine]
            k, n = sum(esc), len(esc)
            lo, hi = wilson_interval(k, n)
            tr = [e for e, r in zip(esc, mine) if r["theta_star_trapped"]]
            ot = [e for e, r in zip(esc, mine) if not r["theta_star_trapped"]]
            gens = [r["escape_generation"] for r in mine if r["escape_generation"]]
            full = [r["average_return"] for r in mine if "average_return" in r]
            lines.append(f"| {d} | {METHOD_NAMES[m]} | {k}/{n} | {lo:.2f}-{hi:.2f} | "
                         f"{sum(tr)}/{len(tr)} | {sum(ot)}/{len(ot)} | {np.median(gens) if gens else '-'} | "
                         f"{np.mean(full) if full else float('nan'):.2f} ({len(full)} runs) | "
                         f"{np.mean([r['seconds'] for r in mine]):.1f} |")
    return "\n".join(lines)


def paired(base, directories):
    """Markdown: for `cases` results, each directory against `base` (the same run.py seeds
    and methods): the two means, the base's standard error, the mean paired difference
    and its standard error, and whether the variant lost more than one base standard error."""
    def load_avgs(d):
        return {(r["metric"], r.get("case"), r["seed"]): r["average_return"]
                for r in (json.load(open(p)) for p in glob.glob(os.path.join(d, "case*_seed*.json")))}
    ref = load_avgs(base)
    lines = [f"| results | method | n | mean (base {base}) | mean | paired difference | lost > 1 se |",
             "| --- | --- | ---: | ---: | ---: | ---: | --- |"]
    for d in directories:
        got = load_avgs(d)
        for m in METHOD_NAMES:
            keys = sorted(k for k in got if k[0] == m and k in ref)
            if not keys:
                continue
            a, b = np.array([ref[k] for k in keys]), np.array([got[k] for k in keys])
            se = a.std(ddof=1) / np.sqrt(len(a)) if len(a) > 1 else float("nan")
            diff = b - a
            dse = diff.std(ddof=1) / np.sqrt(len(diff)) if len(diff) > 1 else float("nan")
            lines.append(f"| {d} | {METHOD_NAMES[m]} | {len(keys)} | {a.mean():.2f} +- {se:.2f} | "
                         f"{b.mean():.2f} | {diff.mean():+.2f} +- {dse:.2f} | "
                         f"{'yes' if a.mean() - b.mean() > se else 'no'} |")
    return "\n".join(lines)


def mechanism(directory):
    """Markdown, one line per Case II run of `directory`: the square, whether theta*
    freezes after its first step there, the escape generation, the population's behaviour
    spread (weights.behaviour_spread) at generations 1, 50, 100 and 300, the first
    generation some feature's spread (weights.feature_spread; older files: the first
    move's y) fell below COLLAPSED, the spread of the first move in y at 1 and 100, and
    the last layer's pre-activation (y) at the start at generations 1, 100 and the last."""
    def at(xs, g):
        return xs[g - 1] if len(xs) >= g else None

    def fmt(x, spec=".4f"):
        return "-" if x is None else format(x, spec)
    lines = ["| file | square | trapped | escape gen | lowest return (gen) | spread g1 / 50 / 100 / 300 "
             "| first gen collapsed | first-move sd y g1 / 100 | pre-act y g1 / 100 / last |",
             "| --- |" + " ---: |" * 8]
    for p in sorted(glob.glob(os.path.join(directory, "*.json"))):
        r = json.load(open(p))
        if "spread" not in r:
            continue
        sp, fm, pa = r["spread"], [v[1] for v in r["first_move_sd"]], [v[1] for v in r.get("start_preact", [])]
        low = next((g + 1 for g, x in enumerate(r["feature_spread"]) if min(x) < COLLAPSED), None) \
            if "feature_spread" in r else next((g + 1 for g, x in enumerate(fm) if x < COLLAPSED), None)
        worst = int(np.argmin(r["returns"]))
        lines.append(f"| {os.path.basename(p)} | ({r['square'][0]:.3f}, {r['square'][1]:.3f}) | "
                     f"{'yes' if r['theta_star_trapped'] else 'no'} | {r['escape_generation'] or '-'} | "
                     f"{r['returns'][worst]:.1f} ({worst + 1}) | "
                     + " / ".join(fmt(at(sp, g)) for g in (1, 50, 100, 300)) + f" | {low or '-'} | "
                     f"{fmt(at(fm, 1))} / {fmt(at(fm, 100))} | {fmt(at(pa, 1), '.2f')} / {fmt(at(pa, 100), '.2f')} / "
                     f"{fmt(pa[-1] if pa else None, '.2f')} |")
    return "\n".join(lines)


def seed_list(text):
    """'0-9' -> [0, ..., 9]; '0,3,5' -> [0, 3, 5]."""
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def parse(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("command", choices=["draws", "map", "trap", "cases", "summary", "mechanism", "paired", "probe"])
    p.add_argument("--draw", type=int, default=1, help="probe: which of the --n draws")
    p.add_argument("dirs", nargs="*", help="summary: results directories")
    p.add_argument("--theta", default="seed:0", help="seed:S (ours) or an .npz path (theta (d,), b_star (H, 2))")
    p.add_argument("--label", default=None, help="how results files name the theta* (default: "
                   "seed:S, or the file's name)")
    p.add_argument("--cache", default=None, help="pre-trained theta* cache (default: "
                   "results/navigation/case{C}/cache, run.py's README runs' cache)")
    p.add_argument("--out", default="runs/escape")
    p.add_argument("--n", type=int, default=30, help="draws from U(-0.1, 0.1)^2")
    p.add_argument("--draw-seed", type=int, default=0, help="seed of the draws")
    p.add_argument("--squares-from", default=None, help="draws: the squares of an .npz file's "
                   "`tasks` (n, 2) instead of --n draws")
    p.add_argument("--grid", type=int, default=5, help="map: grid size k (k x k cells)")
    p.add_argument("--seeds", default="0", help="ES seeds (map, draws) or run.py seeds (cases): 0-9 or 0,2")
    p.add_argument("--methods", default="n", help="comma-separated run.py metrics: ca,n,mix,...")
    p.add_argument("--remedy", default="none", choices=REMEDIES)
    p.add_argument("--case", default="1", choices=["1", "3"], help="cases: 1 or 3")
    p.add_argument("--full", dest="stop_on_escape", action="store_false",
                   help="draws / map: run every generation even after an escape (default: stop there)")
    p.add_argument("--quiet", action="store_true")
    a, rest = p.parse_known_args(argv)
    a.run_args = rest          # anything else is a run.py flag (e.g. --decay-n 0.1667 --generations 40)
    a.seed_list, a.method_list = seed_list(a.seeds), a.methods.split(",")
    if a.label is None:
        a.label = a.theta if a.theta.startswith("seed:") else os.path.basename(a.theta)
    if a.cache is None:
        a.cache = f"results/navigation/case{2 if a.command != 'cases' else a.case}/cache"
    return a


def main(argv=None):
    a = parse(sys.argv[1:] if argv is None else argv)
    if a.command == "paired":                 # paired BASE DIR...
        print(paired(a.dirs[0], a.dirs[1:]))
        return 0
    if a.command in ("summary", "mechanism"):
        print(summary(a.dirs) if a.command == "summary" else "\n\n".join(mechanism(d) for d in a.dirs))
        return 0
    {"draws": cmd_draws, "map": cmd_map, "trap": cmd_trap, "cases": cmd_cases, "probe": cmd_probe}[a.command](a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
