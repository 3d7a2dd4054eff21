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
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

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


# FMI types of the values an instance reads and writes, by standard: (ctypes name in fmpy, numpy type, family)
_TYPES = {
    2: {
        "Real": ("fmi2Real", "<f8", "real"),
        "Integer": ("fmi2Integer", "<i4", "integer"),
        "Boolean": ("fmi2Boolean", "<i4", "boolean"),
    },
    3: {
        "Float64": ("fmi3Float64", "<f8", "real"),
        "Float32": ("fmi3Float32", "<f4", "real"),
        "Int64": ("fmi3Int64", "<i8", "integer"),
        "UInt64": ("fmi3UInt64", "<u8", "integer"),
        "Int32": ("fmi3Int32", "<i4", "integer"),
        "UInt32": ("fmi3UInt32", "<u4", "integer"),
        "Int16": ("fmi3Int16", "<i2", "integer"),
        "UInt16": ("fmi3UInt16", "<u2", "integer"),
        "Int8": ("fmi3Int8", "<i1", "integer"),
        "UInt8": ("fmi3UInt8", "<u1", "integer"),
        "Boolean": ("fmi3Boolean", "?", "boolean"),
    },
}


def _whole(x) -> int:
    """An Integer start value: a whole number (3 or 3.0), never a fraction cut short (int(1.7) is 1)."""
    if isinstance(x, float) and not x.is_integer():
        raise ValueError(f"{x!r} is not a whole number")
    if not isinstance(x, (int, float)):
        raise TypeError(f"{x!r} is not a number")
    return int(x)


def _truth(x) -> bool:
    """A Boolean start value: true or false, or 1 or 0 (bool(0.5) would be true)."""
    if isinstance(x, bool) or x in (0, 1):
        return bool(x)
    raise ValueError(f"{x!r} is neither true nor false (nor 1 or 0)")


_CAST = {"real": float, "integer": _whole, "boolean": _truth}  # start values, checked


class Instance:
    """An FMI 2.0 or 3.0 co-simulation FMU loaded from its file (unpacked once per process, see
    `unpacked`) and instantiated with logging on. The standard's differences stop here: the master
    asks for `prefix`, `value_types`, `size`, `ctype`, `do_step_extra` and the lifecycle methods."""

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
        if self.md.fmiVersion not in ("2.0", "3.0") or self.md.coSimulation is None:
            raise MasterError(
                f"{self.name}: {self.path} is not an FMI 2.0 or 3.0 co-simulation FMU "
                f"(fmiVersion {self.md.fmiVersion!r})"
            )
        self.version = int(self.md.fmiVersion[0])
        self.prefix = f"fmi{self.version}"
        self.vars = {v.name: v for v in self.md.modelVariables}
        try:
            unzipdir = unpacked(self.path)
        except Exception as exc:
            raise MasterError(f"{self.name}: cannot extract {self.path} ({exc})") from None
        self._instantiate(unzipdir, log_to)

    def _logger(self, log_to):
        def logger(status, message):
            text = f"[{status_name(status)}] {message.decode('utf-8', 'replace') if message else ''}"
            self.log.append(text)
            if log_to is not None:
                log_to(f"{self.name}: {text}")

        return logger

    def _instantiate(self, unzipdir: str, log_to) -> None:
        logger = self._logger(log_to)
        try:
            if self.version == 2:
                from fmpy.fmi2 import FMU2Slave

                self.fmu = FMU2Slave(
                    guid=self.md.guid,
                    unzipDirectory=unzipdir,
                    modelIdentifier=self.md.coSimulation.modelIdentifier,
                    instanceName=self.name,
                )
            else:
                from fmpy.fmi3 import FMU3Slave

                self.fmu = FMU3Slave(
                    guid=self.md.guid,
                    unzipDirectory=unzipdir,
                    modelIdentifier=self.md.coSimulation.modelIdentifier,
                    instanceName=self.name,
                )
        except Exception as exc:
            raise MasterError(f"{self.name}: cannot load the binary of {self.path} ({exc})") from None
        try:
            if self.version == 2:
                self._callbacks = _fmi2_callbacks(lambda env, name, status, category, message: logger(status, message))
                self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
            else:
                self.fmu.instantiate(
                    loggingOn=True, logMessage=lambda env, status, category, message: logger(status, message)
                )
        except Exception as exc:
            raise MasterError(self.failure(f"instantiate failed ({exc})")) from None
        self.instantiated = True

    # -- variables ----------------------------------------------------------------------
    def variable(self, name: str, causality: Iterable[str] | None = None):
        """The model variable `name` (MasterError naming the others if there is none, or of another causality)."""
        v = self.vars.get(name)
        if v is None:
            raise MasterError(
                f"{self.name} ({self.path.name}) has no variable {name!r}; it has: {', '.join(sorted(self.vars))}"
            )
        if causality is not None and v.causality not in causality:
            raise MasterError(f"{self.name}.{name} is a {v.causality}, expected {' or '.join(causality)}")
        return v

    def value_types(self) -> tuple[str, ...]:
        """The FMI types this instance's standard has, widest first (the row buffer stays aligned)."""
        return tuple(sorted(_TYPES[self.version], key=lambda t: -np.dtype(_TYPES[self.version][t][1]).itemsize))

    def family(self, vtype: str) -> str:
        """real, integer or boolean: what a value of vtype may be passed to."""
        return _TYPES[self.version][vtype][2]

    def numpy_type(self, vtype: str) -> str:
        return _TYPES[self.version][vtype][1]

    def ctype(self, vtype: str):
        """The ctypes type of a value of vtype (fmpy imported only when a run starts)."""
        module = __import__(f"fmpy.fmi{self.version}", fromlist=["x"])
        return getattr(module, _TYPES[self.version][vtype][0])

    def vr_type(self):
        return __import__(f"fmpy.fmi{self.version}", fromlist=["x"]).__dict__[f"fmi{self.version}ValueReference"]

    def size(self, name: str) -> int:
        """How many values variable `name` holds (1, or the product of an FMI 3.0 array's dimensions)."""
        dims = getattr(self.vars[name], "dimensions", None) or []
        n = 1
        for d in dims:
            if d.start is None:
                raise MasterError(
                    f"{self.name}.{name}: an array whose size a structural parameter gives is not supported"
                )
            n *= int(d.start)
        return n

    def labels(self, name: str) -> list[str]:
        """The column labels of variable `name`: itself, or NAME[1] .. NAME[n] for an array."""
        n = self.size(name)
        return [name] if not getattr(self.vars[name], "dimensions", None) else [f"{name}[{i}]" for i in range(1, n + 1)]

    def outputs(self, vtype: str) -> list[str]:
        """Names of the outputs of one FMI type, in model-description order."""
        return [v.name for v in self.md.modelVariables if v.causality == "output" and v.type == vtype]

    def raw(self, name: str):
        """The FMI C function itself (fmpy 0.3.x keeps them in `_functions`; its methods add a Python layer)."""
        functions = getattr(self.fmu, "_functions", None)
        return functions[name] if functions and name in functions else getattr(self.fmu, name)

    def do_step_extra(self) -> tuple:
        """The arguments of doStep after (instance, t, h): FMI 2.0 noSetFMUStatePriorToCurrentPoint;
        FMI 3.0 also its four output arguments (kept, read by no one)."""
        if self.version == 2:
            return (1,)
        from ctypes import byref

        from fmpy.fmi3 import fmi3Boolean, fmi3Float64

        self._step_outputs = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        return (True, *map(byref, self._step_outputs))

    def set_start(self, name: str, value) -> None:
        """Set a start value of a parameter or input, by its FMI type (an FMI 3.0 array takes a list)."""
        v = self.variable(name, ("parameter", "input"))
        if v.type not in _TYPES[self.version]:
            raise MasterError(f"{self.name}.{name}: type {v.type} not supported as a start value")
        cast = _CAST[self.family(v.type)]
        n = self.size(name)
        values = value if isinstance(value, (list, tuple)) else [value]
        try:
            if len(values) != n:
                raise ValueError(f"{len(values)} value(s) for {n}")
            getattr(self.fmu, f"set{v.type}")([v.valueReference], [cast(x) for x in values])
        except (TypeError, ValueError, OverflowError) as exc:
            raise MasterError(f"{self.name}.{name} = {value!r}: not a {v.type} value ({exc})") from None

    # -- lifecycle ----------------------------------------------------------------------
    def enter_initialization(self, start_time: float, stop_time: float) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)

    def exit_initialization(self) -> None:
        self.fmu.exitInitializationMode()

    @property
    def can_serialize(self) -> bool:
        return bool(self.md.coSimulation.canSerializeFMUstate)

    def serialized_state(self) -> bytes:
        if self.version == 2:
            state = self.fmu.getFMUstate()
            data = bytes(self.fmu.serializeFMUstate(state))
            self.fmu.freeFMUstate(state)
        else:
            state = self.fmu.getFMUState()
            data = bytes(self.fmu.serializeFMUState(state))
            self.fmu.freeFMUState(state)
        return data

    def restore_state(self, data: bytes) -> None:
        if self.version == 2:
            state = self.fmu.deSerializeFMUstate(data)
            self.fmu.setFMUstate(state)
            self.fmu.freeFMUstate(state)
        else:
            state = self.fmu.deserializeFMUState(data)
            self.fmu.setFMUState(state)
            self.fmu.freeFMUState(state)

    def failure(self, what: str) -> str:
        """One line naming the instance and what failed, the first error the FMU logged (often the
        cause, e.g. a call with the wrong type long before), then the last lines of its log."""
        first_error = next((line for line in self.log if line.startswith(("[Error]", "[Fatal]"))), None)
        log = "".join(f"\n    {line}" for line in self.log[-20:])
        return (
            f"{self.name} ({self.path.name}): {what}"
            + (f"\n  first error logged by the FMU: {first_error}" if first_error else "")
            + (f"\n  FMU log:{log}" if log else "")
        )

    def fail(self, function: str, status: int, t: float) -> None:
        """Raise the MasterError of a failed FMI call at time t."""
        if status >= 4:
            self.fatal = True
        raise MasterError(self.failure(f"{function} returned {status_name(status)} at t = {t:.9g} s"))

    def free(self) -> None:
        """terminate and freeInstance (not after a Fatal status: the FMU may not survive further calls)."""
        if self.fmu is None or not self.instantiated or self.fatal:
            return
        for call in (self.fmu.terminate, self.fmu.freeInstance):
            try:
                call()
            except Exception:
                pass
        self.instantiated = False


def _fmi2_callbacks(logger):
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks
