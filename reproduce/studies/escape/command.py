"""Case II, the escape study: does the adapted policy get round the moved square?

    python -m reproduce.studies.escape trap  --theta seed:0 --out results/escape/trap          # no ES: where theta* freezes
    python -m reproduce.studies.escape draws --theta seed:0 --n 30 --methods n --out results/escape/draws/n
    python -m reproduce.studies.escape draws --theta seed:0 --n 30 --methods n --remedy sigma --out results/escape/draws/n-sigma
    python -m reproduce.studies.escape map   --theta seed:0 --grid 5 --seeds 1 --methods ca,n,mix --out results/escape/map
    python -m reproduce.studies.escape cases --case 1 --seeds 0-9 --methods n,mix --remedy sigma --out results/escape/case1/sigma
    python -m reproduce.studies.escape summary results/escape/draws/*                        # k/n escapes, Wilson 95%
    python -m reproduce.studies.escape mechanism results/escape/draws/seed0/n                # the trap, run by run
    python -m reproduce.studies.escape paired results/escape/case1/none results/escape/case1/sigma   # same seeds, paired
    python -m reproduce.studies.escape probe --theta seed:0 --draw 1 --generations 200       # sigma needed to unfreeze the trap

Case II (`envs_nav.ObstacleNav`): start (0, -0.5), goal (0, 0.5), a 0.6 x 0.6 square whose
centre the new environments draw from U(-0.1, 0.1)^2.  A run *escapes* when the return of
the unperturbed theta passes the escape level, envs_nav.escape_level(H) = -0.5 H (-50 at
the default 100 steps) at some generation: an agent that stays below the square is at
least 0.7 from the goal, and one that stays so for the whole episode scores at most
-(0.7 H + 0.3).  Horizons under 20 steps are refused (the level could hardly be reached).

--theta: `seed:S` is this project's theta* (pre-trained as `run.py --case 2 --seed S`
does, cached in --cache), or the path of an .npz file holding `theta` (d,) (the MLP
2 -> 128 -> 128 -> 2 as one flat vector, per layer W (fan_in, fan_out) row-major, then its
bias, as `nes.unflatten` reads it) and `b_star` (H, 2) (its behaviour, eq. (19), in the
original environment, square at (0.5, 0.5)).

--remedy: none (the paper's novelty), newref, knn, sigma or sigma+newref, beyond the paper:
remedies.py says what each does.  Tables: escape_tables.py.
Every result is one JSON file, written as soon as its run ends; existing files are skipped,
so every command resumes.  draws and map stop a run at its escape generation (its escape
counts, its average return is not reported); --full runs it to the end instead.
Every argument is checked before any work (one line, escape.py: error: ..., exit 2).
"""
import argparse
import json
import os
import sys
import time
import zipfile

import numpy as np

from machinery import config, console
from reproduce.studies.escape import tables as escape_tables
from machinery import experiment
import nes
from machinery import pool
from machinery import preflight
from machinery import store
import weights
from envs_nav import escape_level
from names import METRICS
from reproduce.studies.escape import remedies
from reproduce.studies.escape.runs import (DEFAULT_HORIZON, band_edges, case_config, draw_freeze, draw_map,
                                   freeze_step, grid_squares, load_theta, paper_squares, run_case2,
                                   save, trapped)
from reproduce.studies.escape.remedies import REMEDIES, adapt, start_preactivation
from reproduce.reading.stats import wilson_interval


def _log(quiet):
    return (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))


# ---------------------------------------------------------------- commands
def cmd_draws(a):
    """--n draws from U(-0.1, 0.1)^2, each method (and the remedy) on every draw; draw j
    uses the ES key (es_seed, 12, j) for every method (common random numbers)."""
    log = _log(a.quiet)
    theta, b_star = load_theta(a.theta, a.cache, log)
    cfg = case_config(2, **a.run_fields)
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
    cfg = case_config(2, **a.run_fields)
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
    cells = [(i, j, sq, trapped(theta, sq, cfg.horizon)[0]) for i, j, sq in grid_squares(a.grid)]
    print(escape_tables.map_table(a.out, cells, a.method_list))
    log(f"saved {png}")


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


def cmd_probe(a):
    """The trap probed: adapt with -N for --generations on draw --draw, then the spread
    of the population's first moves at several sigmas (one evaluation each, no update)."""
    theta, b_star = load_theta(a.theta, a.cache)
    cfg = case_config(2, **a.run_fields)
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
                  f"{remedies.feature_spread(b).round(4)}, returns {f.min():.1f} to {f.max():.1f}")


def cmd_cases(a):
    """Case I or the complex case, --seeds as run.py's --seed (same M_1 -> M_2, same ES keys
    as run.py), each method with the remedy: are the paper's averages kept?"""
    log = _log(a.quiet)
    for s in a.seed_list:
        cfg = case_config(a.case, **{**a.run_fields, "seed": s, "cache": a.cache})
        with pool.Evaluator(experiment.env_factory(cfg.case, cfg.horizon), workers=1) as ev:
            theta, b_star, _ = experiment.pretrained(cfg, ev, cfg.task_list[0], log)
            for m in a.method_list:
                path = os.path.join(a.out, f"case{cfg.case}_{m}_seed{s}.json")
                if os.path.exists(path):
                    continue
                start = time.perf_counter()
                out = adapt(cfg, ev, m, theta, b_star, cfg.task_list[1], (s, 1, 1), a.remedy)
                save(path, dict(kind=escape_tables.KIND, case=cfg.case, metric=m, remedy=a.remedy, seed=s,
                                decay_n=cfg.decay_n, horizon=cfg.horizon, generations=cfg.generations, pop=cfg.pop,
                                average_return=float(np.mean(out["returns"])),
                                seconds=time.perf_counter() - start, **out))
                log(f"case {cfg.case} {m} seed {s}: {np.mean(out['returns']):.2f}")


def seed_list(text):
    """'0-9' -> [0, ..., 9]; '0,3,5' -> [0, 3, 5] (ValueError if it is neither)."""
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


RUNNING = ("draws", "map", "trap", "cases", "probe")      # the commands that run something
READING = ("summary", "mechanism", "paired")              # the ones that read results directories


def parse(argv):
    p = config.Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("command", choices=[*RUNNING, *READING])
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
    if a.label is None:
        a.label = a.theta if a.theta.startswith("seed:") else os.path.basename(a.theta)
    if a.cache is None:
        a.cache = f"results/navigation/case{2 if a.command != 'cases' else a.case}/cache"
    check(a)
    if a.command in RUNNING:   # the runs' --out and --cache are ours, not ./runs
        a.run_fields = {"out": a.out, "cache": a.cache, **a.run_fields}
        os.makedirs(a.out, exist_ok=True)             # after every check: a refused command makes none
    return a


def _npz(flag, path, names):
    """The arrays `names` of the .npz file at `path`, or exit 2 naming the flag."""
    what = f"{flag} {path}: not an .npz file holding {' and '.join(names)}"
    if not os.path.isfile(path):
        config.fail(f"{flag} {path}: no such file")
    try:
        if not zipfile.is_zipfile(path):
            config.fail(f"{what} (it is no .npz archive)")
        with np.load(path) as z:
            return [np.asarray(z[name], dtype=float) for name in names]
    except Exception as exc:            # OSError, BadZipFile, KeyError, ValueError, ...
        config.fail(f"{what} ({type(exc).__name__}: {exc})")


def check(a):
    """Every argument, before any work: one line naming the flag and exit 2 (config.fail)."""
    fail = config.fail
    if a.command in READING:
        a.dirs += [x for x in a.run_args if not x.startswith("-")]
        flags = [x for x in a.run_args if x.startswith("-")]
        if flags:
            fail(f"{flags[0]} does not apply to {a.command}")
        need = 2 if a.command == "paired" else 1
        if len(a.dirs) < need:
            fail(f"{a.command} needs " + ("a base directory and at least one other" if need == 2
                                          else "at least one results directory"))
        for d in a.dirs:
            if not os.path.isdir(d):
                fail(f"{a.command}: {d} is not a directory")
        return
    if a.dirs:
        fail(f"{a.command} takes no directories, got {' '.join(a.dirs)}")
    try:
        a.seed_list = seed_list(a.seeds)
    except ValueError:
        a.seed_list = []
    if not a.seed_list or min(a.seed_list) < 0:
        fail(f"--seeds {a.seeds}: give seeds >= 0 as FROM-TO (FROM <= TO) or a list, e.g. 0-9 or 0,3,5")
    a.method_list = a.methods.split(",")
    unknown = [m for m in a.method_list if m not in METRICS]
    if unknown:
        fail(f"--methods: {unknown[0]!r} is none of {', '.join(METRICS)}")
    for name in ("n", "grid"):
        if getattr(a, name) < 1:
            fail(f"--{name} must be a positive integer, got {getattr(a, name)}")
    if a.draw_seed < 0:
        fail(f"--draw-seed must be >= 0, got {a.draw_seed}")
    if a.command == "probe" and not 0 <= a.draw < a.n:
        fail(f"--draw must be one of the --n {a.n} draws, 0 to {a.n - 1}, got {a.draw}")
    if a.squares_from is not None:
        if a.command != "draws":
            fail(f"--squares-from applies only to draws, not {a.command}")
        (tasks,) = _npz("--squares-from", a.squares_from, ["tasks"])
        if tasks.ndim != 2 or tasks.shape[1] != 2 or not len(tasks):
            fail(f"--squares-from {a.squares_from}: tasks has shape {tasks.shape}, not (n, 2)")
    if a.command == "trap" and a.run_args:
        fail(f"{a.run_args[0]} does not apply to trap (it runs no ES)")
    a.run_fields = config.fields_of(a.run_args)     # run.py's flags: refused as run.py refuses them
    mine = {**a.run_fields, "out": a.out, "cache": a.cache}
    for flag, folder in (("--out", a.out), ("--cache", a.cache)):
        preflight.writable(flag, folder)
    if a.command == "cases":
        case_config(a.case, **{**mine, "seed": max(a.seed_list)})
    else:
        cfg = case_config(2, **mine)
        try:
            escape_level(cfg.horizon)
        except ValueError as exc:
            fail(f"--horizon {cfg.horizon}: {exc}")
        if a.theta.startswith("seed:"):
            if not a.theta[5:].isdigit():
                fail(f"--theta {a.theta}: seed:S needs an integer S >= 0")
            if cfg.horizon != DEFAULT_HORIZON:
                fail(f"--theta {a.theta} is pre-trained on {DEFAULT_HORIZON}-step episodes, not "
                     f"--horizon {cfg.horizon}: give an .npz file for that horizon")
        else:
            theta, b_star = _npz("--theta", a.theta, ["theta", "b_star"])
            d = nes.num_params(2, 2)
            if theta.shape != (d,):
                fail(f"--theta {a.theta}: theta has shape {theta.shape}, the policy "
                     f"2 -> {' -> '.join(map(str, nes.HIDDEN))} -> 2 has ({d},)")
            steps = "H" if a.command == "trap" else cfg.horizon     # trap rolls out len(b_star) steps
            if b_star.ndim != 2 or b_star.shape[1] != 2 or (steps != "H" and len(b_star) != steps):
                fail(f"--theta {a.theta}: b_star has shape {b_star.shape}, not ({steps}, 2)")


PROG = "escape.py"


def main(argv=None):
    return console.command(command, argv, PROG)


def command(argv):
    """The command line: a file or set the tables refuse is one line (exit 2), a file that
    cannot be written one line (exit 1)."""
    a = parse(argv)
    try:
        if a.command == "paired":                 # paired BASE DIR...
            print(escape_tables.paired(a.dirs[0], a.dirs[1:]))
        elif a.command in ("summary", "mechanism"):
            print(escape_tables.summary(a.dirs) if a.command == "summary" else
                  "\n\n".join(escape_tables.mechanism(d) for d in a.dirs))
        else:
            {"draws": cmd_draws, "map": cmd_map, "trap": cmd_trap, "cases": cmd_cases, "probe": cmd_probe}[a.command](a)
    except escape_tables.Refused as exc:
        console.say(PROG, f"refused: {exc}")
        return 2
    except store.WriteError as exc:
        console.say(PROG, str(exc))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
