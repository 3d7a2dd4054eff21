"""Shared base of the pythonfmu adapters in fmu_src/: variables, lifecycle, errors, units, state.

pythonfmu turns any exception escaping a callback into fmi2Fatal and frees the Python object,
after which the host may crash. This base lets no exception escape: it logs a message naming
the variable, the value and what is allowed, and reports the failure the only way pythonfmu
allows besides Fatal, by returning fmi2Discard from fmi2DoStep. The rules:

- setReal/setInteger/setBoolean on an unknown value reference, on an output, or on a fixed
  parameter after initialisation: logged at error level, the value is ignored.
- non-finite inputs are stored (so getReal shows them) and the next doStep discards.
- invalid parameters (checked at exitInitializationMode): logged at error level; every doStep
  discards with the message until the instance is reset.
- doStep before initialisation, with a non-positive or non-finite step, or whose
  currentCommunicationPoint is not where the last step ended: logged, discarded.
- a step the model refuses (singularity, workspace edge, ball off the board): logged, discarded;
  the outputs stay readable.

Subclasses declare variables with `declare` and implement `_initialize`, `_step`, `_model_state`
and `_restore_model_state`; they hold no physics or control logic of their own.
"""
from __future__ import annotations

import json
import math
from operator import attrgetter
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Boolean, Integer, Real

from . import __version__

UNITS = ("m", "rad", "rad/s", "s", "m/rad", "1")
# SI base-unit exponents of each unit, for <UnitDefinitions>
_BASE_UNITS = {"m": {"m": "1"}, "rad": {"rad": "1"}, "rad/s": {"rad": "1", "s": "-1"}, "s": {"s": "1"},
               "m/rad": {"m": "1", "rad": "-1"}, "1": {}}


class FmuError(Exception):
    """A failure to report to the host as a logged error and a discarded step."""


class SafeSlave(Fmi2Slave):
    """Fmi2Slave that never lets an exception escape and keeps the FMI lifecycle."""

    author = "ballplate developers"
    version = __version__
    license = "MIT"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._units: dict[str, str] = {}
        self._names: dict[int, str] = {}  # value reference -> attribute name
        self._types: dict[int, type] = {}
        self._causality: dict[int, str] = {}
        self._inputs: list[str] = []
        self._mode = "instantiated"  # -> initialization -> stepping -> terminated
        self._time = 0.0
        self._init_error: str | None = None
        self._input_vrs: dict[int, str] = {}  # value reference -> name, for the fast set path
        self._getters: dict[tuple, Any] = {}
        self._setters: dict[tuple, list[str]] = {}  # value references of Real inputs -> names
        self._bad_inputs: list[str] | None = None

    # -- declaration ---------------------------------------------------------------------
    def declare(self, name: str, kind: str, value: Any, unit: str | None, description: str) -> None:
        """Register a variable `name` of kind 'parameter', 'input' or 'output' with its start value."""
        setattr(self, name, value)
        vtype = type(value)
        continuous = vtype is float
        causality = {"parameter": Fmi2Causality.parameter, "input": Fmi2Causality.input,
                     "output": Fmi2Causality.output}[kind]
        variability = Fmi2Variability.fixed if kind == "parameter" else (
            Fmi2Variability.continuous if continuous else Fmi2Variability.discrete)
        initial = Fmi2Initial.exact if kind in ("parameter", "output") else None
        cls = {float: Real, int: Integer, bool: Boolean}[vtype]
        var = cls(name, causality=causality, variability=variability, initial=initial, description=description)
        self.register_variable(var)
        vr = var.value_reference
        self._names[vr], self._types[vr], self._causality[vr] = name, vtype, kind
        if kind == "input":
            self._inputs.append(name)
            self._input_vrs[vr] = name
        if unit is not None:
            self._units[name] = unit

    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:
        """pythonfmu's model description plus units (<UnitDefinitions>, unit= on each Real)."""
        root = super().to_xml(model_options)
        used = sorted(set(self._units.values()), key=UNITS.index)
        units = Element("UnitDefinitions")
        for u in used:
            SubElement(SubElement(units, "Unit", name=u), "BaseUnit", _BASE_UNITS[u])
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        for sv in root.find("ModelVariables"):
            unit = self._units.get(sv.get("name"))
            real = sv.find("Real")
            if unit is not None and real is not None:
                real.set("unit", unit)
        return root

    # -- hooks for subclasses ------------------------------------------------------------
    def _initialize(self) -> None:
        """Check parameters and build the model (raise with a clear message on bad input)."""
        raise NotImplementedError

    def _step(self, t: float, h: float) -> None:
        """Advance the model over [t, t + h] (raise FmuError or a ValueError to refuse the step)."""
        raise NotImplementedError

    def _model_state(self) -> dict:
        """Everything besides the registered variables that decides the future, JSON-serialisable."""
        raise NotImplementedError

    def _restore_model_state(self, state: dict) -> None:
        raise NotImplementedError

    # -- messages ------------------------------------------------------------------------
    def _error(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)

    # -- lifecycle -----------------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None = None, tolerance: float | None = None) -> None:
        try:
            self._time = float(start_time)
        except Exception as exc:  # never escape
            self._error(f"setupExperiment: {exc}")

    def enter_initialization_mode(self) -> None:
        self._mode = "initialization"

    def exit_initialization_mode(self) -> None:
        try:
            self._initialize()
            self._init_error = None
        except Exception as exc:
            self._init_error = str(exc)
            self._error(f"invalid parameters: {exc}")
        self._mode = "stepping"

    def terminate(self) -> None:
        self._mode = "terminated"

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if not (self._mode == "stepping" and self._init_error is None and self._bad_inputs is None
                    and 0.0 < step_size < math.inf and abs(current_time - self._time) <= 1e-9 * max(1.0, abs(self._time))):
                self._refuse_step(current_time, step_size)
            self._step(current_time, step_size)
            self._time = current_time + step_size
            return True
        except Exception as exc:
            self._error(f"step at t = {current_time!r} s refused: {exc}")
            return False

    def _refuse_step(self, current_time: float, step_size: float) -> None:
        """Raise FmuError saying why a doStep cannot run."""
        if self._mode != "stepping":
            raise FmuError(f"doStep called in state '{self._mode}': the FMU must be initialised first "
                           "(enterInitializationMode, exitInitializationMode)")
        if self._init_error is not None:
            raise FmuError(f"cannot step: invalid parameters ({self._init_error})")
        if not (math.isfinite(step_size) and step_size > 0.0):
            raise FmuError(f"communicationStepSize = {step_size!r} s: must be finite and > 0")
        if abs(current_time - self._time) > 1e-9 * max(1.0, abs(self._time)):
            raise FmuError(f"currentCommunicationPoint = {current_time!r} s is not where the last step ended "
                           f"({self._time!r} s)")
        bad = ", ".join(f"{name} = {getattr(self, name)!r}" for name in self._inputs if not math.isfinite(getattr(self, name)))
        raise FmuError(f"input {bad}: must be finite")

    # -- variable access (fast, and no exception escapes) --------------------------------
    def _get(self, vrs: list[int], vtype: type) -> list:
        try:
            getter = self._getters.get(tuple(vrs))
            if getter is None:
                getter = self._make_getter(vrs, vtype)
            values = getter(self)
            return list(values) if len(vrs) > 1 else [values]
        except Exception:
            bad = [vr for vr in vrs if self._types.get(vr) is not vtype]
            self._error(f"get{vtype.__name__.capitalize()}: value references {bad} are not {vtype.__name__} variables")
            fallback = {float: math.nan, int: 0, bool: False}[vtype]
            return [vtype(getattr(self, self._names[vr])) if self._types.get(vr) is vtype else fallback for vr in vrs]

    def _make_getter(self, vrs: list[int], vtype: type):
        """attrgetter of the variables (cached per list of value references; all of type vtype)."""
        if not vrs or any(self._types.get(vr) is not vtype for vr in vrs):
            raise FmuError("wrong type")
        getter = attrgetter(*[self._names[vr] for vr in vrs])
        if len(self._getters) < 64:  # a host uses a few fixed lists
            self._getters[tuple(vrs)] = getter
        return getter

    def _set(self, vrs: list[int], values: list, vtype: type) -> None:
        try:
            names = self._setters.get(tuple(vrs)) if vtype is float else None
            if names is not None and math.isfinite(sum(values)):  # fast path: finite Real inputs
                self.__dict__.update(zip(names, values))
                if self._bad_inputs is not None:
                    self._check_inputs()
                return
            for vr, value in zip(vrs, values):
                name = self._names.get(vr)
                if name is None or self._types[vr] is not vtype:
                    self._error(f"set{vtype.__name__.capitalize()}: value reference {vr} is not a {vtype.__name__} variable; ignored")
                elif self._causality[vr] == "output":
                    self._error(f"{name} is an output and cannot be set; value {value!r} ignored")
                elif self._causality[vr] == "parameter" and self._mode in ("stepping", "terminated"):
                    self._error(f"{name} is a fixed parameter and cannot be set after initialisation; "
                                f"value {value!r} ignored")
                else:
                    setattr(self, name, vtype(value))
            if vtype is float and vrs and len(self._setters) < 64 and all(
                    vr in self._input_vrs and self._types[vr] is float for vr in vrs):
                self._setters[tuple(vrs)] = [self._input_vrs[vr] for vr in vrs]
            self._check_inputs()
        except Exception as exc:
            self._error(f"set{vtype.__name__.capitalize()}: {exc}")

    def _publish(self, outputs: tuple) -> None:
        """Set the output variables from a NamedTuple whose fields are named like them."""
        self.__dict__.update(zip(outputs._fields, outputs))

    def _check_inputs(self) -> None:
        """Note non-finite inputs (stored, so getReal shows them; the next doStep discards)."""
        bad = [name for name in self._inputs if isinstance(getattr(self, name), float) and not math.isfinite(getattr(self, name))]
        self._bad_inputs = bad or None

    def get_real(self, vrs):
        return self._get(vrs, float)

    def get_integer(self, vrs):
        return self._get(vrs, int)

    def get_boolean(self, vrs):
        return self._get(vrs, bool)

    def get_string(self, vrs):
        self._error(f"getString: value references {list(vrs)}: this FMU has no String variables")
        return ["" for _ in vrs]

    def set_real(self, vrs, values):
        self._set(vrs, values, float)

    def set_integer(self, vrs, values):
        self._set(vrs, values, int)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, bool)

    def set_string(self, vrs, values):
        self._error(f"setString: value references {list(vrs)}: this FMU has no String variables; ignored")

    # -- FMU state: registered variables and the model's own state -----------------------
    def _get_fmu_state(self) -> dict:
        try:
            return {
                "variables": {name: getattr(self, name) for name in self._names.values()},
                "mode": self._mode,
                "time": self._time,
                "init_error": self._init_error,
                "model": self._model_state() if self._mode == "stepping" and self._init_error is None else None,
            }
        except Exception as exc:
            self._error(f"getFMUstate: {exc}")
            return {"invalid": str(exc)}

    def _set_fmu_state(self, state: dict) -> None:
        try:
            if not isinstance(state, dict) or "invalid" in state:
                raise FmuError(f"not a state of this FMU ({state.get('invalid') if isinstance(state, dict) else state!r})")
            for name, value in state["variables"].items():
                if name not in self._names.values():
                    raise FmuError(f"state names an unknown variable {name!r}")
                setattr(self, name, value)
            self._mode, self._time, self._init_error = state["mode"], state["time"], state["init_error"]
            if state["model"] is not None:
                self._restore_model_state(state["model"])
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
