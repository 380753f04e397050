"""The checkers of EXERCISES.md, run by exercises/check.py (`python -m exercises.check N`).

An answer runs in a child process that knows nothing of the verdict: it answers
requests with what the answer's code gives, and the parent judges and prints.

    child.py, probes.py     the child: import the answer, run the calls the checks ask for
    wire.py                 the channel between the two: plain values, arrays, no pickles
    box.py                  the parent's side of the child: start, ask, time limit, end
                            everything it started; the checker's own output held meanwhile
    guard.py                the checker's files and exercise 4's record, restored if touched
    common.py               Wrong, NotDone, Raised, the handles on an answer, helpers
    shared.py               what both sides compute alike (test functions, streams)
    stats.py                goodness-of-fit tests
    distances.py            1 nav_distance, novelty_weights; 5 final_position_distance
    temperature.py          2 ess, rho_for_ess
    estimator.py            3 es_gradient, smoothed_gradient_cubic, es_gradient_antithetic
    mixing.py               4 LARGEST, RAISING_W, and the record of first predictions
    switch.py               6 switch_off
    wall.py                 7 UWallNav

Nothing here is imported in the child but child.py, probes.py, shared.py and wire.py.
"""
