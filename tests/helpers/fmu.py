"""Loading the built FMUs the way a user does (fmpy FMU2Slave), for the per-FMU tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

_extracted: dict[str, str] = {}


class Slave:
    """An instantiated, initialised FMU (FMI 2.0 or 3.0) with its variables by name."""

    def __init__(
        self,
        fmu: str,
        instance_name: str = "instance",
        start: dict | None = None,
        h: float = 1e-3,
        logging: bool = False,
        logger=None,
        start_time: float = 0.0,
    ):
        """logger: called with (status, message) for every message the FMU logs (else fmpy prints them)."""
        self.md = read_model_description(fmu)
        self.version = int(self.md.fmiVersion[0])
        if fmu not in _extracted:
            _extracted[fmu] = extract(fmu)
        self.vars = {v.name: v for v in self.md.modelVariables}
        cls = FMU2Slave if self.version == 2 else FMU3Slave
        self.fmu = cls(
            guid=self.md.guid,
            unzipDirectory=_extracted[fmu],
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        if self.version == 2:
            self._callbacks = _callbacks(logger) if logger else None
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging)
        else:
            self.fmu.instantiate(
                loggingOn=logging,
                logMessage=(lambda env, status, category, message: logger((status, message.decode("utf-8", "replace"))))
                if logger
                else None,
            )
        self.t = start_time
        self.h = h
        self.initialise(start)

    def initialise(self, start=None):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=self.t)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=self.t)
        if start:
            self.set(**start)
        self.fmu.exitInitializationMode()

    def vr(self, name):
        return self.vars[name].valueReference

    def size(self, name):
        dims = getattr(self.vars[name], "dimensions", None) or []
        return int(np.prod([int(d.start) for d in dims])) if dims else 1

    def set(self, **values):
        for name, value in values.items():
            v = self.vars[name]
            kind = {"Real": "Real", "Integer": "Integer"}.get(v.type, v.type)
            cast = float if kind in ("Real", "Float64") else bool if kind == "Boolean" else int
            getattr(self.fmu, f"set{kind}")([v.valueReference], [cast(x) for x in np.ravel([value])])

    def get(self, *names):
        out = []
        for name in names:
            v = self.vars[name]
            getter = getattr(self.fmu, f"get{v.type}")
            values = getter([v.valueReference]) if self.version == 2 else getter([v.valueReference], self.size(name))
            out.append(values[0] if self.size(name) == 1 else list(values))
        return out if len(out) > 1 else out[0]

    def step(self, h=None):
        h = self.h if h is None else h
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def get_state(self):
        return self.fmu.getFMUstate() if self.version == 2 else self.fmu.getFMUState()

    def set_state(self, state):
        return self.fmu.setFMUstate(state) if self.version == 2 else self.fmu.setFMUState(state)

    def free_state(self, state):
        return self.fmu.freeFMUstate(state) if self.version == 2 else self.fmu.freeFMUState(state)

    def serialize(self, state):
        return self.fmu.serializeFMUstate(state) if self.version == 2 else self.fmu.serializeFMUState(state)

    def deserialize(self, data):
        return self.fmu.deSerializeFMUstate(data) if self.version == 2 else self.fmu.deserializeFMUState(data)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _callbacks(logger):
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(
        lambda env, name, status, category, message: logger((status, message.decode("utf-8", "replace")))
    )
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def replay_from_state(slave: Slave, fmu: str, run_on) -> tuple:
    """run_on(slave) from the slave's state now, again after restoring that state, and on a fresh
    instance restored from its serialized form: the three results."""
    saved, t = slave.get_state(), slave.t
    serialized = slave.serialize(saved)
    first = run_on(slave)
    slave.set_state(saved)
    slave.t = t
    again = run_on(slave)
    other = Slave(fmu, instance_name="other")
    try:
        other.set_state(other.deserialize(serialized))
        other.t = t
        restored = run_on(other)
    finally:
        slave.free_state(saved)
        other.close()
    return first, again, restored


def try_step(slave: Slave):
    """'ok', or the fmi2Status number of a failed doStep."""
    from fmpy.fmi1 import FMICallException

    try:
        slave.step()
        return "ok"
    except FMICallException as e:
        return e.status


SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def run_script(
    name: str, *args: str, timeout: float = 120.0, python_flags: tuple[str, ...] = (), cwd: Path | None = None
) -> subprocess.CompletedProcess:
    """Run tests/scripts/NAME in a fresh interpreter with args; stdout and stderr captured."""
    return subprocess.run(
        [sys.executable, *python_flags, str(SCRIPTS / name), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
    )


def compile_c_host(name: str, dest: Path) -> Path:
    """tests/scripts/NAME.c (c_host, c_host3; with c_host_common.h and the FMI standard's headers the
    loader has) compiled warning-free into dest/NAME; skips the test without a C compiler."""
    import shutil

    import pytest

    from ballplate.fmu.native import FMI_HEADERS

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler for the C host")
    exe = Path(dest) / name
    subprocess.run(
        [
            cc,
            "-std=c11",
            "-O1",
            "-Wall",
            "-Wextra",
            "-Werror",
            f"-I{FMI_HEADERS}",
            "-o",
            str(exe),
            str(SCRIPTS / f"{name}.c"),
            "-ldl",
            "-lm",
            "-lpthread",
        ],
        check=True,
    )
    return exe
