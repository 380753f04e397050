"""The checker of exercise 4, the predictions on mixing (LARGEST, RAISING_W), and
`Record`, the file that keeps a student's first complete predictions."""
import datetime
import json
import os

import numpy as np

import nes
from exercises.checker.common import NotDone, Wrong, expect, fmt, m_softmax, own, shown_path, streams

FIG1 = dict(N=np.array([0.1, 0.5, 0.6]), Qu=np.array([-40.0, -50.0, -90.0]), rho_n=0.1, rho_q=10.0)
RULES = dict(novelty="eq. (15)", quality="eq. (17)", literal="eq. (18) as printed",
             product="the product rule")


class Record:
    """Exercise 4's record at `path`, as its bytes were before the answer ran (`text`,
    None when there was none).  keep() writes the first predictions: at once, or (later)
    when the check's process is gone and commit() is called."""

    def __init__(self, path, text=None, later=False):
        self.path, self.text, self.later, self.pending = path, text, later, None
        if path and not later and text is None and os.path.exists(path):
            with open(path, "rb") as fh:
                self.text = fh.read()

    def kept(self, keys):
        """The predictions kept, or None when there is no record yet."""
        if self.text is None:
            return None
        try:
            kept = json.loads(self.text)["predictions"]
            if set(kept) != set(keys):
                raise ValueError
        except (ValueError, KeyError, TypeError, UnicodeDecodeError):
            raise Wrong(f"{shown_path(self.path)} is not a record this checker wrote: restore it (it holds "
                        "your first predictions, e.g. git checkout it) or ask your teacher") from None
        return kept

    def keep(self, predictions):
        when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        self.pending = json.dumps(dict(predictions=predictions, recorded=when, note="your first complete "
                                       "predictions; commit this file with your answers"), indent=1).encode()
        if not self.later:
            self.commit()

    def commit(self):
        if self.pending is not None:
            part = self.path + ".part"
            with open(part, "wb") as fh:
                fh.write(self.pending)
            os.replace(part, self.path)
            self.pending = None


def predictions(ans):
    """The answer's 6 predictions as {question: value}, after checking their form."""
    own(ans, ["LARGEST", "RAISING_W"])
    got = ans.ask("values", names=["LARGEST", "RAISING_W"])
    largest, raising = got["LARGEST"], got["RAISING_W"]
    expect(isinstance(largest, dict) and set(largest) == set(RULES),
           f"LARGEST should be a dict with the keys {sorted(RULES)}")
    expect(isinstance(raising, dict) and set(raising) == {"raw_return", "rank_utility"},
           "RAISING_W should be a dict with the keys raw_return and rank_utility")
    for k, v in largest.items():
        expect(v is None or (isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
                             and 0 <= v <= 2), f"LARGEST[{k!r}] is {v!r}: an instance index is 0, 1 or 2")
    for k, v in raising.items():
        expect(v is None or (isinstance(v, str) and v in ("towards", "away")),
               f'RAISING_W[{k!r}] is {v!r}: write "towards" or "away"')
    if None in [*largest.values(), *raising.values()]:
        raise NotDone("fill in every prediction in LARGEST and RAISING_W (0, 1 or 2; "
                      '"towards" or "away")')
    return {**{f"LARGEST[{k!r}]": int(v) for k, v in largest.items()},
            **{f"RAISING_W[{k!r}]": v for k, v in raising.items()}}


def truth(seed):
    """({question: right answer}, {question: why})."""
    N, Qu, rn, rq = FIG1["N"], FIG1["Qu"], FIG1["rho_n"], FIG1["rho_q"]
    w = dict(novelty=m_softmax(N / rn), quality=m_softmax(Qu / rq), literal=m_softmax(N * Qu / rq),
             product=m_softmax(N / rn + Qu / rq))
    right, why = {}, {}
    for k, v in w.items():
        right[f"LARGEST[{k!r}]"] = int(np.argmax(v))
        why[f"LARGEST[{k!r}]"] = f"{RULES[k]} gives w = {fmt(v)}"
    rng = streams(seed, 4)                                   # double w_j and see where the update moves
    m, j = 16, 3
    eps, f = rng.normal(size=(m, 50)), -rng.uniform(10, 100, m)
    for name, fit, what in (("raw_return", f, "every raw navigation return is < 0"),
                            ("rank_utility", nes.rank_utility(f), "every rank utility is > 0")):
        up = np.ones(m)
        up[j] = 2.0
        delta = ((up - 1.0) * fit) @ eps / (m * 0.05)       # eq. (13) with w_j doubled, minus w = 1
        key = f"RAISING_W[{name!r}]"
        right[key] = "towards" if delta @ eps[j] > 0 else "away"
        why[key] = f"doubling w_j adds w_j f_j eps_j / (m sigma) to the update, and {what}"
    return right, why


def check_4(ans, seed=0, record=None):
    now = predictions(ans)
    right, why = truth(seed)
    wrong = [k for k in right if now[k] != right[k]]
    if record is None or record.path is None:               # nothing kept: say only how many
        expect(not wrong, f"{len(wrong)} of the 6 predictions wrong (run python -m exercises.check 4 "
               "to keep your first predictions and see which)")
        return None
    first = record.kept(now)
    if first is None:
        record.keep(now)
        first = now
    score = (f"your first predictions, kept in {shown_path(record.path)}, had "
             f"{sum(first[k] == right[k] for k in right)} of 6 right")
    expect(not wrong, f"{len(wrong)} of the 6 predictions wrong: " +
           "; ".join(f"{k} (you: {now[k]!r}; {why[k]})" for k in wrong) + f"; {score}")
    return score
