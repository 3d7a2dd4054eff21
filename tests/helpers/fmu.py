"""Loading the built FMUs the way a user does (fmpy FMU2Slave), for the per-FMU tests."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

_extracted: dict[str, str] = {}


class Slave:
    """An instantiated, initialised FMU with its variables by name."""

    def __init__(self, fmu: str, instance_name: str = "instance", start: dict | None = None, h: float = 1e-3,
                 logging: bool = False, logger=None):
        """logger: called with (status, message) for every message the FMU logs (else fmpy prints them)."""
        self.md = read_model_description(fmu)
        if fmu not in _extracted:
            _extracted[fmu] = extract(fmu)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=_extracted[fmu],
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        self._callbacks = _callbacks(logger) if logger else None
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging)
        self.t = 0.0
        self.h = h
        self.initialise(start)

    def initialise(self, start=None):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if start:
            self.set(**start)
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def vr(self, name):
        return self.vars[name].valueReference

    def set(self, **values):
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [value])
            elif v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [value])
            else:
                self.fmu.setBoolean([v.valueReference], [value])

    def get(self, *names):
        out = []
        for name in names:
            v = self.vars[name]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Boolean": self.fmu.getBoolean}[v.type]
            out.append(getter([v.valueReference])[0])
        return out if len(out) > 1 else out[0]

    def step(self, h=None):
        h = self.h if h is None else h
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _callbacks(logger):
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message:
                                       logger((status, message.decode("utf-8", "replace"))))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def replay_from_state(slave: Slave, fmu: str, run_on) -> tuple:
    """run_on(slave) from the slave's state now, again after restoring that state, and on a fresh
    instance restored from its serialized form: the three results."""
    saved, t = slave.fmu.getFMUstate(), slave.t
    serialized = slave.fmu.serializeFMUstate(saved)
    first = run_on(slave)
    slave.fmu.setFMUstate(saved)
    slave.t = t
    again = run_on(slave)
    other = Slave(fmu, instance_name="other")
    try:
        other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(serialized))
        other.t = t
        restored = run_on(other)
    finally:
        slave.fmu.freeFMUstate(saved)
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


def run_script(name: str, *args: str, timeout: float = 120.0, python_flags: tuple[str, ...] = (),
               cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run tests/scripts/NAME in a fresh interpreter with args; stdout and stderr captured."""
    return subprocess.run([sys.executable, *python_flags, str(SCRIPTS / name), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)
