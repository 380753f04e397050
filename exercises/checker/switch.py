"""The checker of exercise 6, switch_off: weight_fn's weights while g < k and w = 1 from
generation k on, whatever order the generations come in, then on a real run."""
import functools

import numpy as np

import envs_nav  # noqa: F401 (loaded before any answer runs: the real run's environment)
import nes  # noqa: F401
from exercises.checker.common import Wrong, close, expect, floats, fmt, own
from exercises.checker.shared import SWITCH_M, evolve, marked, switch_inputs, switch_run_setup
from machinery import pool  # noqa: F401

# (generation g, input set): out of order, and g = 0, 2, 3 twice with another (f, b) the second time
ORDER = ((5, 0), (0, 0), (2, 0), (2, 1), (7, 0), (1, 0), (0, 1), (3, 0), (8, 0), (4, 0), (6, 1), (3, 1))
KS = (4, 0, 20, 3)


def _shape(where, w, b):
    m = SWITCH_M
    if w is None:
        raise Wrong(f"{where} gave something that is not numbers: weights are an array of shape (m,) = ({m},)")
    if w.shape == ():
        raise Wrong(f"{where} gave the single number {float(w):g}: nes.evolve needs one weight per "
                    f"instance, an array of shape (m,) = ({m},) (np.ones(len(f)) for w = 1)")
    if w.shape == np.shape(b):
        raise Wrong(f"{where} gave weights of shape {w.shape}, the shape of b: one weight per instance, "
                    f"shape (m,) = ({m},) (np.ones(len(f)) for w = 1)")
    if w.shape != (m,):
        raise Wrong(f"{where} gave {w.size} weights, shape {w.shape}, for m = {m} instances: one weight per "
                    "instance, np.ones(len(f)) for w = 1")


def check_calls(ans, seed, k):
    inputs = switch_inputs(seed)
    got = ans.ask("switch", k=k, order=[list(c) for c in ORDER], seed=seed)
    ws = [floats(w) for w in got]
    for (g, j), w in zip(ORDER, ws):
        _shape(f"switch_off(weight_fn, {k}) at generation {g}", w, inputs[j][1])
    on = [not close(w, np.ones(SWITCH_M)) for w in ws]
    by_g, by_count = [g < k for g, _ in ORDER], [c < k for c in range(len(ORDER))]
    lit = [(c, j, w) for c, ((_, j), w, o) in enumerate(zip(ORDER, ws, on)) if o]
    count_as_g = bool(lit) and all(close(w, marked(c, *inputs[j])) for c, j, w in lit)
    if on != by_g and (on == by_count or count_as_g):
        raise Wrong(f"switch_off(weight_fn, {k}) counts its own calls instead of reading g: called at "
                    f"generations {', '.join(str(g) for g, _ in ORDER)} (out of order, some twice), it "
                    "must give weight_fn's weights exactly when g < k")
    for (g, j), w in zip(ORDER, ws):
        f, b = inputs[j]
        want = marked(g, f, b) if g < k else np.ones(SWITCH_M)
        if close(w, want):
            continue
        where = f"switch_off(weight_fn, {k}) at generation {g}"
        if g >= k:
            raise Wrong(f"{where} gave {fmt(w)}: from generation k on every weight is 1")
        expect(not close(w, np.ones(SWITCH_M)), f"{where} gave w = 1: the weights are on while g < k")
        other = [h for h in range(-2, 12) if close(w, marked(h, f, b))]
        expect(not other, f"{where} gave weight_fn's weights of generation {other[0] if other else ''}: "
               "call weight_fn with the generation g it is called with (its temperature depends on g)")
        stale = [i for i in range(2) if i != j and close(w, marked(g, *inputs[i]))]
        expect(not stale, f"{where} gave the weights of generation {g}'s other returns and behaviours: "
               "call weight_fn each time (a generation can come twice, with new f and b)")
        raise Wrong(f"{where} gave {fmt(w)}, not weight_fn(g, f, b) = {fmt(want)}: pass g, f and b "
                    "through unchanged")


@functools.lru_cache(maxsize=1)
def references():
    """Thetas after 3 real generations: w = 1 throughout, weight_fn's throughout, and
    weight_fn's in generations 0 and 1 then w = 1."""
    _, task, theta, wf = switch_run_setup()
    return (evolve(None, theta, task), evolve(wf, theta, task),
            evolve(lambda g, f, b: wf(g, f, b) if g < 2 else np.ones(len(f)), theta, task))


def check_6(ans, seed=0, record=None):
    own(ans, ["switch_off"])
    for k in KS:
        check_calls(ans, seed, k)
    ca, weighted, switched = references()
    for k, want, what in ((0, ca, "exactly CA's theta (w = 1 throughout)"),
                          (3, weighted, "the weighted run's theta"),
                          (2, switched, "the theta of weights in generations 0 and 1 and w = 1 in generation 2")):
        got = floats(ans.ask("switch_run", k=k))
        expect(got is not None and got.shape == want.shape and np.array_equal(got, want),
               f"on a real 3-generation run, switch_off(weight_fn, {k}) should give {what}")
