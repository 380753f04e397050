"""The child's side of a check: import the answer, then run the calls the parent asks
for ("probes") and hand back what the answer's code gave, its errors described.  Nothing
here judges: the parent compares what comes back with what the exercise asks.

`serve(state, op, args)` runs probe `op`; `State` holds the answer.  The same code runs
in-process for exercises.check.verdict (the tests), where the answer is any namespace.
"""
import functools
import importlib.util
import os
import sys
import traceback
import types
import warnings

import numpy as np

from exercises.checker import shared


class State:
    """The answer (a module or namespace) and the files that count as its own: its path,
    and `trusted` folders (the tests trust solutions/ to build answers from)."""

    def __init__(self, module=None, path=None, trusted=()):
        self.module, self.path = module, os.path.abspath(path) if path else None
        self.trusted = tuple(os.path.join(os.path.abspath(t), "") for t in trusted)
        self.env, self.baseline, self.known = None, {}, {}

    def own(self, filename):
        filename = os.path.abspath(filename)
        return filename == self.path or filename.startswith(self.trusted)

    def repo(self, filename):
        """Whether code in `filename` is the repository's or the checker's, not the answer's."""
        if filename not in self.known:
            self.known[filename] = ((shared.library_file(filename) or shared.checker_file(filename))
                                    and not self.own(filename))
        return self.known[filename]


def _text(v, limit=300):
    try:
        text = str(v)
    except BaseException:
        text = "<unprintable>"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def describe(exc, state):
    """What the parent needs to say about an exception the answer raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    lines = [fr.lineno for fr in frames if state.path and os.path.abspath(fr.filename) == state.path]
    info = dict(type=type(exc).__name__, text=_text(exc), frame=frames[-1].name if frames else "",
                line=lines[-1] if lines else None, file=state.path)
    if isinstance(exc, NotImplementedError):
        info["kind"] = "notimpl"
    elif isinstance(exc, SystemExit):
        info.update(kind="exit", code=_text(repr(exc.code), 100))
    elif isinstance(exc, SyntaxError):
        info.update(kind="syntax", file=exc.filename or state.path, line=exc.lineno, text=_text(exc.msg))
    else:
        info["kind"] = "error"
    return info


# ---------------------------------------------------------------- loading, and the checker touched
CHILD_MODULES = ("exercises.checker.wire", "exercises.checker.shared", "exercises.checker.probes",
                 "exercises.checker.child")


def _globals():
    return {(name, k): id(v) for name in CHILD_MODULES if name in sys.modules
            for k, v in vars(sys.modules[name]).items() if not k.startswith("__")}


def touched(state):
    """The checker's modules the answer imported, and the checker's names it replaced."""
    new = sorted(n for n in set(sys.modules) - state.baseline.get("modules", set())
                 if n == "exercises.check" or n.startswith(("exercises.checker.", "exercises.checks")))
    old = state.baseline.get("globals", {})
    changed = sorted(f"{name}.{k}" for (name, k), i in _globals().items() if old.get((name, k), i) != i)
    return new + changed


def load(state, n, path):
    """Import the answer in the file `path` (exercise n) into state."""
    default = os.path.abspath(path) == os.path.join(shared.EXERCISES, f"ex{n}.py")
    name = f"exercises.ex{n}" if default else f"answer_ex{n}"
    state.path = os.path.abspath(path)
    state.baseline = dict(modules=set(sys.modules), globals=_globals())
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    state.module = module
    return touched(state)


# ---------------------------------------------------------------- whose code: names and calls
def _function(obj, depth=0):
    """The plain Python function behind obj (a partial, a bound method, a wrapper), or None."""
    if depth > 5:
        return None
    if isinstance(obj, types.FunctionType):
        wrapped = getattr(obj, "__wrapped__", None)
        return (_function(wrapped, depth + 1) or obj) if wrapped is not None else obj
    if isinstance(obj, functools.partial):
        return _function(obj.func, depth + 1)
    if isinstance(obj, types.MethodType):
        return _function(obj.__func__, depth + 1)
    return None


def _same_object(state, obj):
    """'weights.novelty_weights' when obj is a name of one of the repository's modules."""
    for modname, mod in list(sys.modules.items()):
        file = getattr(mod, "__file__", None)
        if not file or not state.repo(file):
            continue
        for k, v in list(vars(mod).items()):
            if v is obj and not k.startswith("__"):
                return f"{modname}.{k}"
    return None


def _defined(state, fn):
    fn = _function(fn)
    if fn is None or not state.repo(fn.__code__.co_filename):
        return None
    return f"{shared.module_name(fn.__code__.co_filename)}.{fn.__qualname__}"


METHODS = ("original_task", "sample_task", "_build")


def _home(state, obj):
    """The file that defines obj (a function or a class), or None."""
    fn = _function(obj)
    if fn is not None:
        return fn.__code__.co_filename
    if isinstance(obj, type):
        return getattr(sys.modules.get(obj.__module__), "__file__", None)
    return None


def whose(state, name):
    """None when `name` is the answer's own, else which of the repository's code it is."""
    obj = getattr(state.module, name)
    if isinstance(obj, (bool, int, float, str, type(None))):
        return None
    home = _home(state, obj)
    if home is None or not state.own(home):
        same = _same_object(state, obj)
        if same:
            return f"{name} is {same}"
    if isinstance(obj, type):
        for m in METHODS:
            where = _defined(state, getattr(obj, m, None))
            if where and not where.startswith("envs_nav.NavEnv."):
                return f"{name}'s {m} is {where}"
        return None
    where = _defined(state, obj) or (_defined(state, type(obj).__call__) if callable(obj) and
                                     not isinstance(obj, (types.FunctionType, type)) else None)
    return where and f"{name} is {where}"


def who(state, names):
    return {n: ("missing" if not hasattr(state.module, n) else whose(state, n)) for n in names}


def traced(state, fn, args, allowed=()):
    """(fn(*args), the repository's functions the answer's own code called meanwhile)."""
    hits, codes = [], {getattr(a, "__code__", a) for a in allowed}

    def hook(frame, event, arg):
        if event != "call" or frame.f_code in codes or not state.repo(frame.f_code.co_filename):
            return
        back = frame.f_back
        if back is not None and state.repo(back.f_code.co_filename):
            return                                   # called by the repository's code, not the answer's
        name = f"{shared.module_name(frame.f_code.co_filename)}.{frame.f_code.co_qualname}"
        if name not in hits:
            hits.append(name)
    sys.setprofile(hook)
    try:
        value = fn(*args)
    finally:
        sys.setprofile(None)
    return value, hits


# ---------------------------------------------------------------- exercises 1, 2, 3 (cubic), 4, 5
def values(state, names):
    return {n: getattr(state.module, n) for n in names}


def _unchanged(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b)) if a.dtype.kind in "fc"
                                              else a == b))


def calls(state, name, arglists, trace=False):
    """name(*args) for each of arglists, each on copies of its arguments: per call its
    value, which arguments it changed in place, and (trace) the repository's functions it
    called; or what it raised, which ends the batch."""
    fn = getattr(state.module, name)
    out = []
    for args in arglists:
        copies = [np.array(a) if isinstance(a, np.ndarray) else a for a in args]
        try:
            value, hits = traced(state, fn, copies) if trace else (fn(*copies), [])
        except BaseException as exc:
            out.append(dict(raised=describe(exc, state)))
            break
        changed = [i for i, (a, c) in enumerate(zip(args, copies))
                   if isinstance(a, np.ndarray) and not _unchanged(a, c)]
        out.append(dict(value=value, changed=changed, calls=hits))
    return out


# ---------------------------------------------------------------- exercise 3
class BadCall(Exception):
    """f was called on something that is not one point."""


class Probe:
    """A test function that records every point it is evaluated at."""

    def __init__(self, fn):
        self.fn, self.points, self.bad = fn, [], None

    def __call__(self, x):
        x = np.array(x, dtype=float)
        if x.shape != (self.fn.d,):
            self.bad = list(x.shape)
            raise BadCall(f"f takes one point of shape ({self.fn.d},), not an array of shape {x.shape}")
        self.points.append(x)
        return float(self.fn(x))


def estimate(state, name, fn, m, seed, count=1, trace=False):
    """`count` estimates of name(f, theta, sigma, m, rng), one rng from `seed` for all,
    with the points where each evaluated f."""
    est, spec = getattr(state.module, name), shared.FUNCTIONS[fn]
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        probe = Probe(spec)
        args = (probe, spec.theta.copy(), spec.sigma, m, rng)
        try:
            if trace and i == 0:
                g, hits = traced(state, est, args, allowed=[Probe.__call__])
            else:
                g, hits = est(*args), []
        except BadCall:
            g, hits = None, []
        if probe.bad is not None:
            return [dict(bad=probe.bad)]
        points = np.array(probe.points) if probe.points else np.zeros((0, spec.d))
        out.append(dict(g=g, points=points, calls=hits))
    return out


# ---------------------------------------------------------------- exercise 6
def switch(state, k, order, seed):
    """A fresh switch_off(marked, k), called at the generations and input sets of `order`."""
    inputs = shared.switch_inputs(seed)
    fn = state.module.switch_off(shared.marked, k)
    return [fn(g, inputs[j][0].copy(), inputs[j][1].copy()) for g, j in order]


def switch_run(state, k):
    _, task, theta, weight_fn = shared.switch_run_setup()
    return shared.evolve(state.module.switch_off(weight_fn, k), theta, task)


# ---------------------------------------------------------------- exercise 7
def wall_new(state, horizon):
    import envs_nav
    cls = state.module.UWallNav
    if not (isinstance(cls, type) and issubclass(cls, envs_nav.NavEnv)):
        return dict(navenv=False)
    state.env = cls(horizon)
    return dict(navenv=True, start=state.env.start, goal=state.env.goal)


def wall_check_env(state):
    from gymnasium.utils.env_checker import check_env
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(state.env, skip_render_check=True)


def wall_tasks(state, n, seed):
    rng = np.random.default_rng(seed)
    tasks = [state.env.sample_task(rng) for _ in range(n)]
    try:
        return np.array(tasks, dtype=float)
    except (TypeError, ValueError):
        return tasks[:3]


def wall_repeat(state):
    return [state.env.sample_task(np.random.default_rng(s)) for s in (1, 1, 2)]


def wall_original(state):
    return state.env.original_task(np.random.default_rng(0))


def wall_set(state, task):
    import pymunk
    state.env.set_task(task)
    shapes = state.env.space.shapes
    return dict(shapes=len(shapes), static=all(s.body.body_type == pymunk.Body.STATIC for s in shapes))


def wall_walk(state, task, actions, start=None):
    env = state.env
    env.set_task(task)
    env.reset(seed=0)
    if start is not None:
        env.x, env.y = float(start[0]), float(start[1])
    for a in actions:
        _, _, terminated, _, _ = env.step(np.array(a, dtype=float))
        if terminated:
            return dict(end=np.array([env.x, env.y]), reached=True)
    return dict(end=np.array([env.x, env.y]), reached=False)


def wall_probe(state, task, moves, contacts):
    """Whether each move (x0, y0, x1, y1) of `moves` is blocked; for each of `contacts`,
    the first point a wall stops (bisection on env.blocked), NaN where nothing does."""
    env = state.env
    env.set_task(task)
    blocked = [bool(env.blocked(*s)) for s in np.asarray(moves, dtype=float).reshape(-1, 4).tolist()]
    points = []
    for x0, y0, x1, y1 in np.asarray(contacts, dtype=float).reshape(-1, 4).tolist():
        if not env.blocked(x0, y0, x1, y1):
            points.append([np.nan, np.nan])
            continue
        lo, hi = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if env.blocked(x0, y0, x0 + mid * (x1 - x0), y0 + mid * (y1 - y0)):
                hi = mid
            else:
                lo = mid
        points.append([x0 + hi * (x1 - x0), y0 + hi * (y1 - y0)])
    return dict(blocked=np.array(blocked, dtype=bool), contacts=np.array(points, dtype=float).reshape(-1, 2))


OPS = dict(who=who, values=values, calls=calls, estimate=estimate, switch=switch, switch_run=switch_run,
           wall_new=wall_new, wall_check_env=wall_check_env, wall_tasks=wall_tasks, wall_repeat=wall_repeat,
           wall_original=wall_original, wall_set=wall_set, wall_walk=wall_walk, wall_probe=wall_probe)


def serve(state, op, args):
    """The answer to one request, as {"ok": value} or {"raised": what the answer raised}.
    numpy's floating-point warnings are off: the checks feed extreme inputs on purpose."""
    try:
        with np.errstate(all="ignore"):
            return {"ok": OPS[op](state, **args)}
    except BaseException as exc:            # the answer's exception, whatever it is: described
        return {"raised": describe(exc, state)}
