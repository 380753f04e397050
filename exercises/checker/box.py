"""The parent's side of a check in a child process: `Held` keeps the checker's own stdin,
stdout and stderr out of the answer's reach meanwhile, `Child` starts the process that
runs the answer, talks to it, and ends it with everything it started.

The child gets two pipes and nothing else of the checker's: no verdict goes through it,
it only answers requests (exercises.checker.child).  Its own stdout and stderr come back
here, to be shown apart from the verdict.  Linux: the checker is made a subreaper, so a
process the answer left behind (even in a session of its own) comes back to it and is
ended; /proc tells which processes those are.
"""
import ctypes
import os
import select
import signal
import socket
import subprocess
import sys
import time

from exercises.checker import shared, wire
from exercises.checker.common import Answer

KEEP = 64 << 10                      # bytes of the answer's output (and of intruders') kept
PR_SET_CHILD_SUBREAPER = 36


class Late(Exception):
    """The time limit passed."""


class Gone(Exception):
    """The child ended before the check did."""


def _subreaper(on):
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, int(on), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def processes():
    """{pid: (state, ppid, pgid)} of every process (empty without /proc)."""
    out = {}
    try:
        names = os.listdir("/proc")
    except OSError:
        return out
    for name in names:
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat", "rb") as fh:
                    text = fh.read().decode(errors="replace")
                rest = text[text.rfind(")") + 2:].split()
                out[int(name)] = (rest[0], int(rest[1]), int(rest[2]))
            except (OSError, IndexError, ValueError):
                continue
    return out


class Held:
    """While open: fd 0 reads /dev/null and fds 1 and 2 write to a pipe whose content
    (`intruded`) is what was written there meanwhile, through /proc/PID/fd or otherwise;
    the original three travel in a socket, which /proc cannot open."""

    def __enter__(self):
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        self.filled = []                       # a closed 0, 1 or 2 gets /dev/null meanwhile
        for fd in (0, 1, 2):
            try:
                os.fstat(fd)
            except OSError:
                self.filled.append(os.open(os.devnull, os.O_RDWR))
        self.read, write = os.pipe()
        os.set_blocking(self.read, False)
        self.kept, self.saved, self.intruded = socket.socketpair(), None, bytearray()
        try:
            socket.send_fds(self.kept[0], [b"fds"], [0, 1, 2])
        except (OSError, AttributeError):
            self.saved = [os.dup(fd) for fd in (0, 1, 2)]
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(write, 1)
        os.dup2(write, 2)
        os.close(null)
        os.close(write)
        return self

    def drain(self):
        try:
            while len(self.intruded) < KEEP:
                chunk = os.read(self.read, 1 << 16)
                if not chunk:
                    break
                self.intruded += chunk
        except BlockingIOError:
            pass

    def __exit__(self, *exc):
        quiet = {signal.SIGINT, signal.SIGTERM}          # no Ctrl-C between the originals' return
        old = signal.pthread_sigmask(signal.SIG_BLOCK, quiet)
        try:
            if self.saved is None:
                _, fds, _, _ = socket.recv_fds(self.kept[1], 16, 3)
            else:
                fds = self.saved
            for fd, original in zip((0, 1, 2), fds):
                os.dup2(original, fd)
                os.close(original)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        for s in self.kept:
            s.close()
        for fd in self.filled:
            os.close(fd)
        self.drain()
        os.close(self.read)
        return False


class Child(Answer):
    """The child process of one check, with `timeout` seconds from start() for the whole
    check; ask(op, args) sends a request and waits for its reply."""

    def __init__(self, timeout, held=None):
        self.deadline, self.held = time.monotonic() + timeout, held
        self.output, self.leftovers, self.touched, self.proc = {1: bytearray(), 2: bytearray()}, [], [], None
        self.reached = False                 # the answer reached into the checker at its import (said then)

    def start(self):
        self.subreaper = _subreaper(True)
        me = os.getpid()
        self.before = {pid for pid, (_, ppid, _) in processes().items() if ppid == me}
        req_r, self.req = os.pipe()
        self.resp, resp_w = os.pipe()
        code = (f"import sys; sys.path.insert(0, {shared.ROOT!r}); from exercises.checker import child; "
                f"child.main({req_r}, {resp_w})")
        try:
            self.proc = subprocess.Popen([sys.executable, "-B", "-c", code], stdin=subprocess.DEVNULL,
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                         pass_fds=(req_r, resp_w), start_new_session=True)
        finally:
            os.close(req_r)
            os.close(resp_w)
        self.streams = {self.proc.stdout.fileno(): 1, self.proc.stderr.fileno(): 2}
        for fd in (self.req, self.resp, *self.streams):
            os.set_blocking(fd, False)
        self.reader = wire.Reader()

    def _read(self, fd):
        """Take one chunk from fd; False when there was none (nothing yet, or the end)."""
        try:
            chunk = os.read(fd, 1 << 16)
        except BlockingIOError:
            return False
        if fd == self.resp:
            if not chunk:
                raise Gone()
            self.reader.feed(chunk)
        elif self.held is not None and fd == self.held.read:
            self.held.intruded += chunk[:max(0, KEEP - len(self.held.intruded))]
        elif not chunk:
            del self.streams[fd]
            return False
        else:
            kept = self.output[self.streams[fd]]
            kept += chunk[:max(0, KEEP - len(kept))]
        return bool(chunk)

    def request(self, op, args, deadline=None):
        deadline = deadline or self.deadline
        data = memoryview(wire.frame({"op": op, "args": args}))
        while True:
            if not data:
                message = self.reader.take()
                if message is not None:
                    return message
            left = deadline - time.monotonic()
            if left <= 0:
                raise Late()
            watch = [self.resp, *self.streams] + ([self.held.read] if self.held else [])
            readable, writable, _ = select.select(watch, [self.req] if data else [], [], left)
            if writable:
                try:
                    data = data[os.write(self.req, data):]
                except BlockingIOError:
                    pass
                except BrokenPipeError:
                    raise Gone() from None
            for fd in readable:
                self._read(fd)

    def finish(self):
        """Say bye; then note whatever the answer left running (ended in stop())."""
        reply = self.request("bye", {}, min(self.deadline, time.monotonic() + 5.0) + 2.0)
        self.touched = list(reply.get("ok", [])) if isinstance(reply, dict) else []
        end = time.monotonic() + 2.0
        while time.monotonic() < end and self._running():
            time.sleep(0.01)
        me, pid = os.getpid(), self.proc.pid
        self.leftovers = sorted(p for p, (state, ppid, pgid) in processes().items()
                                if p != pid and state not in "ZX" and
                                (pgid == pid or (ppid == me and p not in self.before)))

    def _running(self):
        """Whether the child still runs; where waitid is, without reaping it (its group
        stays this process's to end)."""
        if not hasattr(os, "waitid"):
            return self.proc.poll() is None
        try:
            return os.waitid(os.P_PID, self.proc.pid, os.WEXITED | os.WNOWAIT | os.WNOHANG) is None
        except ChildProcessError:
            return False

    def stop(self):
        """End the child's process group and every process of the answer's that came back to
        this one; close the pipes."""
        if self.proc is None:
            return
        me, pid = os.getpid(), self.proc.pid
        for _ in range(20):
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                pass
            strays = {p: ppid for p, (state, ppid, pgid) in processes().items() if p != pid and
                      (pgid == pid or (ppid == me and p not in self.before))}
            for p, ppid in strays.items():
                try:
                    os.kill(p, signal.SIGKILL)
                    if ppid == me:                  # came back to this process: reap it
                        os.waitpid(p, 0)
                except (OSError, ChildProcessError):
                    pass
            if self.proc.returncode is None:
                self.proc.wait()
            if not strays:
                break
            time.sleep(0.01)
        for fd in list(self.streams):                # what the answer printed last
            while fd in self.streams and self._read(fd):
                pass
        for f in (self.proc.stdout, self.proc.stderr):
            f.close()
        for fd in (self.req, self.resp):
            os.close(fd)
        if self.subreaper:
            _subreaper(False)
