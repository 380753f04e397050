"""What every checker uses: the verdicts Wrong and NotDone, the answer's errors (Raised),
the handle on the answer (Answer: Local in this process, box.Child in a child process),
the comparisons expect and close, and the formatting of numbers and paths."""
import os

import numpy as np

from exercises.checker import probes, shared, wire
from exercises.checker.shared import m_softmax, streams  # noqa: F401 (the checkers' helpers)

ROOT = shared.ROOT
OWN_CODE = ("write your own: handing in, or calling, the repository's implementation earns no code "
            "points")


class Wrong(Exception):
    """A failed check; the message says what was tested and, where it can, what kind of
    mistake gives that result."""


class NotDone(Exception):
    """The answer is not complete yet (a prediction still None)."""


class Raised(Exception):
    """The answer's code raised: `info` describes it (probes.describe); `context` says on
    what, when the checker knows."""

    def __init__(self, info, context=""):
        super().__init__(info.get("text", ""))
        self.info, self.context = info, context


def expect(condition, message):
    if not condition:
        raise Wrong(message)


def close(a, b, rtol=1e-9, atol=1e-12):
    try:
        a = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        return False
    return a.shape == np.shape(b) and bool(np.allclose(a, b, rtol=rtol, atol=atol))


def floats(v):
    """v as a float array, or None when it is not numbers."""
    try:
        return np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return None


def fmt(v, digits=3):
    a = floats(v)
    if a is None:
        return repr(v)
    return "(" + ", ".join(f"{x:.{digits}g}" for x in np.ravel(a)) + ")"


def shown_path(path):
    """A path as the user would type it: relative to the repository when inside it."""
    path = os.path.abspath(path)
    rel = os.path.relpath(path, ROOT)
    return path if rel.startswith("..") else rel


def _roundtrip(value):
    reader = wire.Reader()
    reader.feed(wire.frame(value))
    return reader.take()


class Answer:
    """The checkers' handle on an answer: ask(op, **args) runs probe `op` where the answer
    lives and gives its value; Raised when the answer's code raised."""

    def request(self, op, args):
        raise NotImplementedError

    def ask(self, op, **args):
        reply = self.request(op, args)
        if not isinstance(reply, dict) or not ({"ok", "raised"} & set(reply)):
            raise wire.Broken("a reply that is neither a value nor an error")
        if "raised" in reply:
            raise Raised(reply["raised"])
        return reply["ok"]


class Local(Answer):
    """An answer in this process (a module or any namespace with its names), asked
    through the same probes and the same encoding as a child's."""

    def __init__(self, module, trusted=()):
        self.state = probes.State(module, getattr(module, "__file__", None), trusted)

    def request(self, op, args):
        return _roundtrip(probes.serve(self.state, op, _roundtrip(args)))


# ---------------------------------------------------------------- asking
def own(ans, names):
    """Every name is there and is the answer's own code, not the repository's."""
    found = ans.ask("who", names=list(names))
    for name in names:
        expect(found[name] != "missing", f"the answer has no {name}: keep the stub's names")
        expect(not found[name], f"{found[name]}, the repository's own code: {OWN_CODE}")


def calls(ans, name, arglists, trace=False):
    """[result, ...] of name(*args) for each args in arglists (probes.calls)."""
    return ans.ask("calls", name=name, arglists=[list(a) for a in arglists], trace=trace)


def value(result, context="", name=None):
    """The value of one call's result; Raised (with `context`) if it raised; Wrong if it
    called the repository's own functions or changed its arguments in place."""
    if "raised" in result:
        raise Raised(result["raised"], context)
    if result.get("calls") and name:
        raise Wrong(f"{name} calls {', '.join(result['calls'])}, the repository's own code: {OWN_CODE}")
    if result.get("changed") and name:
        raise Wrong(f"{name} changed its argument{'s' * (len(result['changed']) > 1)} "
                    f"{', '.join(str(i + 1) for i in result['changed'])} in place{context and ' ' + context}: "
                    "the checker's arrays are its own (compute new ones: N - N.max(), not N -= N.max())")
    return result["value"]
