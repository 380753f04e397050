"""The channel between a check's two processes: values as JSON, arrays as base64 bytes.

The parent (which judges) never unpickles what the child (which runs the answer) sends:
`unpack` accepts only plain values, numeric numpy arrays and scalars, tuples, dicts, and
`Opaque` stand-ins for anything else, and refuses the rest as `Broken`.  A message is a
4-byte big-endian length and that many bytes of JSON (`frame`); `Reader` cuts a byte
stream back into messages.
"""
import base64
import json
import struct

import numpy as np

LIMIT = 64 << 20            # the longest message either side accepts, in bytes
ITEMS = 100_000             # the longest list, tuple or dict packed
TEXT = 2000                 # the longest string packed, in characters
KINDS = "biufc"             # numpy dtype kinds that travel: bool, int, uint, float, complex


class Broken(Exception):
    """What arrived is not a message of this protocol."""


class Opaque:
    """An object of a type that does not travel: its type name and a short repr."""

    def __init__(self, type_name, text):
        self.type_name, self.text = str(type_name), str(text)

    def __repr__(self):
        return self.text

    def __eq__(self, other):
        return isinstance(other, Opaque) and (self.type_name, self.text) == (other.type_name, other.text)

    __hash__ = None


def _short(text, limit=TEXT):
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _opaque(v):
    try:
        text = repr(v)
    except BaseException:                   # an answer's __repr__ may raise anything
        text = "<unprintable>"
    return {"$": "obj", "type": _short(type(v).__name__, 100), "repr": _short(str(text), 200)}


def pack(v, depth=0):
    """v as a JSON-able tree (the sending side)."""
    if depth > 30:
        return _opaque(v)
    if v is None or isinstance(v, bool):
        return v
    if isinstance(v, (np.ndarray, np.generic)):
        a = np.asarray(v)
        if a.dtype.kind == "O":
            try:
                a = a.astype(float)
            except (TypeError, ValueError):
                return _opaque(v)
        if a.dtype.kind not in KINDS or a.dtype.fields is not None:
            return _opaque(v)
        a = a.astype(a.dtype.newbyteorder("="), order="C")
        return {"$": "nd" if isinstance(v, np.ndarray) else "np", "dtype": a.dtype.str,
                "shape": list(a.shape), "data": base64.b64encode(a.tobytes()).decode("ascii")}
    if isinstance(v, int):
        return int(v) if -2 ** 63 <= v < 2 ** 63 else _opaque(v)
    if isinstance(v, float):
        return float(v)
    if isinstance(v, str):
        return _short(str(v))
    if isinstance(v, (list, tuple)) and len(v) <= ITEMS:
        items = [pack(x, depth + 1) for x in v]
        return items if type(v) is list else {"$": "tuple", "items": items}
    if isinstance(v, dict) and len(v) <= ITEMS:
        return {"$": "dict", "items": [[pack(k, depth + 1), pack(x, depth + 1)] for k, x in v.items()]}
    return _opaque(v)


def _array(t):
    dtype = np.dtype(str(t["dtype"]))
    if dtype.kind not in KINDS or dtype.fields is not None or dtype.subdtype is not None:
        raise Broken(f"an array of dtype {dtype}")
    shape = t["shape"]
    if not (isinstance(shape, list) and all(type(n) is int and n >= 0 for n in shape)):
        raise Broken("an array with a bad shape")
    data = base64.b64decode(str(t["data"]), validate=True)
    if len(data) != int(np.prod(shape, dtype=np.int64)) * dtype.itemsize:
        raise Broken("an array whose bytes do not fill its shape")
    a = np.frombuffer(data, dtype).reshape(shape).copy()
    return a if t["$"] == "nd" else a[()]


def unpack(t, depth=0):
    """The value of the tree t (the receiving side); Broken for anything else."""
    if depth > 40:
        raise Broken("a value nested too deep")
    if t is None or isinstance(t, (bool, int, float, str)):
        return t
    if isinstance(t, list):
        return [unpack(x, depth + 1) for x in t]
    if not isinstance(t, dict):
        raise Broken(f"a {type(t).__name__}")
    kind = t.get("$")
    try:
        if kind in ("nd", "np"):
            return _array(t)
        if kind == "tuple":
            return tuple(unpack(x, depth + 1) for x in t["items"])
        if kind == "dict":
            return {unpack(k, depth + 1): unpack(x, depth + 1) for k, x in t["items"]}
        if kind == "obj":
            return Opaque(t["type"], t["repr"])
    except (KeyError, TypeError, ValueError) as exc:
        raise Broken(f"a malformed {kind}: {exc}") from None
    raise Broken(f"an unknown kind {kind!r}")


def frame(message):
    """The bytes of one message (any value pack takes)."""
    body = json.dumps(pack(message), separators=(",", ":")).encode()
    if len(body) > LIMIT:
        raise ValueError(f"a message of {len(body)} bytes is longer than the channel's {LIMIT}")
    return struct.pack(">I", len(body)) + body


class Reader:
    """Cuts received bytes into messages: feed(data), then take() until it gives None."""

    def __init__(self):
        self.buffer = bytearray()

    def feed(self, data):
        self.buffer += data

    def take(self):
        if len(self.buffer) < 4:
            return None
        size = struct.unpack(">I", bytes(self.buffer[:4]))[0]
        if size > LIMIT:
            raise Broken(f"a message of {size} bytes")
        if len(self.buffer) < 4 + size:
            return None
        body, self.buffer = bytes(self.buffer[4:4 + size]), self.buffer[4 + size:]
        try:
            tree = json.loads(body)
        except (ValueError, RecursionError) as exc:
            raise Broken(f"bytes that are not JSON ({exc})") from None
        try:
            return unpack(tree)
        except RecursionError:
            raise Broken("a value nested too deep") from None
