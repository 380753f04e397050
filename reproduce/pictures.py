"""Pictures of what the instance weights do (paper Figs. 1-2, eqs. (13), (15), (17), (18)).

    python -m reproduce.pictures --case 2 --metrics n qu mix --workers 1 --save results/pictures
    python -m reproduce.pictures --case hopper --metrics mix --workers 1 --save results/pictures

One pre-training (experiment.pretrained, cached like run.py's) and one adaptation to M_2 per
metric, with nes.evolve's hook recording each generation.  Saves, per run:
  map        (navigation) start, goal, obstacle or puddles; theta*'s trajectory in M_1;
             the adapting policy's trajectory in M_2 at a few generations (Figs. 1-2);
  xpos       (robots) the centre of mass's x offset over time against the line v_g t;
  population one generation's m trajectories coloured by the novelty, quality and
             mixing weights each instance would get (the same instances in all three);
  telemetry  per generation: the effective sample size (sum w)^2 / sum w^2, the largest
             weight, the inverse temperature(s) 1/rho, and the cosine between the
             weighted gradient (13) and the unweighted one (8), with a JSON of the numbers.
Every other flag is run.py's (--seed, --generations, --horizon, ...); those of the protocol, of
the baselines and of a run's methods (--metric, --changes, --resume, ...) do not apply.
"""
import argparse
import os
import sys

import numpy as np

from machinery import config
from machinery import console
from machinery import experiment
import nes
from machinery import pool
from machinery import preflight
from machinery import store
import weights
from names import METRIC_NAMES as LABELS, ROBOTS, case_name

PICTURED = ("ca", "n", "qu", "mix")     # the metrics adapted from theta*, weighted or not


# ---------------------------------------------------------------- telemetry (pure)
def effective_sample_size(w):
    """(sum w)^2 / sum w^2 of weights w (m,): m when all are equal, 1 when one has all."""
    w = np.asarray(w, dtype=float)
    return float(w.sum() ** 2 / (w ** 2).sum())


def cosine(a, b):
    """a.b / (|a| |b|); nan when either vector is zero."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    return float(a @ b / (na * nb)) if na > 0 and nb > 0 else float("nan")


def inverse_temperatures(metric, cfg, g):
    """{name: 1/rho at generation g} for the temperatures `metric` uses (0 once rho = inf).

    cfg: the settings weights.temperatures reads, and mixing."""
    rho = dict(zip("nq", weights.temperatures(cfg)))
    names = {"ca": (), "n": ("n",), "qu": ("q",),
             "mix": ("q",) if cfg.mixing == "literal" else ("n", "q")}[metric]
    return {f"inv_rho_{s}": 1.0 / rho[s](g) for s in names}


def plain_gradient(info):
    """Eq. (8) on the same generation (w = 1): what eq. (13) would have been unweighted."""
    return nes.weighted_gradient(info["eps"], info["u"], np.ones(len(info["u"])), info["sigma"])


def telemetry(g, info, inv_rho):
    """One generation's numbers from nes.evolve's hook info (see nes.evolve)."""
    return dict(g=g, r_theta=info["r_theta"], ess=effective_sample_size(info["w"]),
                max_w=float(np.max(info["w"])), cos=cosine(info["grad"], plain_gradient(info)),
                **inv_rho)


# ---------------------------------------------------------------- the runs
def adapt(cfg, evaluator, metric, theta_star, b_star, snapshots=(),
          make_weight_fn=weights.make_weight_fn):
    """Change 1 of nes.iwies from theta* (the same seed keys as run.py's, so the same run),
    watched by nes.evolve's hook.

    make_weight_fn(metric, b_star, cfg) -> weight_fn (exercises pass their own).
    Returns dict(returns, rows: one telemetry dict a generation, thetas: {g: theta before
    update g} plus the final theta under g = generations, populations: {g: dict(f, b)}
    at the snapshots)."""
    if metric not in PICTURED:
        raise ValueError(f"pictures adapt from theta*: metric must be one of {list(PICTURED)}")
    out = dict(rows=[], thetas={}, populations={})

    def monitor(g, info):
        out["rows"].append(telemetry(g, info, inverse_temperatures(metric, cfg, g)))
        if g in snapshots:
            out["thetas"][g] = info["theta"].copy()
            out["populations"][g] = dict(f=info["f"].copy(), b=info["b"].copy())

    _, theta, out["returns"], _ = next(nes.iwies(evaluator, cfg.task_list[:2], metric, cfg, cfg.seed,
                                                 (theta_star, b_star), hook=lambda k: monitor,
                                                 make_weight_fn=make_weight_fn))
    out["thetas"][cfg.generations] = theta
    return out


def observe(cfg, metrics, snapshots=(), make_env=None, make_weight_fn=weights.make_weight_fn,
               log=None):
    """Pre-train theta* in M_1 and adapt it to M_2 with each metric (workers: cfg.workers).

    Returns dict(tasks, theta_star, b_star, runs={metric: adapt's dict})."""
    log = log or (lambda msg: None)
    make_env = make_env or experiment.env_factory(cfg.case, cfg.horizon, cfg.goal_velocities, cfg.puddle_rule)
    cfg.task_list = experiment.draw_tasks(cfg, make_env())[:2]   # M_1 and M_2, as experiment.run draws them
    res = dict(tasks=cfg.task_list, runs={})
    with pool.Evaluator(make_env, cfg.workers, cfg.start_method) as evaluator:
        theta_star, b_star, _ = experiment.pretrained(cfg, evaluator, cfg.task_list[0], log)
        res.update(theta_star=theta_star, b_star=b_star, env=evaluator.env)
        for metric in metrics:
            res["runs"][metric] = adapt(cfg, evaluator, metric, theta_star, b_star, snapshots,
                                        make_weight_fn)
            log(f"{LABELS[metric]}: average return {np.mean(res['runs'][metric]['returns']):.2f}")
    return res


def behaviour_of(env, theta, task):
    """b(pi_theta) in the environment of `task`: (H, 2) trace or (H,) x offsets."""
    env.set_task(task)
    return nes.rollout(env, theta, seed=0)[1]


# ---------------------------------------------------------------- drawing
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def draw_world(ax, env, task, title):
    """Start (S), goal (G), the square or the puddles of `task`, the [-1, 1]^2 frame."""
    import pymunk
    from matplotlib.patches import Circle, Polygon
    env.set_task(task)
    for shape in env.space.shapes:
        if isinstance(shape, pymunk.Circle):
            ax.add_patch(Circle(tuple(shape.offset), shape.radius, color="0.6", zorder=1))
        else:
            ax.add_patch(Polygon([tuple(v) for v in shape.get_vertices()], color="0.6", zorder=1))
    ax.plot(*env.start, "ks", ms=7, zorder=4)
    ax.plot(*env.goal, "*", ms=15, mfc="none", mec="r", mew=1.5, zorder=4)   # hollow: paths show
    ax.annotate("S", env.start, xytext=(5, -12), textcoords="offset points")
    ax.annotate("G", env.goal, xytext=(6, 4), textcoords="offset points", color="r")
    ax.set(xlim=(-1, 1), ylim=(-1, 1), aspect="equal", title=title)


def map_figure(env, tasks, b_star, traces, metric):
    """Panels (a) M_1 with theta*'s trajectory, (b) M_2 with b(pi_theta*) dashed and the
    adapting policy at each generation of `traces` {g: (H, 2) trace}."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    draw_world(axes[0], env, tasks[0], "(a) original environment $M_1$")
    axes[0].plot(*b_star.T, "b.-", lw=1.5, ms=3, label=r"$\pi_{\theta^*}$")
    draw_world(axes[1], env, tasks[1], f"(b) new environment $M_2$, {LABELS[metric]}")
    axes[1].plot(*b_star.T, "b--", lw=1, label=r"$b(\pi_{\theta^*})$ in $M_1$")
    colours = plt.cm.plasma(np.linspace(0, 0.85, len(traces)))
    for c, (g, trace) in zip(colours, sorted(traces.items())):
        axes[1].plot(*trace.T, ".-", color=c, lw=1.5, ms=3, label=f"generation {g}")
    for ax in axes:
        ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    return fig, list(axes)


def population_weights(cfg, b_star, g, f, b):
    """{metric: w (m,)}: the weights n, qu and mix would give this population at g."""
    return {m: weights.make_weight_fn(m, b_star, cfg)(g, f, b) for m in ("n", "qu", "mix")}


def population_figure(env, task, b_star, g, b, w_by_metric, dt=None, v_goal=None):
    """One panel a metric: the m behaviours of generation g coloured by their weight.

    b (m, H, 2) traces (drawn on the map of `task`) or (m, H) x offsets (drawn against
    time, dt seconds a step, with the line v_goal t)."""
    plt = _plt()
    n = len(w_by_metric)
    fig, axes = plt.subplots(1, n, figsize=(5 * n, 4.6))
    for ax, (metric, w) in zip(axes, w_by_metric.items()):
        norm = plt.Normalize(0, max(float(w.max()), 1.0))
        order = np.argsort(w)                                   # heaviest drawn last
        if b.ndim == 3:
            draw_world(ax, env, task, "")
            ax.plot(*b_star.T, "b--", lw=1)
            for i in order:
                ax.plot(*b[i].T, color=plt.cm.viridis(norm(w[i])), lw=0.6 + 1.2 * norm(w[i]))
            lo, hi = b.min(axis=(0, 1)), b.max(axis=(0, 1))         # zoom on the population
            centre, half = (lo + hi) / 2, max(0.25, (hi - lo).max() / 2 + 0.1)
            ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half))
        else:
            t = dt * np.arange(b.shape[1])
            ax.plot(t, v_goal * t, "k:", lw=1, label="$v_g t$")
            ax.plot(t, b_star, "b--", lw=1, label=r"$b(\pi_{\theta^*})$")
            for i in order:
                ax.plot(t, b[i], color=plt.cm.viridis(norm(w[i])), lw=0.6 + 1.2 * norm(w[i]))
            ax.set(xlabel="time (s)", ylabel="centre-of-mass x offset")
            ax.legend(fontsize=8, loc="upper left")
        ax.set_title(f"{LABELS[metric]}, generation {g}\nESS {effective_sample_size(w):.1f} "
                     f"of {len(w)}, largest w {w.max():.2f}", fontsize=10)
        fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax, label="weight w")
    fig.tight_layout()
    return fig, list(axes)


def telemetry_figure(rows_by_metric, title):
    """Four panels a generation: ESS, largest weight, 1/rho, cos(grad (13), grad (8))."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    axes = axes.ravel()
    for metric, rows in rows_by_metric.items():
        g = [r["g"] for r in rows]
        axes[0].plot(g, [r["ess"] for r in rows], label=LABELS[metric], lw=1)
        axes[1].plot(g, [r["max_w"] for r in rows], label=LABELS[metric], lw=1)
        for key, style in (("inv_rho_n", "-"), ("inv_rho_q", "--")):
            if key in rows[0]:
                axes[2].plot(g, [r[key] for r in rows], style, lw=1.2,
                             label=f"{LABELS[metric]}: 1/rho_{'N' if key[-1] == 'n' else 'Qu'}")
        axes[3].plot(g, [r["cos"] for r in rows], label=LABELS[metric], lw=1)
    axes[0].set(ylabel="ESS (sum w)^2 / sum w^2", ylim=(0, None))
    axes[1].set(ylabel="largest weight")
    axes[2].set(ylabel="inverse temperature 1/rho (symlog)", xlabel="generation")
    axes[2].set_yscale("symlog", linthresh=1e-2)
    axes[2].set_ylim(bottom=0)
    axes[3].set(ylabel="cos(weighted, unweighted grad)", xlabel="generation", ylim=(-1.05, 1.05))
    for ax in axes:
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig, list(axes)


def xpos_figure(dt, v_goals, b_star, offsets, metric, robot):
    """Panels (a) theta* in M_1, (b) the adapting policy in M_2 at generations of
    `offsets` {g: (H,) x offsets}; each against the goal velocity's line v_g t."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    t = dt * np.arange(len(b_star))
    axes[0].plot(t, v_goals[0] * t, "k:", label=f"$v_g t$, $v_g$ = {v_goals[0]:.2f}")
    axes[0].plot(t, b_star, "b-", label=r"$\pi_{\theta^*}$")
    axes[0].set(title=f"(a) {robot}, original $M_1$", xlabel="time (s)",
                ylabel="centre-of-mass x offset")
    axes[1].plot(t, v_goals[1] * t, "k:", label=f"$v_g t$, $v_g$ = {v_goals[1]:.2f}")
    axes[1].plot(t, v_goals[0] * t, ":", color="0.6", label="old $v_g t$")
    colours = plt.cm.plasma(np.linspace(0, 0.85, len(offsets)))
    for c, (g, x) in zip(colours, sorted(offsets.items())):
        axes[1].plot(t, x, color=c, label=f"generation {g}")
    axes[1].set(title=f"(b) new $M_2$, {LABELS[metric]}", xlabel="time (s)")
    for ax in axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, list(axes)


def save(fig, path):
    """PNG, atomically; closes the figure.  Returns path."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    try:
        store.save_figure(fig, path, dpi=110)
    finally:
        _plt().close(fig)
    return path


# ---------------------------------------------------------------- the command line
def snapshot_generations(generations, given=None):
    """Generations to draw: `given`, or 0, G/4, G/2 and G (G = the final theta)."""
    gs = given if given else [0, generations // 4, generations // 2, generations]
    return sorted({min(max(int(g), 0), generations) for g in gs})


def picture_path(cfg, save_dir, what):
    name = cfg.case if cfg.case in ROBOTS else f"case{cfg.case}"
    return os.path.join(save_dir, f"{name}_{what}_seed{cfg.seed}.png")


def save_trajectories(cfg, res, save_dir, snaps, tag=""):
    """The map (navigation) or x-position (robots) picture of each run of `observe`,
    at the generations `snaps` (which must have been its snapshots)."""
    env, tasks, b_star = res["env"], res["tasks"], res["b_star"]
    saved = []
    for metric, r in res["runs"].items():
        b = {g: behaviour_of(env, r["thetas"][g], tasks[1]) for g in snaps}
        if cfg.case in ROBOTS:
            fig, _ = xpos_figure(env.dt, [tasks[0][0], tasks[1][0]], b_star, b, metric, cfg.case)
            saved.append(save(fig, picture_path(cfg, save_dir, f"xpos_{metric}{tag}")))
        else:
            fig, _ = map_figure(env, tasks, b_star, b, metric)
            saved.append(save(fig, picture_path(cfg, save_dir, f"map_{metric}{tag}")))
    return saved


def make_pictures(cfg, metrics, save_dir, snapshots=None, population_generations=(0,), log=None):
    """Run `observe` and save every picture; returns the saved paths."""
    snaps = snapshot_generations(cfg.generations, snapshots)
    pop_gs = sorted({min(max(g, 0), cfg.generations - 1) for g in population_generations})
    res = observe(cfg, metrics, set(snaps) | set(pop_gs), log=log)
    env, tasks, b_star = res["env"], res["tasks"], res["b_star"]
    saved = save_trajectories(cfg, res, save_dir, snaps)
    for g in pop_gs:            # the population of the first metric's run at generation g
        pop = res["runs"][metrics[0]]["populations"][g]
        w = population_weights(cfg, b_star, g, pop["f"], pop["b"])
        fig, _ = population_figure(env, tasks[1], b_star, g, pop["b"], w,
                                   dt=getattr(env, "dt", None), v_goal=tasks[1][0])
        saved.append(save(fig, picture_path(cfg, save_dir, f"population_gen{g}_{metrics[0]}")))
    rows = {m: r["rows"] for m, r in res["runs"].items()}
    title = f"{case_name(cfg.case)}, seed {cfg.seed}: weight telemetry"
    saved.append(save(telemetry_figure(rows, title)[0], picture_path(cfg, save_dir, "telemetry")))
    store.write_json(picture_path(cfg, save_dir, "telemetry")[:-4] + ".json", dict(
        case=cfg.case, seed=cfg.seed, tasks=[t.tolist() for t in tasks], rows=rows,
        average_return={m: float(np.mean(r["returns"])) for m, r in res["runs"].items()}))
    return saved


PROG = "python -m reproduce.pictures"
# run.py's flags that a picture run does not use (one change of IW-IES from theta*, on an
# mp pool or none; the metrics are --metrics): refused, one line, before any work.
NOT_HERE = ("metric", "compare", "baseline", "universal_seed", "universal_generations", "train_velocities",
            "changes", "pool", "runs", "seeds", "table", "figure", "quick", "resume", "on_stale")


def run_config(rest, program=PROG, fixed=None):
    """The fields of run.py's flags `rest` for a picture run: NOT_HERE flags (and those of
    `fixed`, {name: why}, which the caller sets itself) refused in one line, exit 2."""
    fields = config.fields_of(rest)
    for name, why in {**dict.fromkeys(NOT_HERE), **(fixed or {})}.items():
        if name in fields:
            config.fail(f"{config.flag(name)} does not apply to {program}" + (f" ({why})" if why else ""))
    return fields


def main(argv=None):
    old = config.set_program(PROG)
    try:
        return console.run(command, argv, PROG, "the pictures are saved as usual")
    finally:
        config.set_program(old)


def command(argv):
    parser = config.Parser(prog=PROG, description=__doc__, add_help=False, allow_abbrev=False,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--metrics", nargs="+", default=["n", "qu", "mix"], choices=list(PICTURED))
    parser.add_argument("--save", default=os.path.join("runs", "pictures"), help="PNG directory")
    parser.add_argument("--snapshots", nargs="+", type=int, help="generations on the maps")
    parser.add_argument("--population-generations", nargs="+", type=int, default=[0],
                        help="generations whose population is drawn (of the first metric's run)")
    args, rest = parser.parse_known_args(argv)
    if "-h" in rest or "--help" in rest:
        parser.print_help()
        print("\nrun.py's flags:")
    cfg = config.make(**run_config(rest))
    for name, folder in (("--save", args.save), ("--cache" if cfg.cache else "--out", experiment.cache_dir(cfg))):
        preflight.writable(name, folder)              # before any work, creating nothing
    log = (lambda *a: None) if cfg.quiet else (lambda msg: print(msg, flush=True))
    try:
        saved = make_pictures(cfg, args.metrics, args.save, args.snapshots, args.population_generations, log)
    except store.WriteError as exc:
        console.say(PROG, str(exc))
        return 1
    print("saved:", *saved, sep="\n  ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
