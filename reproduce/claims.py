"""The paper's qualitative claims, each checked on our results files and stated as HELD,
NOT HELD or UNDECIDED (within noise), with the numbers that decide it.

    python -m reproduce.claims 1=DIR 2=DIR 3=DIR 1-disc=DIR swimmer=DIR ... [table5=DIR]

TAG=DIR: a column's results directory, as tables.py takes them; table5: Table V's root
(`python run.py --table 5`).
"""
import glob
import os
import sys

import numpy as np

from reproduce import tables
from names import METHOD_NAMES, ROBOTS, case_name
from reproduce.tables import BASE


def claims(where, runtime=None):
    """The paper's qualitative claims, each checked on our results and stated as held or
    not, with the numbers that decide it.  where: {tag: directory} (see column_dirs);
    runtime: Table V's root (runtime_table), if measured."""
    dirs = tables.column_dirs(where, list(where) if isinstance(where, dict) else [])
    res = {tag: tables.load(d) for tag, d in dirs.items()}
    mean = {tag: {m: float(np.mean(tables.per_run(rs, m)[0])) for m in METHOD_NAMES if tables.per_run(rs, m)[0]}
            for tag, rs in res.items()}
    se = {tag: {m: tables.mean_se(tables.per_run(rs, m)[0])[1] for m in mean[tag]} for tag, rs in res.items()}
    out = []

    def say(held, text):
        out.append(f"- {'UNDECIDED' if held is None else 'HELD' if held else 'NOT HELD'}: {text}")
    for tag, ms in mean.items():
        if "mix" in ms and len(ms) > 1:
            rival = max((m for m in ms if m != "mix"), key=ms.get)
            d, d_se, n = tables.paired_difference(res[tag], "mix", rival)
            verdict = None if not abs(d) > 2 * d_se else d > 0         # nan se: undecided
            say(verdict, f"{case_name(tag)}: IW-IES-Mix has the best average return (Mix "
                f"{ms['mix']:.2f}, the best other {METHOD_NAMES[rival]} {ms[rival]:.2f}; paired "
                f"difference {d:+.2f} +- {d_se:.2f} over {n} changes; HELD or NOT HELD only beyond two standard errors)")
    if "2" in res:
        rates = {m: tables.escapes(res["2"], m) for m in ("n", "mix", "ca", "qu", "fs") if m in mean["2"]}
        ci = {m: tables.wilson_interval(*rates[m]) for m in rates}
        novel = [ci[m][0] for m in ("n", "mix") if m in rates]
        plain = [ci[m][1] for m in ("ca", "qu", "fs") if m in rates]
        if novel and plain:
            say(min(novel) > max(plain),
                "Case 2: the novelty variants escape the square, CA / -Qu / FS do not (runs whose "
                f"return passed {tables.ESCAPED:g}, Wilson 95% interval; held if every novelty variant's "
                "interval lies above every other's: " + ", ".join(
                    f"{METHOD_NAMES[m]} {a}/{n} [{ci[m][0]:.2f}, {ci[m][1]:.2f}]"
                    for m, (a, n) in rates.items()) + ")")
    for tag, ms in mean.items():
        if tag in ("1", *ROBOTS) and all(m in ms for m in ("fs", "ca", "qu", "mix")):
            close = abs(ms["qu"] - ms["mix"]) <= 2 * max(se[tag]["qu"], se[tag]["mix"])
            d = {pair: tables.paired_difference(res[tag], *pair) for pair in (("qu", "ca"), ("mix", "ca"), ("ca", "fs"))}
            beyond = [x > 2 * x_se for x, x_se, _ in d.values()]
            against = [-x > 2 * x_se for x, x_se, _ in d.values()]
            verdict = False if (not close or any(against)) else True if all(beyond) else None
            say(verdict, f"{case_name(tag)}: -Qu close to -Mix (within two of their standard errors: Qu "
                f"{ms['qu']:.2f} +- {se[tag]['qu']:.2f}, Mix {ms['mix']:.2f} +- {se[tag]['mix']:.2f}) and "
                "both beat CA, which beats FS (paired differences, each decided beyond two standard errors: "
                + ", ".join(f"{METHOD_NAMES[a]} - {METHOD_NAMES[b]} {x:+.2f} +- {x_se:.2f}"
                            for (a, b), (x, x_se, _) in d.items()) + ")")
    if runtime:
        secs = {}
        for d in sorted(glob.glob(os.path.join(runtime, "workers*"))):
            for r in tables.load(d):
                secs.setdefault(int(os.path.basename(d)[7:]), {})[r["metric"]] = r["seconds"]
        worst = max(abs(s[m] / s["ca"] - 1) for s in secs.values() for m in s if "ca" in s)
        say(worst <= 0.1, f"Table V: weighting costs no measurable runtime (largest difference "
            f"from CA at the same worker count: {100 * worst:.0f}%; held if <= 10%)")
    if "1" in mean and "1-disc" in mean:
        gaps = [mean[t]["mix"] - max(v for m, v in mean[t].items() if m in BASE)
                for t in ("1", "1-disc") if "mix" in mean[t] and any(m in BASE for m in mean[t])]
        if len(gaps) == 2:
            say(gaps[1] > gaps[0], "Table III: IW-IES's lead over the best baseline grows with "
                f"discrepancy ({gaps[0]:+.2f} without, {gaps[1]:+.2f} with)")
    return "\n".join(out)


if __name__ == "__main__":
    if not sys.argv[1:]:
        sys.exit(__doc__)
    pairs = dict(a.split("=", 1) for a in sys.argv[1:])
    print(claims({t: d for t, d in pairs.items() if t != "table5"}, pairs.get("table5")))
