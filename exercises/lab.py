"""Experiments of EXERCISES.md 5-7, run with your answer in exercises/exN.py:

    python -m exercises.lab final-position            # ex. 5: Case II, IW-IES-N, eq. (20) vs final position
    python -m exercises.lab switch-off --ks 0 20 200  # ex. 6: Case I, IW-IES-Mix, weights off after k
    python -m exercises.lab uwall                     # ex. 7: your U-shaped wall, CA / -N / -Qu / -Mix

Every other flag is run.py's (--seed, --generations, --workers, ...); the defaults are the
paper's settings of the case with --workers 1.  Prints average returns (the paper's table
metric) and saves maps to --save (default runs/lab).
"""
import argparse
import functools
import importlib
import sys
import tempfile

import numpy as np

from machinery import config
from reproduce import pictures
import weights
from names import METRIC_NAMES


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
    table = {k: [] for k in args.ks}
    for seed in args.seeds:
        cfg.seed = seed
        for k in args.ks:
            make = lambda m, b_star, hp, k=k: ans.switch_off(weights.make_weight_fn(m, b_star, hp), k)
            res = pictures.observe(cfg, [args.metric], make_weight_fn=make)
            table[k].append(float(np.mean(res["runs"][args.metric]["returns"])))
            print(f"seed {seed} k {k:>5}: average return {table[k][-1]:8.2f}", flush=True)
    print(f"\n{METRIC_NAMES[args.metric]}, case {cfg.case}, weights off from generation k "
          f"(mean +- standard error over {len(args.seeds)} seeds)")
    for k, avgs in table.items():
        se = np.std(avgs, ddof=1) / np.sqrt(len(avgs)) if len(avgs) > 1 else float("nan")
        print(f"k = {k:>5}: {np.mean(avgs):8.2f} +- {se:.2f}")


def uwall(ans, cfg, args, snaps):
    make_env = functools.partial(ans.UWallNav, cfg.horizon)
    with tempfile.TemporaryDirectory() as cache:        # a fresh theta* for every version of your wall
        cfg.cache = cache
        res = pictures.observe(cfg, args.metrics, snaps, make_env=make_env)
    report("U-shaped wall", res)
    pictures.save_trajectories(cfg, res, args.save, snaps, "_uwall")


LABS = {"final-position": (final_position, 5, "2"), "switch-off": (switch_off, 6, "1"),
        "uwall": (uwall, 7, "2")}


def main(argv=None, answers="exercises"):
    """The command line; `answers` is the package whose exN modules hold the answers."""
    parser = argparse.ArgumentParser(description=__doc__, allow_abbrev=False,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("lab", choices=list(LABS))
    parser.add_argument("--save", default="runs/lab", help="directory of the maps")
    parser.add_argument("--ks", nargs="+", type=int, default=[0, 10, 25, 50, 100, 200])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--metric", default="mix", choices=["n", "qu", "mix"], help="switch-off's metric")
    parser.add_argument("--metrics", nargs="+", default=["ca", "n", "qu", "mix"], help="uwall's metrics")
    args, rest = parser.parse_known_args(argv)
    fn, n, case = LABS[args.lab]
    ans = importlib.import_module(f"{answers}.ex{n}")
    cfg = config.parse_config(["--case", case, "--workers", "1", "--quiet", *rest])
    fn(ans, cfg, args, pictures.snapshot_generations(cfg.generations))
    return 0


if __name__ == "__main__":
    sys.exit(main())
