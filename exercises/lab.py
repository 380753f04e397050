"""Experiments of EXERCISES.md 5-7, run with your answer in exercises/exN.py:

    python -m exercises.lab final-position            # ex. 5: Case II, IW-IES-N, eq. (20) vs final position
    python -m exercises.lab switch-off --ks 0 20 200  # ex. 6: Case I, IW-IES-Mix, weights off after k
    python -m exercises.lab uwall                     # ex. 7: your U-shaped wall, CA / -N / -Qu / -Mix

Every other flag is run.py's (--seed, --generations, --workers, ...); the defaults are the
paper's settings of the case with --workers 1.  switch-off runs the seeds of --seeds (or
the one of --seed).  Prints average returns (the paper's table metric) and saves maps to
--save (default runs/lab).  Every flag is checked before anything runs (a bad one: one
line, exit status 2); an exercise not done yet is said so (exit status 1).
"""
import argparse
import functools
import importlib
import sys
import tempfile
import traceback

import numpy as np

from machinery import config, console, preflight, store
from names import METRIC_NAMES, METRICS
from reproduce import pictures
import weights

LAB_FLAGS = {"ks": "switch-off", "seeds": "switch-off", "metric": "switch-off", "metrics": "uwall"}


def novelty_by(distance):
    """make_weight_fn for pictures.observe: IW-IES-N with `distance` in eq. (14)."""
    def make(metric, b_star, cfg):
        rho_n, _ = weights.temperatures(cfg)

        def weight_fn(g, f, b):
            return weights.novelty_weights(distance(b, b_star), rho_n(g))
        return weight_fn
    return make


def report(label, res):
    for metric, r in res["runs"].items():
        print(f"{label:<28} {METRIC_NAMES[metric]:<11} average return {np.mean(r['returns']):8.2f}"
              f" | last 10 generations {np.mean(r['returns'][-10:]):8.2f}", flush=True)


def final_position(ans, cfg, args, snaps):
    for label, make in (("eq. (20), whole trace", weights.make_weight_fn),
                        ("final position (yours)", novelty_by(ans.final_position_distance))):
        res = pictures.observe(cfg, ["n"], snaps, make_weight_fn=make)
        report(label, res)
        pictures.save_trajectories(cfg, res, args.save, snaps, "_final" if "yours" in label else "")


def switch_off(ans, cfg, args, snaps):
    table, runs = {k: [] for k in args.ks}, {k: [] for k in args.ks}
    for seed in args.seeds:
        cfg.seed = seed
        for k in args.ks:
            make = lambda m, b_star, hp, k=k: ans.switch_off(weights.make_weight_fn(m, b_star, hp), k)
            res = pictures.observe(cfg, [args.metric], make_weight_fn=make)
            runs[k].append(np.asarray(res["runs"][args.metric]["returns"]))
            table[k].append(float(np.mean(runs[k][-1])))
            print(f"seed {seed} k {k:>5}: average return {table[k][-1]:8.2f}", flush=True)
    print(f"\n{METRIC_NAMES[args.metric]}, case {cfg.case}, weights off from generation k "
          f"(mean +- standard error over {len(args.seeds)} seeds)")
    last = max(args.ks)
    for k, avgs in table.items():
        se = np.std(avgs, ddof=1) / np.sqrt(len(avgs)) if len(avgs) > 1 else float("nan")
        same = k != last and all(np.array_equal(a, b) for a, b in zip(runs[k], runs[last]))
        print(f"k = {k:>5}: {np.mean(avgs):8.2f} +- {se:.2f}" +
              (f"   (the same runs as k = {last}, return for return, on every seed)" if same else ""))


def uwall(ans, cfg, args, snaps):
    make_env = functools.partial(ans.UWallNav, cfg.horizon)
    with tempfile.TemporaryDirectory() as cache:        # a fresh theta* for every version of your wall
        cfg.cache = cache
        res = pictures.observe(cfg, args.metrics, snaps, make_env=make_env)
    report("U-shaped wall", res)
    pictures.save_trajectories(cfg, res, args.save, snaps, "_uwall")


def try_final_position(ans, cfg):
    ans.final_position_distance(np.zeros((2, 3, 2)), np.zeros((3, 2)))


def try_switch_off(ans, cfg):
    ans.switch_off(lambda g, f, b: np.ones(len(f)), 1)(0, np.zeros(2), np.zeros((2, 3, 2)))


def try_uwall(ans, cfg):
    ans.UWallNav(cfg.horizon).sample_task(np.random.default_rng(0))


# lab: (run, exercise, case, a small call of the answer that a stub fails)
LABS = {"final-position": (final_position, 5, "2", try_final_position),
        "switch-off": (switch_off, 6, "1", try_switch_off), "uwall": (uwall, 7, "2", try_uwall)}


def answer(answers, n):
    """Exercise n's answer: the module exN of the package `answers`, or answers[n]."""
    return importlib.import_module(f"{answers}.ex{n}") if isinstance(answers, str) else answers[n]


def parse(argv, program):
    parser = config.Parser(prog=program, description=__doc__, allow_abbrev=False,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("lab", choices=list(LABS))
    parser.add_argument("--save", default="runs/lab", help="directory of the maps (default: runs/lab)")
    parser.add_argument("--ks", nargs="+", type=int, help="switch-off: the generations k from which w = 1 "
                        "(default: 0 10 25 50 100 200)")
    parser.add_argument("--seeds", nargs="+", type=int, help="switch-off: the seeds (default: 0 1 2, or "
                        "--seed's)")
    parser.add_argument("--metric", choices=["n", "qu", "mix"], help="switch-off's metric (default: mix)")
    parser.add_argument("--metrics", nargs="+", choices=list(METRICS), help="uwall's metrics (default: "
                        "ca n qu mix)")
    args, rest = parser.parse_known_args(argv)
    for name, lab in LAB_FLAGS.items():
        if getattr(args, name) is not None and args.lab != lab:
            config.fail(f"--{name} applies only to {lab}, not {args.lab}")
    if args.ks is not None and min(args.ks) < 0:
        config.fail(f"--ks must be generations >= 0, got {min(args.ks)}")
    bad = [s for s in args.seeds or [] if not 0 <= s < config.SEED_LIMIT]
    if bad:
        config.fail(f"--seeds must be in 0 .. 2**63 - 1, got {bad[0]}")
    return args, rest


def main(argv=None, answers="exercises", program="python -m exercises.lab"):
    """The command line; `answers`: the package whose exN modules hold the answers (or a
    dict {n: module}); `program`: the name its messages speak with."""
    old = config.set_program(program)
    try:
        return console.run(lambda a: lab(a, answers, program), argv, program, "the maps are saved as usual")
    finally:
        config.set_program(old)


def lab(argv, answers, program):
    """One lab, run: run.py's flags that do not apply to it (pictures.NOT_HERE, and --case:
    each lab has its own) refused in one line, exit 2; a stub answer exit 1."""
    args, rest = parse(argv, program)
    run, n, case, attempt = LABS[args.lab]
    fields = pictures.run_config(rest, program, {"case": f"{args.lab} runs case {case}"})
    cfg = config.make(**{"case": case, "workers": 1, "quiet": True, **fields})
    if args.lab == "switch-off":
        if "seed" in cfg.given and args.seeds is not None:
            config.fail("switch-off: give --seed or --seeds, not both")
        args.seeds = [cfg.seed] if "seed" in cfg.given else args.seeds or [0, 1, 2]
        args.ks, args.metric = args.ks if args.ks is not None else [0, 10, 25, 50, 100, 200], args.metric or "mix"
    args.metrics = args.metrics or ["ca", "n", "qu", "mix"]
    preflight.writable("--save", args.save)          # before any work, creating nothing
    try:
        ans = answer(answers, n)
        attempt(ans, cfg)
        run(ans, cfg, args, pictures.snapshot_generations(cfg.generations))
    except store.WriteError as exc:
        console.say(program, str(exc))
        return 1
    except NotImplementedError as exc:
        frames = traceback.extract_tb(exc.__traceback__)
        console.say(program, f"exercise {n} NOT DONE YET: {frames[-1].name} still raises NotImplementedError "
                    f"(python -m exercises.check {n} says what is left)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
