"""FMU state of the ballplate FMUs: the registered variables and the model's own state, as JSON.

pythonfmu's default state covers only registered variables; the model's state (integrator state,
controller phase and counters) comes from the adapter's `_model_state` / `_restore_model_state`.
Mixed into `SafeSlave`; no exception escapes.
"""

from __future__ import annotations

import json


class StateStore:
    """getFMUstate / setFMUstate / serialisation over the variables and the model state."""

    def _get_fmu_state(self) -> dict:
        try:
            return {
                "variables": {name: getattr(self, name) for name in self._declared},
                "mode": self._mode,
                "time": self._time,
                "time_from_first_step": self._time_from_first_step,
                "init_error": self._init_error,
                "model": self._model_state() if self._mode == "stepping" and self._init_error is None else None,
            }
        except Exception as exc:
            self._error(f"getFMUstate: {exc}")
            return {"invalid": str(exc)}

    def _set_fmu_state(self, state: dict) -> None:
        try:
            if not isinstance(state, dict) or "invalid" in state:
                raise ValueError(
                    f"not a state of this FMU ({state.get('invalid') if isinstance(state, dict) else state!r})"
                )
            for name, value in state["variables"].items():
                if name not in self._declared:
                    raise ValueError(f"state names an unknown variable {name!r}")
                setattr(self, name, value)
            self._mode, self._time, self._init_error = state["mode"], state["time"], state["init_error"]
            self._time_from_first_step = bool(state.get("time_from_first_step", False))
            if state["model"] is not None:
                self._call_model(self._restore_model_state, state["model"])
            self._check_inputs()
        except Exception as exc:
            self._error(f"setFMUstate: {exc}; state not (fully) restored")

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return json.dumps(state).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict:
        try:
            state = json.loads(bytes(data).decode("utf-8"))
            return state if isinstance(state, dict) else {"invalid": "serialized state is not an object"}
        except Exception as exc:
            return {"invalid": f"cannot deserialize the FMU state: {exc}"}
