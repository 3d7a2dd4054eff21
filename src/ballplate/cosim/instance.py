"""One loaded, instantiated FMU (fmpy): its variables by name, its log, its raw FMI functions.

Each FMU file is unpacked once per process, into a folder named after its content, and every run
instantiates it from there. FMU binaries are often never unloaded (glibc keeps a library with
GNU_UNIQUE symbols, like pythonfmu's, for good): unpacked anew for every run, each run would map
another copy of them, and a process running many runs (a sweep's worker) would grow by that much
every time. The folders are removed when the process exits.
"""
from __future__ import annotations

import atexit
import hashlib
import shutil
import tempfile
from pathlib import Path
from typing import Callable, Iterable

from .system import Component, MasterError

_UNPACKED: dict[str, str] = {}  # SHA-256 of an FMU file -> the folder it is unpacked in
_ROOT: list[Path] = []  # the process's folder of unpacked FMUs, made on first use


def unpacked(path: Path) -> str:
    """The folder in which the FMU file at path is unpacked (once per content and process)."""
    from fmpy import extract

    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    folder = _UNPACKED.get(digest)
    if folder is None or not Path(folder).is_dir():
        if not _ROOT:
            _ROOT.append(Path(tempfile.mkdtemp(prefix="ballplate_fmus_")))
            atexit.register(shutil.rmtree, _ROOT[0], True)
        folder = extract(str(path), unzipdir=str(_ROOT[0] / digest[:32]))
        _UNPACKED[digest] = folder
    return folder

STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


def status_name(status: int) -> str:
    return STATUS[status] if 0 <= status < len(STATUS) else str(status)


class Instance:
    """An FMU loaded from its file (unpacked once per process, see `unpacked`) and instantiated with logging on."""

    def __init__(self, comp: Component, log_to: Callable[[str], None] | None):
        from fmpy import read_model_description

        self.name = comp.name
        self.path = Path(comp.fmu)
        self.log: list[str] = []
        self.fmu = None
        self.instantiated = False
        self.fatal = False
        if not self.path.is_file():
            raise MasterError(f"{self.name}: FMU file {self.path} does not exist")
        try:
            self.md = read_model_description(str(self.path))
        except Exception as exc:
            raise MasterError(f"{self.name}: {self.path} is not a readable FMU ({exc})") from None
        if self.md.fmiVersion != "2.0" or self.md.coSimulation is None:
            raise MasterError(f"{self.name}: {self.path} is not an FMI 2.0 co-simulation FMU "
                              f"(fmiVersion {self.md.fmiVersion!r})")
        self.vars = {v.name: v for v in self.md.modelVariables}
        try:
            unzipdir = unpacked(self.path)
        except Exception as exc:
            raise MasterError(f"{self.name}: cannot extract {self.path} ({exc})") from None
        self._callbacks = self._make_callbacks(log_to)
        self._instantiate(unzipdir)

    def _make_callbacks(self, log_to):
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)

        def logger(env, instance_name, status, category, message):
            text = f"[{status_name(status)}] {message.decode('utf-8', 'replace')}"
            self.log.append(text)
            if log_to is not None:
                log_to(f"{self.name}: {text}")

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        return callbacks

    def _instantiate(self, unzipdir: str) -> None:
        from fmpy.fmi2 import FMU2Slave

        try:
            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                                 modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        except Exception as exc:
            raise MasterError(f"{self.name}: cannot load the binary of {self.path} ({exc})") from None
        try:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:
            raise MasterError(self.failure(f"instantiate failed ({exc})")) from None
        self.instantiated = True

    def variable(self, name: str, causality: Iterable[str] | None = None):
        """The model variable `name` (MasterError naming the others if there is none, or of another causality)."""
        v = self.vars.get(name)
        if v is None:
            raise MasterError(f"{self.name} ({self.path.name}) has no variable {name!r}; it has: {', '.join(sorted(self.vars))}")
        if causality is not None and v.causality not in causality:
            raise MasterError(f"{self.name}.{name} is a {v.causality}, expected {' or '.join(causality)}")
        return v

    def outputs(self, vtype: str) -> list[str]:
        """Names of the outputs of one FMI type, in model-description order."""
        return [v.name for v in self.md.modelVariables if v.causality == "output" and v.type == vtype]

    def raw(self, name: str):
        """The FMI C function itself (fmpy 0.3.x keeps them in `_functions`; its methods add a Python layer)."""
        functions = getattr(self.fmu, "_functions", None)
        return functions[name] if functions and name in functions else getattr(self.fmu, name)

    def set_start(self, name: str, value) -> None:
        """Set a start value of a parameter or input, by its FMI type."""
        v = self.variable(name, ("parameter", "input"))
        setter = {"Real": (self.fmu.setReal, float), "Integer": (self.fmu.setInteger, int),
                  "Boolean": (self.fmu.setBoolean, bool)}.get(v.type)
        if setter is None:
            raise MasterError(f"{self.name}.{name}: type {v.type} not supported as a start value")
        try:
            setter[0]([v.valueReference], [setter[1](value)])
        except (TypeError, ValueError) as exc:
            raise MasterError(f"{self.name}.{name} = {value!r}: not a {v.type} value ({exc})") from None

    def failure(self, what: str) -> str:
        """One line naming the instance and what failed, the first error the FMU logged (often the
        cause, e.g. a call with the wrong type long before), then the last lines of its log."""
        first_error = next((line for line in self.log if line.startswith(("[Error]", "[Fatal]"))), None)
        log = "".join(f"\n    {line}" for line in self.log[-20:])
        return (f"{self.name} ({self.path.name}): {what}"
                + (f"\n  first error logged by the FMU: {first_error}" if first_error else "")
                + (f"\n  FMU log:{log}" if log else ""))

    def fail(self, function: str, status: int, t: float) -> None:
        """Raise the MasterError of a failed FMI call at time t."""
        if status >= 4:
            self.fatal = True
        raise MasterError(self.failure(f"{function} returned {status_name(status)} at t = {t:.9g} s"))

    def free(self) -> None:
        """terminate and freeInstance (not after fmi2Fatal: the FMU may not survive further calls)."""
        if self.fmu is None or not self.instantiated or self.fatal:
            return
        for call in (self.fmu.terminate, self.fmu.freeInstance):
            try:
                call()
            except Exception:
                pass
        self.instantiated = False
