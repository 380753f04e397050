"""The child process of a check: `main(rfd, wfd)` reads requests on the pipe rfd, runs
them (exercises.checker.probes) and writes the answers on wfd, until the parent says
bye.  The parent starts it knowing nothing but the two pipes: no verdict goes through
here, only the values the answer's code gave."""
import fcntl
import os
import sys


def _move(fd):
    """fd moved to another, unpredictable number (the one given on the command line closed)."""
    new = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 100 + int.from_bytes(os.urandom(2), "big") % 900)
    os.close(fd)
    return new


def main(rfd, wfd):
    rfd, wfd = _move(rfd), _move(wfd)
    sys.argv[:] = ["-c"]
    from exercises.checker import probes, wire
    state, reader = probes.State(), wire.Reader()

    def send(message):
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except BaseException:
                pass
        data = memoryview(wire.frame(message))
        while data:
            data = data[os.write(wfd, data):]

    while True:
        message = reader.take()
        if message is None:
            chunk = os.read(rfd, 1 << 16)
            if not chunk:                       # the parent is gone
                os._exit(0)
            reader.feed(chunk)
            continue
        op, args = message["op"], message.get("args", {})
        if op == "bye":
            send({"ok": probes.touched(state)})
            os._exit(0)                         # no atexit handler or thread of the answer runs after this
        if op == "load":
            try:
                reply = {"ok": probes.load(state, **args)}
            except BaseException as exc:
                reply = {"raised": probes.describe(exc, state)}
        else:
            reply = probes.serve(state, op, args)
        try:
            send(reply)
        except (TypeError, ValueError) as exc:  # a value too large for the channel
            send({"raised": dict(kind="error", type=type(exc).__name__, text=str(exc), frame="", line=None,
                                 file=state.path)})
