"""Variable declaration and access for the ballplate FMUs, for FMI 2.0 and 3.0 alike: fast, and no
exception escapes.

Mixed into `SafeSlave`, which provides `_error` (log at error level). The FMI standard's own part
comes from a dialect (fmi2.py, fmi3.py): `_register` makes and registers the pythonfmu variable of
a declaration and says its FMI type; the dialect's accessors (getReal, getFloat64, ...) call `_get`
and `_set` with that type. The rules:
- set on an unknown value reference, on an output, on a fixed parameter after initialisation, or
  with another FMI type than the variable's: logged at error level, the value is ignored;
- get with another FMI type: logged at error level, a fallback value (NaN, 0, false) returned;
- non-finite inputs are stored (so a get shows them) and noted for the next doStep to refuse.

An array variable of the FMI 3.0 dialect stands for several declared scalars (class attribute
ARRAYS, e.g. the quaternion `ball_q` for ball_qw .. ball_qz, as the model declares them:
declared.arrays): its value reference reads them in order.
"""

from __future__ import annotations

import math
from operator import attrgetter
from typing import Any, NamedTuple

from ..model import declared

_FALLBACK = {float: math.nan, int: 0, bool: False}
_CACHE = 64  # lists of value references whose getter/setter is kept (a host uses a few fixed lists)


class Variables:
    """Declared variables by value reference, with cached access paths."""

    ARRAYS: dict[str, tuple[declared.Array, tuple[str, ...]]] = {}  # array (FMI 3.0) -> it, the scalars it holds

    def _init_variables(self) -> None:
        self._units: dict[str, str] = {}  # variable name -> unit
        self._names: dict[int, tuple[str, ...]] = {}  # value reference -> the attribute(s) it reads
        self._fmi_types: dict[int, str] = {}  # value reference -> its FMI type ("Real", "Float64", ...)
        self._pytypes: dict[int, type] = {}  # value reference -> float, int or bool
        self._causality: dict[int, str] = {}
        self._inputs: list[str] = []
        self._input_vrs: dict[int, str] = {}  # value reference -> name, for the fast set path
        self._getters: dict[tuple, Any] = {}
        self._setters: dict[tuple, list[str]] = {}  # value references of Real inputs -> names
        self._bad_inputs: list[str] | None = None
        self._initial_dependencies: dict[str, tuple[str, ...]] = {}  # calculated output -> parameters
        self._declared: dict[str, tuple] = {}  # name -> (kind, python type, unit, description, calculated, unsigned)

    # -- declaration ---------------------------------------------------------------------
    def declare(
        self,
        name: str,
        kind: str,
        value: Any,
        unit: str | None,
        description: str,
        depends_on: tuple[str, ...] | None = None,
        unsigned: bool = False,
    ) -> None:
        """Declare a variable `name` of kind 'parameter', 'input', 'output' (or 'independent': the
        dialect's time) with its start value.

        The value's type (float, int, bool) decides the FMI type (with `unsigned`, an integer that is
        unsigned by nature, such as a seed: UInt64 in FMI 3.0); Reals are continuous (parameters
        fixed), Integers and Booleans discrete. Parameters have initial="exact"; so do outputs,
        unless `depends_on` names the parameters their initial value is calculated from
        (initial="calculated", listed as an initial unknown with those dependencies).
        """
        setattr(self, name, value)
        vtype = type(value)
        calculated = kind == "output" and depends_on is not None
        if calculated:
            self._initial_dependencies[name] = tuple(depends_on)
        if unit is not None:
            self._units[name] = unit
        self._declared[name] = (kind, vtype, unit, description, calculated, unsigned)
        array = next((a for a, (_, members) in self.ARRAYS.items() if name in members), None)
        if array is None or not self._arrays:
            self._add(self._register(name, kind, vtype, description, calculated, unsigned, 1), (name,), kind, vtype)
        elif name == self.ARRAYS[array][1][-1]:  # the array, once its last member is declared
            what, members = self.ARRAYS[array]
            if unit is not None:
                self._units[array] = unit
            vr = self._register(
                array,
                kind,
                vtype,
                f"{what.description}: {', '.join(members)} in this order",
                calculated,
                unsigned,
                len(members),
            )
            self._add(vr, members, kind, vtype)

    def _add(self, vr: tuple[int, str], attributes: tuple[str, ...], kind: str, vtype: type) -> None:
        vr, fmi_type = vr
        self._names[vr], self._fmi_types[vr], self._pytypes[vr], self._causality[vr] = attributes, fmi_type, vtype, kind
        if kind == "input":
            self._inputs.extend(attributes)
            if len(attributes) == 1:
                self._input_vrs[vr] = attributes[0]

    def declare_parameters(self, params: type) -> None:
        """Declare an FMU parameter for each variable of the parameter set `params` (a dataclass of
        model/declared.py), in its order, with the model's default as the start value."""
        for v in declared.variables(params):
            self.declare(v.name, "parameter", v.start, v.unit, v.description, unsigned=v.unsigned)

    def parameters(self, params: type) -> Any:
        """The parameter set `params` made from the current values of its FMU parameters (ValueError
        for a value out of range); its internal fields keep their defaults."""
        return declared.build(params, self.__getattribute__)

    def declare_inputs(self, start: NamedTuple, doc: dict[str, tuple[str | None, str]]) -> None:
        """Declare one input per field of `start` (its start value), unit and description from doc."""
        for name, value in zip(start._fields, start):
            self.declare(name, "input", value, *doc[name])

    def declare_outputs(
        self,
        start: NamedTuple,
        doc: dict[str, tuple[str | None, str]],
        depends_on: dict[str, tuple[str, ...]] | None = None,
    ) -> None:
        """Declare one output per field of `start` (its start value), unit and description from doc;
        depends_on: output -> the parameters its initial value is calculated from (see `declare`)."""
        for name, value in zip(start._fields, start):
            self.declare(name, "output", value, *doc[name], depends_on=(depends_on or {}).get(name))

    def _publish(self, outputs: NamedTuple) -> None:
        """Set the output variables from a NamedTuple whose fields are named like them."""
        self.__dict__.update(zip(outputs._fields, outputs))

    def _start_value(self, name: str):
        """The value a model description gives as the start of variable `name` (an array: its members)."""
        members = self.ARRAYS[name][1] if self._arrays and name in self.ARRAYS else None
        return [getattr(self, m) for m in members] if members else getattr(self, name)

    # -- access --------------------------------------------------------------------------
    def _describe(self, vr: int) -> str:
        if vr not in self._names:
            return f"value reference {vr} (no such variable)"
        return f"{self._name_of(vr)} (value reference {vr}, {self._fmi_types[vr]})"

    def _name_of(self, vr: int) -> str:
        names = self._names[vr]
        return next((a for a, (_, m) in self.ARRAYS.items() if m == names), names[0]) if len(names) > 1 else names[0]

    def _get(self, vrs: list[int], fmi_type: str, vtype: type) -> list:
        try:
            getter = self._getters.get((fmi_type, *vrs))
            if getter is None:
                getter = self._make_getter(vrs, fmi_type)
            values = getter(self)
            return list(values) if isinstance(values, tuple) else [values]
        except Exception:
            bad = [self._describe(vr) for vr in vrs if self._fmi_types.get(vr) != fmi_type]
            self._error(
                f"{self._call_prefix}Get{fmi_type} on {', '.join(bad)}: wrong type; "
                f"{_FALLBACK[vtype]!r} returned for each"
            )
            out = []
            for vr in vrs:
                if self._fmi_types.get(vr) == fmi_type:
                    out.extend(vtype(getattr(self, a)) for a in self._names[vr])
                else:
                    out.append(_FALLBACK[vtype])
            return out

    def _make_getter(self, vrs: list[int], fmi_type: str):
        """attrgetter of the variables' attributes (cached per list of value references; all of fmi_type)."""
        if not vrs or any(self._fmi_types.get(vr) != fmi_type for vr in vrs):
            raise TypeError("wrong type")
        getter = attrgetter(*[a for vr in vrs for a in self._names[vr]])
        if len(self._getters) < _CACHE:
            self._getters[(fmi_type, *vrs)] = getter
        return getter

    def _set(self, vrs: list[int], values: list, fmi_type: str, vtype: type) -> None:
        try:
            names = self._setters.get((fmi_type, *vrs)) if vtype is float else None
            if names is not None and math.isfinite(sum(values)):  # fast path: finite Real inputs
                self.__dict__.update(zip(names, values))
                if self._bad_inputs is not None:
                    self._check_inputs()
                return
            offset = 0
            for vr in vrs:
                n = len(self._names.get(vr, ("",)))
                self._set_one(vr, values[offset : offset + n], fmi_type, vtype)
                offset += n
            if (
                vtype is float
                and vrs
                and len(self._setters) < _CACHE
                and all(vr in self._input_vrs and self._fmi_types[vr] == fmi_type for vr in vrs)
            ):
                self._setters[(fmi_type, *vrs)] = [self._input_vrs[vr] for vr in vrs]
            self._check_inputs()
        except Exception as exc:
            self._error(f"{self._call_prefix}Set{fmi_type}: {exc}")

    def _set_one(self, vr: int, values: list, fmi_type: str, vtype: type) -> None:
        shown = values[0] if len(values) == 1 else values
        if vr not in self._names:
            self._error(
                f"{self._call_prefix}Set{fmi_type}: value reference {vr} is not a variable of this FMU; "
                f"value {shown!r} ignored"
            )
            return
        name = self._name_of(vr)
        if self._fmi_types[vr] != fmi_type:
            self._error(
                f"{self._call_prefix}Set{fmi_type} on {name} (value reference {vr}), which is "
                f"{self._fmi_types[vr]}: wrong type, value {shown!r} ignored; "
                f"use {self._call_prefix}Set{self._fmi_types[vr]}"
            )
        elif self._causality[vr] in ("output", "independent"):
            self._error(f"{name} is an {self._causality[vr]} and cannot be set; value {shown!r} ignored")
        elif self._causality[vr] == "parameter" and self._mode in ("stepping", "terminated"):
            self._error(f"{name} is a fixed parameter and cannot be set after initialisation; value {shown!r} ignored")
        else:
            for attribute, value in zip(self._names[vr], values):
                setattr(self, attribute, vtype(value))

    def _check_inputs(self) -> None:
        """Note non-finite inputs (stored, so a get shows them; the next doStep discards)."""
        bad = [
            name
            for name in self._inputs
            if isinstance(getattr(self, name), float) and not math.isfinite(getattr(self, name))
        ]
        self._bad_inputs = bad or None

    def _non_finite_inputs(self) -> str:
        return ", ".join(
            f"{name} = {getattr(self, name)!r}" for name in self._inputs if not math.isfinite(getattr(self, name))
        )

    def _exact_starts(self, starts) -> None:
        """Write each Real start value of a model description in shortest round-trip form (repr):
        pythonfmu writes %.16g, which gives some doubles back changed (4 pi, 0.10000000000000002), so a
        host that sets every start value from the XML would run other parameters than the defaults.
        starts: (variable name, XML element whose start= to write) of each Real."""
        for name, element in starts:
            value = self._start_value(name)
            element.set("start", " ".join(map(repr, value)) if isinstance(value, list) else repr(float(value)))
