"""Scripted sequences of FMI 2.0 calls on a fresh instance of an FMU, with what each call answered
and what the FMU logged: the same script on two FMUs of one model gives the same record when they
behave alike (the native FMU and its pythonfmu twin)."""

from __future__ import annotations

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from helpers.fmu import _callbacks

STEP = 1e-3
_extracted: dict[str, str] = {}


def init() -> list[tuple]:
    """setupExperiment(start 0) and enterInitializationMode."""
    return [("init",)]


def with_parameters(**values) -> list[tuple]:
    """Initialise with these start values, then one step."""
    return [*init(), *(("set", name, value) for name, value in values.items()), ("exit",), ("step",)]


class Script:
    """One fresh instance (logging on, instance name "inst") running a list of operations:
    ("init",), ("exit",), ("set", NAME, VALUE), ("get", NAME), ("step", [H, [T]]) (T default where the
    last step ended), ("steps", N) (N steps of STEP until one is refused), ("raw", METHOD, *ARGS) (an
    fmpy FMU2Slave method), and FMU states kept by the script: ("save",) (getFMUstate, overwriting the
    saved one), ("restore",) (setFMUstate of it), ("serialize",) (its bytes kept), ("deserialize",)
    (a new state from the kept bytes, then setFMUstate of it), ("corrupt", OFFSET) (the kept bytes'
    byte at OFFSET inverted, from the end if negative), ("truncate", K) (their last K bytes dropped); a
    state's answer is ("ok",) or the status, and a state taken (no error logged) puts the script's
    time back to the saved one."""

    def __init__(self, fmu: str):
        self.md = read_model_description(fmu)
        if fmu not in _extracted:
            _extracted[fmu] = extract(fmu)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log: list[tuple[int, str]] = []
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=_extracted[fmu],
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="inst",
        )
        self._callbacks = _callbacks(self.log.append)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.t = 0.0
        self.state, self.state_t = None, 0.0
        self.serialized, self.serialized_t = b"", 0.0

    def call(self, method: str, *args):
        """("ok", the answer's repr) or ("status", the fmi2Status of a call that did not return OK)."""
        try:
            answer = getattr(self.fmu, method)(*args)
        except FMICallException as exc:
            return ("status", exc.status)
        return ("ok", repr(list(answer)) if isinstance(answer, list) else repr(answer))

    def do(self, op: tuple):
        kind, *args = op
        if kind == "init":
            return (self.call("setupExperiment", None, 0.0), self.call("enterInitializationMode"))
        if kind == "exit":
            return self.call("exitInitializationMode")
        if kind in ("set", "get"):
            v = self.vars[args[0]]
            return self.call(f"{kind}{v.type}", [v.valueReference], *([[args[1]]] if kind == "set" else []))
        if kind == "step":
            h = args[0] if args else STEP
            t = args[1] if len(args) > 1 else self.t
            answer = self.call("doStep", t, h)
            if answer[0] == "ok":
                self.t = t + h
            return answer
        if kind == "steps":
            for _ in range(args[0]):
                answer = self.call("doStep", self.t, STEP)
                if answer[0] != "ok":
                    return (repr(self.t), answer)
                self.t += STEP
            return "all ok"
        if kind == "raw":
            return self.call(*args)
        if kind in ("save", "restore", "serialize", "deserialize", "corrupt", "truncate"):
            return self._state_op(kind, *args)
        raise ValueError(f"no such operation {kind!r}")

    def _state_op(self, kind: str, *args):
        try:
            if kind == "save":
                self.state, self.state_t = self.fmu.getFMUstate() if self.state is None else self._get_over(), self.t
            elif kind == "restore":
                self._taken(self.fmu.setFMUstate, self.state, self.state_t)
            elif kind == "serialize":
                self.serialized, self.serialized_t = bytes(self.fmu.serializeFMUstate(self.state)), self.state_t
            elif kind == "deserialize":
                state = self.fmu.deSerializeFMUstate(self.serialized)
                try:
                    self._taken(self.fmu.setFMUstate, state, self.serialized_t)
                finally:
                    self.fmu.freeFMUstate(state)
            elif kind == "corrupt":
                (offset,) = args
                b = bytearray(self.serialized)
                b[offset] ^= 0xFF
                self.serialized = bytes(b)
            else:
                self.serialized = self.serialized[: -args[0]]
        except FMICallException as exc:
            return ("status", exc.status)
        return ("ok",)

    def _taken(self, set_state, state, t: float) -> None:
        """set_state(state); the script's time t unless the FMU logged an error (the state not taken)."""
        before = len(self.log)
        set_state(state)
        if all(status < 3 for status, _ in self.log[before:]):
            self.t = t

    def _get_over(self):
        """getFMUstate into the state saved before (fmi2GetFMUstate with a state given)."""
        from ctypes import byref

        self.fmu.fmi2GetFMUstate(self.fmu.component, byref(self.state))
        return self.state

    def close(self):
        if self.state is not None:
            self.fmu.freeFMUstate(self.state)
        self.call("terminate")
        self.fmu.freeInstance()


def run(fmu: str, ops: list[tuple]) -> list[tuple]:
    """(operation, its answer, the messages it logged above OK as (status, text)) of each operation, on
    a fresh instance of `fmu`."""
    script = Script(fmu)
    record = []
    try:
        for op in ops:
            before = len(script.log)
            answer = script.do(op)
            record.append((op, answer, [m for m in script.log[before:] if m[0] != 0]))
    finally:
        script.close()
    return record


def messages(record: list[tuple]) -> list[tuple[int, str]]:
    return [m for _, _, logged in record for m in logged]
