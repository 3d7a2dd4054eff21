"""A guard against pythonfmu 0.7.0's use-after-free at process exit (Linux), installed by every
ballplate FMU.

pythonfmu's export library keeps its interpreter state in a namespace-scope
`std::shared_ptr<PyState> pyState`. At process exit the C++ runtime destroys that shared_ptr
(an exit handler) and only then runs the library's destructor function, which calls
`finalizePythonInterpreter()` and so assigns `pyState = nullptr` on the destroyed object: the
control block is released a second time (valgrind: invalid read in finalizePythonInterpreter;
glibc sometimes aborts with "corrupted double-linked list").

The guard calls the exported `finalizePythonInterpreter()` once from a Python exit hook, that is
while the host's interpreter finalises, before the C exit handlers run. The shared_ptr is then
empty when it is destroyed, and the later reset touches nothing. The hook acts only when Python
is finalised on the process's main thread (a Python host). When pythonfmu itself initialised
Python (a host not written in Python), Python is finalised on pythonfmu's own thread from inside
that shared_ptr's destructor, and calling back into it there would be re-entrant: the hook then
does nothing (see the README for what such a host should do).
"""
from __future__ import annotations

import atexit
import ctypes
import os
import sys
import threading
from pathlib import Path

_guarded: dict[str, object] = {}  # library path -> its finalizePythonInterpreter


def library_path(resources: str | None, model_identifier: str) -> Path | None:
    """The FMU's linux64 binary next to its resources folder, if there is one."""
    if not resources or not sys.platform.startswith("linux"):
        return None
    path = Path(resources).parent / "binaries" / "linux64" / f"{model_identifier}.so"
    return path if path.is_file() else None


def install(resources: str | None, model_identifier: str) -> bool:
    """Register the exit hook for this FMU's binary (once per binary). True if it is registered."""
    path = library_path(resources, model_identifier)
    if path is None:
        return False
    key = str(path.resolve())
    if key in _guarded:
        return True
    try:
        # bound now: a host may delete the extracted FMU before exit; the handle keeps the library loaded
        finalize = ctypes.CDLL(key).finalizePythonInterpreter
    except (OSError, AttributeError):
        return False
    finalize.restype, finalize.argtypes = None, []
    _guarded[key] = finalize
    atexit.register(_finalize, key)
    return True


def _finalize(key: str) -> None:
    if threading.get_native_id() != os.getpid():  # not the main thread: pythonfmu owns this interpreter
        return
    finalize = _guarded.pop(key, None)
    if finalize is not None:
        finalize()
