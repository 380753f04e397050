"""A generation of this checkout against the same generation of an older commit, timed
in one run (two machines differ by 2x with the same code; two commits timed side by side
on one machine do not drift apart).

    python -m reproduce.speed.against 7d58972                   # Case I at 2 workers
    python -m reproduce.speed.against 7d58972 --cases 1 2 --workers 1 2 --rounds 9

The commit's files are unpacked into a temporary folder (git archive; nothing of this
checkout changes).  For each case and worker count, each tree starts one long-lived
process that builds its own GenerationTimer (reproduce/speed/timers.py) (its Evaluator and pool, warmed up:
IW-IES-Mix weights, m = 16, H = 100) and then times --generations generations whenever it
is asked; the two are asked in turn, the order swapped every round, for --rounds rounds,
so a slow spell of the machine falls on both alike.  Prints the median seconds per
generation of each and their ratio (old / new: how many times faster this checkout is).
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

from machinery import config, console

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# Run inside a tree (its folder the working directory): that tree's own modules time a
# generation each time a line arrives on standard input.  The names are the same in the
# trees of 2026-12-14 (benchmark.py at the top) and today's (reproduce/speed/timers.py).
CHILD = r"""
import functools, sys
sys.path.insert(0, ".")
import numpy as np
try:
    from reproduce.speed.timers import GenerationTimer, Mix
except ImportError:
    from benchmark import GenerationTimer, Mix
import envs_nav, nes, weights
case, workers, generations = map(int, sys.argv[1:4])
env = envs_nav.make(case)
rng = np.random.default_rng(0)
task, theta = env.sample_task(rng), nes.init_theta(2, 2, rng)
weight_fn = weights.make_weight_fn("mix", np.zeros((env.horizon, 2)), Mix)
with GenerationTimer(functools.partial(envs_nav.make, case), task, theta, workers, generations, weight_fn) as timer:
    print("ready", flush=True)
    for line in sys.stdin:
        print(repr(timer()[0]), flush=True)
"""


def unpack(commit, folder):
    """The files of `commit` (git archive) into folder; its full hash and date."""
    info = subprocess.run(["git", "log", "-1", "--format=%H %cs", commit], cwd=ROOT, capture_output=True, text=True)
    if info.returncode != 0:
        config.fail(f"no commit {commit!r} in this repository")
    archive = subprocess.Popen(["git", "archive", commit], cwd=ROOT, stdout=subprocess.PIPE)
    subprocess.run(["tar", "-x", "-C", folder], stdin=archive.stdout, check=True)
    if archive.wait() != 0:                     # a partial tree would be timed as the commit
        config.fail(f"git archive {commit} failed (exit {archive.returncode})")
    return info.stdout.split()


class Child:
    """One tree's timing process, ready to be asked."""

    def __init__(self, tree, case, workers, generations):
        self.proc = subprocess.Popen([sys.executable, "-c", CHILD, str(case), str(workers), str(generations)],
                                     cwd=tree, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if self.proc.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the timing process in {tree} did not start (exit {self.proc.wait()})")

    def __call__(self):
        self.proc.stdin.write("go\n")
        self.proc.stdin.flush()
        return float(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def timed(trees, case, workers, generations, rounds):
    """[median seconds per generation] of each tree, asked in turn (order swapped each round)."""
    children = [Child(tree, case, workers, generations) for tree in trees]
    try:
        times = [[] for _ in trees]
        for r in range(rounds):
            order = range(len(trees)) if r % 2 == 0 else reversed(range(len(trees)))
            for i in order:
                times[i].append(children[i]())
    finally:
        for c in children:
            c.close()
    return [float(np.median(t)) for t in times]


def main(argv=None):
    return console.command(command, argv, "python -m reproduce.speed.against")


def command(argv):
    p = config.Parser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("commit", help="the older commit, e.g. 7d58972 (the code of 2026-12-14)")
    p.add_argument("--cases", nargs="+", type=int, default=[1], choices=[1, 2, 3])
    p.add_argument("--workers", nargs="+", type=int, default=[2])
    p.add_argument("--generations", type=int, default=20, help="per timing")
    p.add_argument("--rounds", type=int, default=7)
    a = p.parse_args(argv)
    if a.generations < 1 or a.rounds < 1 or min(a.workers) < 1:
        p.error("--generations, --rounds and --workers must be positive")
    with tempfile.TemporaryDirectory(prefix="iwies-against-") as old:
        full, date = unpack(a.commit, old)
        print(f"s per generation, medians of {a.rounds} interleaved rounds of {a.generations} generations "
              f"(IW-IES-Mix, m = 16, H = 100)")
        print(f"{'case':>4} {'workers':>7} {full[:7] + ' (' + date + ')':>20} {'this checkout':>14} {'old / new':>9}")
        for case in a.cases:
            for w in a.workers:
                before, now = timed([old, ROOT], case, w, a.generations, a.rounds)
                print(f"{case:>4} {w:>7} {before:20.4f} {now:14.4f} {before / now:9.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
