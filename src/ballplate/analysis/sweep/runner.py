"""Sweep runs in a child process of their worker, each within a wall-time limit.

A run that never returns (a planner loop that does not end, an FMU that blocks in a call) cannot be
stopped from inside its own process: pythonfmu holds the interpreter in every call, and a Dask
task runs on a worker thread, which no signal reaches. So a worker runs its runs in a child process,
kept from one run to the next; past the limit the child is killed (SIGKILL) and the next run starts
a new one. The worker itself stays usable.

The child reports, while a run goes on, how far it has got (simulated time) and the run's metrics
so far, so that a run that timed out is a row with the state it reached. Messages are pickled and
length-prefixed on the child's stdin and stdout (its Python stdout goes to stderr). A plain
subprocess, not multiprocessing: Dask workers are daemon processes, which may not start
multiprocessing children.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

_HEADER = struct.Struct("<Q")


def _send(fd: int, message: Any) -> None:
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        view = view[os.write(fd, view) :]


def _read_exactly(fd: int, n: int, deadline: float | None) -> bytes | None:
    """n bytes from fd, or None when the deadline passes first; EOFError when the other side is gone."""
    chunks, got = [], 0
    while got < n:
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                return None
        chunk = os.read(fd, n - got)
        if not chunk:
            raise EOFError("the run's process ended")
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _receive(fd: int, deadline: float | None) -> Any:
    """The next message, or TimeoutError when the deadline passes first (a part read is then lost)."""
    header = _read_exactly(fd, _HEADER.size, deadline)
    if header is None:
        raise TimeoutError
    body = _read_exactly(fd, _HEADER.unpack(header)[0], deadline)
    if body is None:
        raise TimeoutError
    return pickle.loads(body)


class Runner:
    """A child process that runs jobs, `fn(*args, report)` one at a time, each within a wall-time limit.

    The child is replaced after `jobs_per_child` jobs: pythonfmu leaks about 2 kB in every
    instantiation (strings in its class lookup), about 4 kB a run of two FMUs, which a new child
    returns (`ballplate bench --sweep-runs 1000` shows it)."""

    def __init__(self, jobs_per_child: int = 2000) -> None:
        self._proc: subprocess.Popen | None = None
        self.jobs_per_child = jobs_per_child
        self._jobs = 0

    def _start(self) -> subprocess.Popen:
        # the child imports what its worker can (the worker's sys.path), and is not in the worker's
        # process group: a signal to the worker's group (Ctrl-C) stays the worker's
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        proc = subprocess.Popen(
            [sys.executable, "-m", __name__],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
            start_new_session=True,
        )
        self._proc = proc
        return proc

    def run(self, fn: Callable, args: tuple, timeout: float) -> tuple[str, Any]:
        """("done", fn's result), ("failed", what it raised), ("timeout", the last report), or ("died",
        the last report) when the child ended by itself (killed from outside, out of memory)."""
        if self._jobs >= self.jobs_per_child:
            self.stop()
        proc = self._proc if self._proc is not None and self._proc.poll() is None else self._start()
        self._jobs += 1
        last = None
        try:
            _send(proc.stdin.fileno(), (fn, args))
            deadline = time.monotonic() + timeout
            while True:
                kind, payload = _receive(proc.stdout.fileno(), deadline)
                if kind != "report":
                    return kind, payload
                last = payload
        except TimeoutError:
            self.stop()
            return "timeout", last
        except (EOFError, OSError):
            self.stop()
            return "died", last

    def stop(self) -> None:
        """Kill the child (if any); the next run starts a new one."""
        if self._proc is not None:
            if self._proc.poll() is None:
                self._proc.send_signal(signal.SIGKILL)
            self._proc.wait()
            self._proc = None
        self._jobs = 0

    @property
    def pid(self) -> int | None:
        return self._proc.pid if self._proc is not None and self._proc.poll() is None else None


def _orphan_watch(parent: int) -> None:
    """End this child if its worker is gone (killed, say) while a run here never returns."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def _serve() -> None:
    """The child: run each job it is sent, reporting as the job asks, until its stdin closes."""
    import threading

    threading.Thread(target=_orphan_watch, args=(os.getppid(),), daemon=True).start()
    out = os.dup(1)
    os.dup2(2, 1)  # anything printed goes to stderr, not into the messages
    sys.stdout = sys.stderr
    source = sys.stdin.fileno()

    def report(payload: Any) -> None:
        _send(out, ("report", payload))

    while True:
        try:
            fn, args = _receive(source, None)
            result = ("done", fn(*args, report))
        except EOFError:
            return
        except BaseException as exc:  # the job's own failures (or one it cannot load) are its business
            result = ("failed", f"{type(exc).__name__}: {exc}")
        _send(out, result)


if __name__ == "__main__":
    _serve()
