"""The complex case's curves (Table VI, docs/report.md): why IW-IES-N falls below CA
(where its mean curve dips, how many runs dip, when it is back at CA's level), and where
IW-IES-Mix's mean curve passes SO-CMA's.

    python -m reproduce.studies.complex_novelty [DIR [N_DIR]]     # DIR: results/protocol/case3
N_DIR: take -N's files from there instead (another novelty window, say).
"""
import os
import sys

import numpy as np

from names import METHOD_NAMES
from reproduce.reading import resultset, stats

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if {"-h", "--help"} & set(argv) or len(argv) > 2:
        print(__doc__)
        return 0 if len(argv) <= 2 else 2
    for arg in argv:
        if not os.path.isdir(arg):
            print(f"python -m reproduce.studies.complex_novelty: error: {arg} is not a directory", file=sys.stderr)
            return 2
    d = argv[0] if argv else os.path.join(ROOT, "results", "protocol", "case3")
    rs = resultset.load(d, changes=range(10))          # the development set: changes 0-9
    if argv[1:]:
        rs = [r for r in rs if r["metric"] != "n"] + [r for r in resultset.load(argv[1], changes=range(10)) if r["metric"] == "n"]
    curve = {m: np.mean([r["returns"] for r in rs if r["metric"] == m], axis=0) for m in ("n", "ca", "mix", "so-cma")}
    low = int(np.argmin(curve["n"]))
    apart = np.flatnonzero(curve["n"] < curve["ca"] - 5)
    print(f"-N's mean curve: lowest {curve['n'][low]:.1f} at generation {low} (CA there {curve['ca'][low]:.1f}); "
          f"more than 5 below CA from generation {apart.min()} to {apart.max()}")
    for m in ("n", "ca"):
        dips = [min(r["returns"][30:170]) < -60 for r in rs if r["metric"] == m]
        print(f"{METHOD_NAMES[m]}: {sum(dips)} of {len(dips)} runs below -60 between generations 30 and 170")
    at = [0, 50, 100, 200, 300, len(curve["mix"]) - 1]
    print(f"-Mix passes SO-CMA at generation {int(np.argmax(curve['mix'] > curve['so-cma']))}; at generations {at}: "
          f"-Mix {np.round(curve['mix'][at], 1).tolist()}, SO-CMA {np.round(curve['so-cma'][at], 1).tolist()}")
    mix, so = (stats.per_run(rs, m)[0] for m in ("mix", "so-cma"))
    print(f"SO-CMA's average return above -Mix's on {sum(b > a for a, b in zip(mix, so))} of {len(mix)} changes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
