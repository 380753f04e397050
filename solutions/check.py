"""The teacher's check of the reference answers: `python -m solutions.check [N ...]`.

Runs exercises/checks.py's checkers, each in a child process as for a student, on
solutions/exN.py (every exercise when no N is given).  Exercise 4's first predictions
are kept in a temporary folder, so nothing is written here.  Exit status 0 when every
answer is right, 1 otherwise, 2 for bad arguments.
"""
import argparse
import os
import sys
import tempfile

from exercises import check, checks

HERE = os.path.dirname(os.path.abspath(__file__))


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m solutions.check", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("exercises", nargs="*", type=int, metavar="N",
                        help="exercises to check, 1 to 7 (default: all)")
    parser.add_argument("--timeout", type=float, default=check.TIMEOUT, metavar="SECONDS",
                        help=f"time limit per exercise (default: {check.TIMEOUT:g})")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.exercises) - set(checks.CHECKS))
    if unknown:
        parser.error(f"no exercise {unknown[0]}: choose from 1 to {max(checks.CHECKS)}")
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.exercises or sorted(checks.CHECKS):
            right, message = check.run(n, os.path.join(HERE, f"ex{n}.py"), args.timeout,
                                       os.path.join(tmp, check.RECORD))
            print(message, flush=True)
            ok = ok and right
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
