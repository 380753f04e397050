"""The teacher's check of the reference answers: `python -m solutions.check [N ...]`.

Runs the checkers of exercises/check.py, each in a child process as for a student, on
solutions/exN.py (every exercise when no N is given).  Exercise 4's first predictions
are kept in a temporary folder, so nothing is written here.  Exit status 0 when every
answer is right, 1 otherwise, 2 for bad arguments.
"""
import argparse
import math
import os
import sys
import tempfile

from exercises import check
from machinery import console

HERE = os.path.dirname(os.path.abspath(__file__))


PROG = "python -m solutions.check"


def main(argv=None):
    return console.run(command, argv, PROG, "the verdicts are not all shown")


def command(argv):
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("exercises", nargs="*", type=int, metavar="N",
                        help="exercises to check, 1 to 7 (default: all)")
    parser.add_argument("--timeout", type=float, default=check.TIMEOUT, metavar="SECONDS",
                        help=f"time limit per exercise (default: {check.TIMEOUT:g})")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        parser.error(f"--timeout must be a positive number of seconds, not {args.timeout:g}")
    unknown = sorted(set(args.exercises) - set(check.CHECKS))
    if unknown:
        parser.error(f"no exercise {unknown[0]}: choose from 1 to {max(check.CHECKS)}")
    ok = True
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for n in args.exercises or sorted(check.CHECKS):
                result = check.run(n, os.path.join(HERE, f"ex{n}.py"), args.timeout,
                                   os.path.join(tmp, check.RECORD))
                print(result.message, *result.output, sep="\n", flush=True)
                ok = ok and result.right
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
