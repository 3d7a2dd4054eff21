"""Variable declaration and access for the ballplate FMUs: fast, and no exception escapes.

Mixed into `SafeSlave`, which provides `_error` (log at error level) and pythonfmu's
`register_variable`. The rules:
- setReal/setInteger/setBoolean on an unknown value reference, on an output, or on a fixed
  parameter after initialisation: logged at error level, the value is ignored;
- non-finite inputs are stored (so getReal shows them) and noted for the next doStep to refuse.
"""
from __future__ import annotations

import math
from operator import attrgetter
from typing import Any, NamedTuple

from .fmi2 import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real

_CAUSALITY = {"parameter": Fmi2Causality.parameter, "input": Fmi2Causality.input, "output": Fmi2Causality.output}
_KIND = {float: Real, int: Integer, bool: Boolean}
_FALLBACK = {float: math.nan, int: 0, bool: False}
_FMI_TYPE = {float: "Real", int: "Integer", bool: "Boolean"}
_CACHE = 64  # lists of value references whose getter/setter is kept (a host uses a few fixed lists)


class Variables:
    """Declared variables by value reference, with cached access paths."""

    def _init_variables(self) -> None:
        self._units: dict[str, str] = {}  # variable name -> unit
        self._names: dict[int, str] = {}  # value reference -> attribute name
        self._types: dict[int, type] = {}
        self._causality: dict[int, str] = {}
        self._inputs: list[str] = []
        self._input_vrs: dict[int, str] = {}  # value reference -> name, for the fast set path
        self._getters: dict[tuple, Any] = {}
        self._setters: dict[tuple, list[str]] = {}  # value references of Real inputs -> names
        self._bad_inputs: list[str] | None = None
        self._initial_dependencies: dict[str, tuple[str, ...]] = {}  # calculated output -> parameters

    # -- declaration ---------------------------------------------------------------------
    def declare(self, name: str, kind: str, value: Any, unit: str | None, description: str,
                depends_on: tuple[str, ...] | None = None) -> None:
        """Register a variable `name` of kind 'parameter', 'input' or 'output' with its start value.

        The value's type (float, int, bool) decides the FMI type; Reals are continuous (parameters
        fixed), Integers and Booleans discrete. Parameters have initial="exact"; so do outputs,
        unless `depends_on` names the parameters their initial value is calculated from
        (initial="calculated", listed in ModelStructure/InitialUnknowns with those dependencies).
        """
        setattr(self, name, value)
        vtype = type(value)
        variability = Fmi2Variability.fixed if kind == "parameter" else (
            Fmi2Variability.continuous if vtype is float else Fmi2Variability.discrete)
        initial = Fmi2Initial.exact if kind in ("parameter", "output") else None
        if kind == "output" and depends_on is not None:
            initial = Fmi2Initial.calculated
            self._initial_dependencies[name] = tuple(depends_on)
        var = _KIND[vtype](name, causality=_CAUSALITY[kind], variability=variability, initial=initial,
                           description=description)
        self.register_variable(var)
        vr = var.value_reference
        self._names[vr], self._types[vr], self._causality[vr] = name, vtype, kind
        if kind == "input":
            self._inputs.append(name)
            self._input_vrs[vr] = name
        if unit is not None:
            self._units[name] = unit

    def declare_inputs(self, start: NamedTuple, doc: dict[str, tuple[str | None, str]]) -> None:
        """Register one input per field of `start` (its start value), unit and description from doc."""
        for name, value in zip(start._fields, start):
            self.declare(name, "input", value, *doc[name])

    def declare_outputs(self, start: NamedTuple, doc: dict[str, tuple[str | None, str]],
                        depends_on: dict[str, tuple[str, ...]] | None = None) -> None:
        """Register one output per field of `start` (its start value), unit and description from doc;
        depends_on: output -> the parameters its initial value is calculated from (see `declare`)."""
        for name, value in zip(start._fields, start):
            self.declare(name, "output", value, *doc[name], depends_on=(depends_on or {}).get(name))

    def _exact_starts(self, root) -> None:
        """Write each Real start value of a model description in shortest round-trip form (repr):
        pythonfmu writes %.16g, which gives some doubles back changed (4 pi, 0.10000000000000002), so a
        host that sets every start value from the XML would run other parameters than the defaults."""
        for sv in root.find("ModelVariables"):
            real = sv.find("Real")
            if real is not None and real.get("start") is not None:
                real.set("start", repr(float(getattr(self, sv.get("name")))))

    def _publish(self, outputs: NamedTuple) -> None:
        """Set the output variables from a NamedTuple whose fields are named like them."""
        self.__dict__.update(zip(outputs._fields, outputs))

    # -- access --------------------------------------------------------------------------
    def _get(self, vrs: list[int], vtype: type) -> list:
        try:
            getter = self._getters.get(tuple(vrs))
            if getter is None:
                getter = self._make_getter(vrs, vtype)
            values = getter(self)
            return list(values) if len(vrs) > 1 else [values]
        except Exception:
            bad = [f"{self._names[vr]} (value reference {vr}, {_FMI_TYPE[self._types[vr]]})" if vr in self._names
                   else f"value reference {vr} (no such variable)" for vr in vrs if self._types.get(vr) is not vtype]
            self._error(f"fmi2Get{_FMI_TYPE[vtype]} on {', '.join(bad)}: wrong type; "
                        f"{_FALLBACK[vtype]!r} returned for each")
            return [vtype(getattr(self, self._names[vr])) if self._types.get(vr) is vtype else _FALLBACK[vtype]
                    for vr in vrs]

    def _make_getter(self, vrs: list[int], vtype: type):
        """attrgetter of the variables (cached per list of value references; all of type vtype)."""
        if not vrs or any(self._types.get(vr) is not vtype for vr in vrs):
            raise TypeError("wrong type")
        getter = attrgetter(*[self._names[vr] for vr in vrs])
        if len(self._getters) < _CACHE:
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
                self._set_one(vr, value, vtype)
            if vtype is float and vrs and len(self._setters) < _CACHE and all(
                    vr in self._input_vrs and self._types[vr] is float for vr in vrs):
                self._setters[tuple(vrs)] = [self._input_vrs[vr] for vr in vrs]
            self._check_inputs()
        except Exception as exc:
            self._error(f"set{vtype.__name__.capitalize()}: {exc}")

    def _set_one(self, vr: int, value, vtype: type) -> None:
        name = self._names.get(vr)
        if name is None:
            self._error(f"fmi2Set{_FMI_TYPE[vtype]}: value reference {vr} is not a variable of this FMU; "
                        f"value {value!r} ignored")
        elif self._types[vr] is not vtype:
            self._error(f"fmi2Set{_FMI_TYPE[vtype]} on {name} (value reference {vr}), which is "
                        f"{_FMI_TYPE[self._types[vr]]}: wrong type, value {value!r} ignored; "
                        f"use fmi2Set{_FMI_TYPE[self._types[vr]]}")
        elif self._causality[vr] == "output":
            self._error(f"{name} is an output and cannot be set; value {value!r} ignored")
        elif self._causality[vr] == "parameter" and self._mode in ("stepping", "terminated"):
            self._error(f"{name} is a fixed parameter and cannot be set after initialisation; value {value!r} ignored")
        else:
            setattr(self, name, vtype(value))

    def _check_inputs(self) -> None:
        """Note non-finite inputs (stored, so getReal shows them; the next doStep discards)."""
        bad = [name for name in self._inputs if isinstance(getattr(self, name), float) and not math.isfinite(getattr(self, name))]
        self._bad_inputs = bad or None

    def _non_finite_inputs(self) -> str:
        return ", ".join(f"{name} = {getattr(self, name)!r}" for name in self._inputs
                         if not math.isfinite(getattr(self, name)))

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
