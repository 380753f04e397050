"""tables --paired: paired differences A - B over the environment changes two methods
share, within one case's folder or against another folder's method (METHOD@DIR), refused
where the two are results of other problems."""
import os

from machinery import results
from names import METHOD_NAMES
from reproduce.reading.resultset import SHARED, Refused, case_key, load
from reproduce.reading.stats import paired_difference


def paired(p, args, final, sel):
    """--paired: 'A - B: d +- se over n changes' per pair A:B of args[1:] on directory args[0]."""
    if len(args) < 2 or not os.path.isdir(args[0]):
        p.error("--paired needs DIR then one or more A:B (methods, e.g. mix:ca)")
    pairs = [x.split(":") for x in args[1:]]
    for x, sides in zip(args[1:], pairs):
        if len(sides) != 2:
            p.error(f"{x!r} is not A:B")
        for side in sides:
            method, at, other = side.partition("@")
            if method not in METHOD_NAMES:
                p.error(f"{x!r}: {method!r} is not a method ({', '.join(METHOD_NAMES)})")
            if at and not os.path.isdir(other):
                p.error(f"{x!r}: {other} is not a directory")

    def results_of(d, metric=None, tag=None):      # tag: the metric's name in the pair
        return [dict(r, metric=tag or r["metric"], **({"average_return": r["final_return"]} if final else {}))
                for r in load(d, **sel) if metric is None or r["metric"] == metric]
    rs, lines = results_of(args[0]), []
    cases = {case_key(r) for r in rs}
    if len(cases) > 1:
        raise Refused(f"{args[0]} holds files of {len(cases)} cases: pair within one case's folder")
    for sides in pairs:
        extra = [r for side in sides if "@" in side for r in results_of(side.split("@", 1)[1], side.split("@")[0], side)
                 if case_key(r) in cases]          # another folder's files of this case only
        names = [METHOD_NAMES[side.split("@")[0]] + (f" ({side.split('@', 1)[1]})" if "@" in side else "") for side in sides]
        d, se, n = paired_difference(rs + extra, *sides)
        if n == 0:
            raise Refused(f"{names[0]} and {names[1]} share no environment change in {args[0]}")
        lines.append(f"{names[0]} - {names[1]}: {d:+.2f} +- {se:.2f} over {n} changes"
                     + pairable(rs + extra, sides, names))
    return "\n".join(lines)


def pairable(files, sides, names):
    """'' or ' (settings that differ: ...)' for a pair of methods' files: refused (Refused)
    where they are results of other problems (resultset.SHARED: the environments, the
    generations an average is over), the other settings they differ in named."""
    first = [next(r for r in files if r["metric"] == side) for side in sides]
    bad = results.comparable(*first, only=SHARED)
    if bad:
        raise Refused(f"{names[0]} and {names[1]} are results of other problems ({'; '.join(bad)}): "
                      "they are not paired")
    rest = [d for d in results.comparable(*first) if d.split(":")[0] not in SHARED]
    return f" (settings that differ: {'; '.join(rest)})" if rest else ""
