"""One run of the Case II escape study, and what it measures (escape.py is its command line).

  counting   escape_generation, count_escapes: when a return curve passes the escape level;
  squares    paper_squares (the paper's U(-0.1, 0.1)^2 draws), grid_squares (the map's grid);
  the trap   freeze_step, trapped, band_edges: where theta* stops for good (docs/case2.md);
  theta*     load_theta (seed:S or an .npz file), case_config (run.py's configuration);
  one run    run_case2: one adaptation (remedies.adapt), saved as one JSON file (save);
  pictures   draw_map (escape_map.png), draw_freeze (freeze.png).
"""
import os
import time

import numpy as np

from machinery import config
from machinery import experiment
import nes
from machinery import pool
from machinery import store
from envs_nav import escape_level
from names import METHOD_NAMES
from reproduce.studies.escape import tables as escape_tables
from reproduce.studies.escape.remedies import adapt
from reproduce.reading.stats import first_above

DEFAULT_HORIZON = config.Config.horizon          # run.py's episodes, and the escape study's


# ---------------------------------------------------------------- counting escapes
def escape_generation(returns, horizon=DEFAULT_HORIZON, level=None):
    """1-based generation of the first return above `level` (default: the escape level
    of episodes of `horizon` steps, envs_nav.escape_level), or None (never escaped):
    stats.first_above, whose None entries (non-finite returns) never count."""
    return first_above(returns, escape_level(horizon) if level is None else level)


def count_escapes(curves, horizon=DEFAULT_HORIZON, level=None):
    """(runs that escaped, runs) over a list of return curves."""
    hits = [escape_generation(c, horizon, level) is not None for c in curves]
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


# ---------------------------------------------------------------- the trap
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


def band_edges(theta, cxs=(-0.1, 0.0, 0.1), n=2001):
    """{cx: [(cy, freeze step below, freeze step above), ...]}: where theta*'s freeze
    step changes along the square-centre height cy in [-0.1, 0.1], scanned at n heights."""
    ys = np.linspace(-0.1, 0.1, n)
    out = {}
    for cx in cxs:
        steps = np.array([trapped(theta, np.array([cx, y]))[1] for y in ys])
        out[str(cx)] = [(float(ys[i]), int(steps[i]), int(steps[i + 1])) for i in np.flatnonzero(np.diff(steps))]
    return out


# ---------------------------------------------------------------- theta*
def load_theta(spec, cache, log=lambda *a: None):
    """theta*, b(pi_theta*) from `seed:S` (run.py's Case II pre-training, cached) or a path."""
    if spec.startswith("seed:"):
        cfg = case_config(2, seed=int(spec[5:]), cache=cache)
        with pool.Evaluator(experiment.env_factory("2", cfg.horizon), workers=1) as ev:
            theta, b, _ = experiment.pretrained(cfg, ev, cfg.task_list[0], log)
        return theta, b
    with np.load(spec) as z:
        return np.array(z["theta"], dtype=float), np.array(z["b_star"], dtype=float)


def case_config(case, **fields):
    """run.py's configuration of `case` at --workers 1 (plus any of its fields, as
    config.fields_of gives them), with cfg.task_list = [M_1's task, M_2's task] drawn as
    run.py draws them from --seed."""
    cfg = config.make(**{"workers": 1, **fields, "case": str(case)})
    cfg.task_list = experiment.draw_tasks(cfg, experiment.env_factory(cfg.case, cfg.horizon)())
    return cfg


# ---------------------------------------------------------------- one run, saved
def _rounded(x):
    """Floats to 6 significant digits (the telemetry keeps its shape, the file shrinks)."""
    if isinstance(x, float):
        return float(f"{x:.6g}")
    if isinstance(x, list):
        return [_rounded(v) for v in x]
    return x


def save(path, record):
    """Atomically, as one compact line of strict JSON; returns keep full precision."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    store.write_json(path, {k: v if k == "returns" else _rounded(v) for k, v in record.items()}, compact=True)


def run_case2(path, cfg, evaluator, metric, theta, b_star, square, seed_key, remedy, stop, meta):
    """One Case II adaptation, saved to `path` unless it exists already."""
    if os.path.exists(path):
        return None
    start = time.perf_counter()
    out = adapt(cfg, evaluator, metric, theta, b_star, np.asarray(square, float), seed_key,
                remedy, stop_on_escape=stop)
    is_trap = trapped(theta, square, cfg.horizon)
    record = dict(kind=escape_tables.KIND, case="2", metric=metric, remedy=remedy, square=list(map(float, square)),
                  seed_key=list(seed_key), decay_n=cfg.decay_n, generations=cfg.generations,
                  horizon=cfg.horizon, pop=cfg.pop, escape_level=escape_level(cfg.horizon),
                  theta_star_trapped=bool(is_trap[0]), theta_star_freeze_step=is_trap[1],
                  seconds=time.perf_counter() - start, **meta, **out)
    if not out["stopped_early"]:
        record["average_return"] = float(np.mean(out["returns"]))
    save(path, record)
    return record


# ---------------------------------------------------------------- pictures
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
            rs = [r for r, _ in escape_tables.load(directory, f"cell{i}_{j}_{m}_seed*.json")]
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
    try:
        store.save_figure(fig, path, dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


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
    try:
        store.save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)


if __name__ == "__main__":
    from machinery import console
    console.library("reproduce.studies.escape.runs", "its runs are made by python -m reproduce.studies.escape draws, map and cases")
