"""FMU state of the ballplate FMUs: the registered variables and the model's own state, as JSON.

pythonfmu's default state covers only registered variables; the model's state (integrator state,
controller phase and counters) comes from the adapter's `_model_state` / `_restore_model_state`.
A part of `SafeSlave`; no exception escapes. A state to set is checked whole before any of it is
taken (one deserialised from bytes may come from anywhere): its mode one of protocol.Mode, its time a
number, each variable's value one its accessors can pass on (a float or an int for a Real, an int
for an Integer or Boolean); else it is refused, and the instance is left as it was.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from .protocol import ALLOWED, Call, Mode, Variable

# the values a variable of each Python type may take from a state (bool is an int; JSON writes a float with a point)
_VALUES = {float: (int, float), int: (int,), bool: (int,)}


class StateStore:
    """getFMUstate / setFMUstate / serialisation over the variables and the model state."""

    # what this part uses of the others (SafeSlave, Variables)
    _mode: Mode
    _time: float
    _time_from_first_step: bool
    _init_error: str | None
    _declared: dict[str, Variable]
    _allows: Callable[[Call], bool]
    _error: Callable[[str], None]
    _call_model: Callable[..., Any]
    _check_inputs: Callable[[], None]
    _model_state: Callable[[], dict]
    _restore_model_state: Callable[[dict], None]

    def _get_fmu_state(self) -> dict:
        try:
            if not self._allows(Call.GET_FMU_STATE):
                return {"invalid": f"getFMUstate in state '{self._mode.value}'"}
            return {
                "variables": {name: getattr(self, name) for name in self._declared},
                "mode": self._mode.value,
                "time": self._time,
                "time_from_first_step": self._time_from_first_step,
                "init_error": self._init_error,
                # the model's state where a step may follow (what a replay needs), and the model is built
                "model": self._model_state()
                if self._mode in ALLOWED[Call.DO_STEP] and self._init_error is None
                else None,
            }
        except Exception as exc:
            self._error(f"getFMUstate: {exc}")
            return {"invalid": str(exc)}

    def _set_fmu_state(self, state: dict) -> None:
        try:
            if not self._allows(Call.SET_FMU_STATE):
                return
            if not isinstance(state, dict) or "invalid" in state:
                raise ValueError(
                    f"not a state of this FMU ({state.get('invalid') if isinstance(state, dict) else state!r})"
                )
            mode, time, init_error = _checked(state, self._declared)
            for name, value in state["variables"].items():
                setattr(self, name, value)
            self._mode, self._time, self._init_error = mode, time, init_error
            self._time_from_first_step = bool(state.get("time_from_first_step", False))
            if state["model"] is not None:
                self._call_model(self._restore_model_state, state["model"])
            self._check_inputs()
        except Exception as exc:
            self._error(f"setFMUstate: {exc}; state not (fully) restored")

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        try:
            return json.dumps(state).encode("utf-8")
        except Exception as exc:  # never escape: the bytes of a state that says why it is none
            return json.dumps({"invalid": f"cannot serialize the FMU state: {exc}"}).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict:
        try:
            state = json.loads(bytes(data).decode("utf-8"))
            return state if isinstance(state, dict) else {"invalid": "serialized state is not an object"}
        except Exception as exc:
            return {"invalid": f"cannot deserialize the FMU state: {exc}"}


def _checked(state: dict, declared: dict[str, Variable]) -> tuple[Mode, float, str | None]:
    """The mode, time and initialisation error of `state`; ValueError for what no state of this FMU
    holds (an unknown variable or mode, a value of another type)."""
    for name, value in state["variables"].items():
        if name not in declared:
            raise ValueError(f"state names an unknown variable {name!r}")
        vtype = declared[name].vtype
        if not isinstance(value, _VALUES[vtype]):
            raise ValueError(f"state gives {name} = {value!r}, which is no {vtype.__name__}")
    time, init_error = state["time"], state["init_error"]
    if not isinstance(time, (int, float)):
        raise ValueError(f"state gives time = {time!r}, which is no number")
    if init_error is not None and not isinstance(init_error, str):
        raise ValueError(f"state gives init_error = {init_error!r}, which is no message")
    return Mode(state["mode"]), float(time), init_error
