"""Variable declaration and access for the ballplate FMUs, for FMI 2.0 and 3.0 alike: fast, and no
exception escapes.

A part of `SafeSlave` (slave.py), which provides the mode and `_error` (log at error level); the
FMI standard's own part comes from a dialect (fmi2.py, fmi3.py), as protocol.Dialect lists:
`_register` makes and registers the pythonfmu variable of a declared `Variable` and says its FMI
type; the dialect's accessors (getReal, getFloat64, ...) call `_get` and `_set` with that type. Each
value reference is a `Registered` record. The rules:
- set on an unknown value reference, with another FMI type than the variable's, or on a variable
  whose causality may not be set in the current mode (protocol.SETTABLE: an output never, a fixed
  parameter not after initialisation): logged at error level, the value is ignored;
- get with another FMI type: logged at error level, a fallback value (NaN, 0, false) returned;
- non-finite inputs are stored (so a get shows them) and noted for the next doStep to refuse.

An array variable of the FMI 3.0 dialect stands for several declared scalars (class attribute
ARRAYS, e.g. the quaternion `ball_q` for ball_qw .. ball_qz, as the model declares them:
declared.arrays): its value reference reads them in order.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from operator import attrgetter
from typing import Any, NamedTuple

from ..model import declared
from .protocol import ALLOWED, SETTABLE, Call, Causality, Mode, Registered, Registration, Variable, refusal

_FALLBACK = {float: math.nan, int: 0, bool: False}
_CACHE = 64  # lists of value references whose getter/setter is kept (a host uses a few fixed lists)
# module globals: an enum member's look-up on its class is slow in Python 3.11, and these are on every step's path
_GET, _SET, _INPUT = Call.GET, Call.SET, Causality.INPUT
_NOT_SETTABLE = {  # why a variable of this causality cannot be set now (protocol.SETTABLE)
    Causality.PARAMETER: "{name} is a fixed parameter and cannot be set after initialisation; value {shown} ignored",
    Causality.INPUT: "{name} is an input and cannot be set in state '{mode}'; value {shown} ignored",
    Causality.OUTPUT: "{name} is an output and cannot be set; value {shown} ignored",
    Causality.INDEPENDENT: "{name} is an independent and cannot be set; value {shown} ignored",
}


class Variables:
    """Declared variables by value reference, with cached access paths."""

    ARRAYS: dict[str, tuple[declared.Array, tuple[str, ...]]] = {}  # array (FMI 3.0) -> it, the scalars it holds
    # what this part uses of the others (SafeSlave) and of the dialect (protocol.Dialect)
    _mode: Mode
    _error: Callable[[str], None]
    _call_prefix: str
    _arrays: bool
    _register: Callable[..., Registration]

    def _init_variables(self) -> None:
        self._units: dict[str, str] = {}  # variable name -> unit
        self._declared: dict[str, Variable] = {}  # name -> the declared variable, in declaration order
        self._registered: dict[int, Registered] = {}  # value reference -> what it reads and writes
        self._by_name: dict[str, Registered] = {}  # FMI variable name -> the same
        self._inputs: list[str] = []
        self._input_vrs: dict[int, str] = {}  # value reference -> name, for the fast set path
        self._getters: dict[tuple, Any] = {}
        self._setters: dict[tuple, list[str]] = {}  # value references of Real inputs -> names
        self._bad_inputs: list[str] | None = None
        self._initial_dependencies: dict[str, tuple[str, ...]] = {}  # calculated output -> parameters

    # -- declaration ---------------------------------------------------------------------
    def declare(
        self,
        name: str,
        causality: Causality,
        value: Any,
        unit: str | None,
        description: str,
        *,
        depends_on: tuple[str, ...] | None = None,
        unsigned: bool = False,
    ) -> None:
        """Declare a variable `name` (a parameter, input or output) with its start value.

        The value's type (float, int, bool) decides the FMI type (with `unsigned`, an integer that is
        unsigned by nature, such as a seed: UInt64 in FMI 3.0); Reals are continuous (parameters
        fixed), Integers and Booleans discrete. Parameters have initial="exact"; so do outputs,
        unless `depends_on` names the parameters their initial value is calculated from
        (initial="calculated", listed as an initial unknown with those dependencies).
        """
        setattr(self, name, value)
        calculated = causality is Causality.OUTPUT and depends_on is not None
        array = next((a for a, (_, members) in self.ARRAYS.items() if name in members), None)
        variable = Variable(
            name, causality, type(value), unit, description, calculated=calculated, unsigned=unsigned, array=array
        )
        if calculated:
            self._initial_dependencies[name] = tuple(depends_on)
        if unit is not None:
            self._units[name] = unit
        self._declared[name] = variable
        if array is None or not self._arrays:
            self._declare_variable(variable, (name,))
        elif name == self.ARRAYS[array][1][-1]:  # the array, once its last member is declared
            what, members = self.ARRAYS[array]
            description = f"{what.description}: {', '.join(members)} in this order"
            self._declare_variable(replace(variable, name=array, description=description, array=None), members)

    def _declare_variable(self, variable: Variable, attributes: tuple[str, ...]) -> None:
        """Register `variable` through the dialect; its value is held in `attributes` (an array: its members)."""
        vr, fmi_type = self._register(variable, size=len(attributes))
        if variable.unit is not None:
            self._units[variable.name] = variable.unit
        registered = Registered(
            value_reference=vr,
            name=variable.name,
            fmi_type=fmi_type,
            vtype=variable.vtype,
            causality=variable.causality,
            attributes=attributes,
        )
        self._registered[vr] = self._by_name[variable.name] = registered
        if variable.causality is Causality.INPUT:
            self._inputs.extend(attributes)
            if len(attributes) == 1:
                self._input_vrs[vr] = attributes[0]

    def declare_parameters(self, params: type) -> None:
        """Declare an FMU parameter for each variable of the parameter set `params` (a dataclass of
        model/declared.py), in its order, with the model's default as the start value."""
        for v in declared.variables(params):
            self.declare(v.name, Causality.PARAMETER, v.start, v.unit, v.description, unsigned=v.unsigned)

    def parameters(self, params: type) -> Any:
        """The parameter set `params` made from the current values of its FMU parameters (ValueError
        for a value out of range); its internal fields keep their defaults."""
        return declared.build(params, self.__getattribute__)

    def declare_inputs(self, start: NamedTuple, doc: dict[str, tuple[str | None, str]]) -> None:
        """Declare one input per field of `start` (its start value), unit and description from doc."""
        for name, value in zip(start._fields, start):
            self.declare(name, Causality.INPUT, value, *doc[name])

    def declare_outputs(
        self,
        start: NamedTuple,
        doc: dict[str, tuple[str | None, str]],
        depends_on: dict[str, tuple[str, ...]] | None = None,
    ) -> None:
        """Declare one output per field of `start` (its start value), unit and description from doc;
        depends_on: output -> the parameters its initial value is calculated from (see `declare`)."""
        for name, value in zip(start._fields, start):
            self.declare(name, Causality.OUTPUT, value, *doc[name], depends_on=(depends_on or {}).get(name))

    def _publish(self, outputs: NamedTuple) -> None:
        """Set the output variables from a NamedTuple whose fields are named like them."""
        self.__dict__.update(zip(outputs._fields, outputs))

    def _members(self, name: str) -> tuple[str, ...]:
        """The attributes that hold the value of the FMI variable `name` (an array: its members; else itself)."""
        return self._by_name[name].attributes

    def _start_value(self, name: str):
        """The value a model description gives as the start of variable `name` (an array: its members)."""
        registered = self._by_name[name]
        values = [getattr(self, a) for a in registered.attributes]
        return values if registered.is_array else values[0]

    # -- access --------------------------------------------------------------------------
    def _describe(self, vr: int) -> str:
        registered = self._registered.get(vr)
        if registered is None:
            return f"value reference {vr} (no such variable)"
        return f"{registered.name} (value reference {vr}, {registered.fmi_type})"

    def _get(self, vrs: list[int], fmi_type: str, vtype: type) -> list:
        try:
            if not vrs:  # a get of no variables (legal, nvr = 0): nothing to return or say
                return []
            if self._mode not in ALLOWED[_GET]:
                self._error(refusal(_GET, self._mode, f"{self._call_prefix}Get{fmi_type}"))
                return [_FALLBACK[vtype]] * sum(map(self._size, vrs))
            getter = self._getters.get((fmi_type, *vrs))
            if getter is None:
                getter = self._make_getter(vrs, fmi_type)
            values = getter(self)
            return list(values) if isinstance(values, tuple) else [values]
        except Exception:
            try:
                return self._get_each(vrs, fmi_type, vtype)
            except Exception:  # never escape: a fallback for every value
                return [_FALLBACK[vtype]] * sum(map(self._size, vrs))

    def _get_each(self, vrs: list[int], fmi_type: str, vtype: type) -> list:
        """The values of a get with some value references of another type (or none): those of the
        right type, a fallback for each other, and an error naming them."""
        bad = [self._describe(vr) for vr in vrs if self._type_of(vr) != fmi_type]
        self._error(
            f"{self._call_prefix}Get{fmi_type} on {', '.join(bad)}: wrong type; {_FALLBACK[vtype]!r} returned for each"
        )
        out = []
        for vr in vrs:
            if self._type_of(vr) == fmi_type:
                out.extend(_value(vtype, getattr(self, a)) for a in self._registered[vr].attributes)
            else:  # one for each of its values (an array: as many as it has), as the wrapper reads them
                out.extend([_FALLBACK[vtype]] * self._size(vr))
        return out

    def _type_of(self, vr: int) -> str | None:
        registered = self._registered.get(vr)
        return None if registered is None else registered.fmi_type

    def _size(self, vr: int) -> int:
        """The number of values of value reference vr (an array: its members; one for a scalar or no variable)."""
        registered = self._registered.get(vr)
        return 1 if registered is None else len(registered.attributes)

    def _make_getter(self, vrs: list[int], fmi_type: str):
        """attrgetter of the variables' attributes (cached per list of value references; all of fmi_type)."""
        if not vrs or any(self._type_of(vr) != fmi_type for vr in vrs):
            raise TypeError("wrong type")
        getter = attrgetter(*[a for vr in vrs for a in self._registered[vr].attributes])
        if len(self._getters) < _CACHE:
            self._getters[(fmi_type, *vrs)] = getter
        return getter

    def _set(self, vrs: list[int], values: list, fmi_type: str, vtype: type) -> None:
        try:
            if self._mode not in ALLOWED[_SET]:
                self._error(refusal(_SET, self._mode, f"{self._call_prefix}Set{fmi_type}"))
                return
            names = self._setters.get((fmi_type, *vrs)) if vtype is float else None
            if (
                names is not None and self._mode in SETTABLE[_INPUT] and math.isfinite(sum(values))
            ):  # finite Real inputs
                self.__dict__.update(zip(names, values))
                if self._bad_inputs is not None:
                    self._check_inputs()
                return
            offset = 0
            for vr in vrs:
                n = self._size(vr)
                self._set_one(vr, values[offset : offset + n], fmi_type, vtype)
                offset += n
            if (
                vtype is float
                and vrs
                and len(self._setters) < _CACHE
                and all(vr in self._input_vrs and self._type_of(vr) == fmi_type for vr in vrs)
            ):
                self._setters[(fmi_type, *vrs)] = [self._input_vrs[vr] for vr in vrs]
            self._check_inputs()
        except Exception as exc:
            self._error(f"{self._call_prefix}Set{fmi_type}: {exc}")

    def _set_one(self, vr: int, values: list, fmi_type: str, vtype: type) -> None:
        shown = values[0] if len(values) == 1 else values
        registered = self._registered.get(vr)
        if registered is None:
            self._error(
                f"{self._call_prefix}Set{fmi_type}: value reference {vr} is not a variable of this FMU; "
                f"value {shown!r} ignored"
            )
        elif registered.fmi_type != fmi_type:
            self._error(
                f"{self._call_prefix}Set{fmi_type} on {registered.name} (value reference {vr}), which is "
                f"{registered.fmi_type}: wrong type, value {shown!r} ignored; "
                f"use {self._call_prefix}Set{registered.fmi_type}"
            )
        elif self._mode not in SETTABLE[registered.causality]:
            why = _NOT_SETTABLE[registered.causality]
            self._error(why.format(name=registered.name, shown=repr(shown), mode=self._mode.value))
        else:
            for attribute, value in zip(registered.attributes, values):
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


def _value(vtype: type, value: Any) -> Any:
    """value as vtype, or vtype's fallback when it is none (a get never raises)."""
    try:
        return vtype(value)
    except Exception:
        return _FALLBACK[vtype]
