"""The FMU variables of the model, declared once, on the fields and signals they stand for (no FMI here).

Parameters. A parameter set is a frozen dataclass; each field is made by one of:
- `var(default, unit, description, range)`: an FMU parameter of the field's name (one name per
  parameter), whose value is the FMU variable's value (float: Real, int: Integer, an IntEnum:
  Integer, bool: Boolean) and whose default is its start value;
- `group(cls, suffix)`: a nested parameter set, whose own variables are declared in its place;
- `internal(default, why, range)`: not an FMU variable, with the reason why.
A range is data, from which another language's check can be generated: an `Interval` (bounds,
each open or closed; NaN is in none) or `OneOf` (an integer set, the values of an IntEnum). The
few rules that involve more than one field are named functions of the parameter set, listed in
the set's `RULES`: each returns None when the rule holds, else the message of the refusal.

What comes from the declarations:
- `check(params)`, called by `__post_init__`: ValueError for the first field outside its range
  ("name = value unit: must be RANGE"), then for the first rule that does not hold;
- `variables(cls)`: the FMU variables in field order, with the defaults as start values;
- `build(cls, read)`: the parameter set from the variables' values, with read(name) -> value.

Signals. An FMU input or output is one field of a NamedTuple of signals, declared in its
annotation: `name: Annotated[float, Signal("m", "what it is")] = start`. A Signal may name the FMI
3.0 array it is a member of (`array`), and, for an output whose initial value is calculated from
parameters, those parameters (`initial`). An input that another FMU's output feeds is declared
by `Reads(source, ...)`: its unit and description are the source's (`signals(cls)` resolves them).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import typing
from collections.abc import Callable
from typing import Any, NamedTuple

KEY = "ballplate.declared"  # the key of a field's declaration in its dataclass metadata


# -- ranges ----------------------------------------------------------------------------------
def _number(x: float) -> str:
    """A bound as the messages write it: 2^63 for 2**63, else the shortest form (0, 1, 0.5, 1e+06)."""
    if x == 2**63:
        return "2^63"
    return f"{x:g}"


class Interval(NamedTuple):
    """The numbers from low to high, each bound included (closed) or not (open); NaN is never in
    it, and an infinite bound is in it only when closed. `text` is what "must be" says (default
    made from the bounds)."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    text: str = ""

    def holds(self, x: float) -> bool:
        """Whether x is in the interval."""
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below  # False for NaN

    def allowed(self) -> str:
        """What a value must be, as the refusal says it."""
        if self.text:
            return self.text
        low, high = math.isinf(self.low), math.isinf(self.high)
        finite = self.high_open or not high  # inf excluded
        if low and high:
            return "finite" if finite and self.low_open else "any number"
        if high:
            return f"{'finite and ' if finite else ''}{'>' if self.low_open else '>='} {_number(self.low)}" + (
                "" if finite else " (inf allowed)"
            )
        if low:
            return f"{'<' if self.high_open else '<='} {_number(self.high)}"
        return (
            f"in {'(' if self.low_open else '['}{_number(self.low)}, {_number(self.high)}"
            f"{')' if self.high_open else ']'}"
        )


class OneOf(NamedTuple):
    """One of a set of integers: the values of an IntEnum (each named) or plain ones."""

    values: tuple[int, ...]
    names: tuple[str, ...] = ()  # the values' names, when they have them
    text: str = ""

    @classmethod
    def of(cls, names: type[enum.IntEnum]) -> OneOf:
        """The values of an IntEnum, with their names (lower case)."""
        return cls(tuple(int(m) for m in names), tuple(m.name.lower() for m in names))

    def holds(self, x: int) -> bool:
        return not isinstance(x, (float, bool)) and x in self.values

    def allowed(self) -> str:
        if self.text:
            return self.text
        choices = [f"{v} ({n})" for v, n in zip(self.values, self.names)] if self.names else list(map(str, self.values))
        return ", ".join(choices[:-1]) + " or " + choices[-1] if len(choices) > 1 else choices[0]


Range = Interval | OneOf
POSITIVE = Interval(0.0, math.inf, low_open=True, high_open=True)  # finite and > 0: a length, speed or tolerance
FINITE = Interval(-math.inf, math.inf, low_open=True, high_open=True)
NOT_NEGATIVE = Interval(0.0, math.inf, high_open=True)  # finite and >= 0
UNIT = Interval(0.0, 1.0, high_open=True)  # in [0, 1): a singularity margin


# -- parameters ------------------------------------------------------------------------------
class Variable(NamedTuple):
    """An FMU parameter as the model declares it; the start value's type gives the FMI type."""

    name: str
    start: float | int | bool
    unit: str | None  # None: not a Real
    description: str
    unsigned: bool = False  # an Integer that is unsigned by nature (a seed): UInt64 in FMI 3.0
    range: Range | None = None


class Var(NamedTuple):
    """A field that is an FMU parameter of the field's name."""

    unit: str | None
    description: str
    range: Range | None = None
    unsigned: bool = False


class Group(NamedTuple):
    """A field that holds a nested parameter set, whose variables are declared in its place."""

    cls: type
    suffix: str = ""  # added to each of its descriptions


class Internal(NamedTuple):
    """A field that is no FMU variable."""

    why: str
    range: Range | None = None


Declaration = Var | Group | Internal


def _field(decl: Declaration, default: Any, default_factory: Any = dataclasses.MISSING) -> Any:
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata={KEY: decl})
    return dataclasses.field(default=default, metadata={KEY: decl})


def var(default: Any, unit: str | None, description: str, range: Range | None = None, *, unsigned: bool = False) -> Any:
    """A field that is an FMU parameter (see the module docstring)."""
    return _field(Var(unit, description, range, unsigned), default)


def internal(default: Any, why: str, range: Range | None = None) -> Any:
    """A field that is no FMU variable (`why`: the reason), optionally with a checked range."""
    return _field(Internal(why, range), default)


def group(cls: type, *, suffix: str = "") -> Any:
    """A field holding the nested parameter set `cls` (its defaults), whose variables are declared in its place."""
    return _field(Group(cls, suffix), dataclasses.MISSING, cls)


def declaration(f: dataclasses.Field) -> Declaration | None:
    """The declaration of a dataclass field, or None for a field made without var, group or internal."""
    return f.metadata.get(KEY)


def undeclared(cls: type) -> list[str]:
    """The fields of a parameter set that are neither an FMU variable, a group nor marked internal."""
    return [f.name for f in dataclasses.fields(cls) if declaration(f) is None]


def rules(cls: type) -> tuple[Callable[[Any], str | None], ...]:
    """The rules across fields of a parameter set (its RULES), in their order."""
    return tuple(getattr(cls, "RULES", ()))


def refusal(name: str, value: Any, unit: str | None, allowed: str) -> str:
    """The message of a value outside its range: "name = value unit: must be allowed"."""
    shown = f" {unit}" if unit not in (None, "1") else ""
    return f"{name} = {value!r}{shown}: must be {allowed}"


def _enums(cls: type) -> dict[str, type[enum.IntEnum]]:
    """The fields of a parameter set whose type is an IntEnum."""
    hints = typing.get_type_hints(cls)
    return {n: t for n, t in hints.items() if isinstance(t, type) and issubclass(t, enum.IntEnum)}


def check(params: Any) -> None:
    """Raise ValueError for the first field outside its declared range, then for the first rule
    (RULES) that does not hold. A field of an IntEnum type given as a plain integer becomes its member."""
    enums = _enums(type(params))
    for f in dataclasses.fields(params):
        decl = declaration(f)
        if isinstance(decl, (Var, Internal)) and decl.range is not None:
            value = getattr(params, f.name)
            if not decl.range.holds(value):
                unit = decl.unit if isinstance(decl, Var) else None
                raise ValueError(refusal(f.name, value, unit, decl.range.allowed()))
            if f.name in enums and not isinstance(value, enums[f.name]):
                object.__setattr__(params, f.name, enums[f.name](value))  # a frozen set's own field, checked
    for rule in rules(type(params)):
        message = rule(params)
        if message is not None:
            raise ValueError(message)


def paths(cls: type) -> list[tuple[Variable, str]]:
    """The FMU variables of parameter set `cls` in field order, each with its path of fields from
    `cls` ("geometry.l" for l of the nested Geometry), with the defaults as start values."""
    out = []
    for f in dataclasses.fields(cls):
        decl = declaration(f)
        if isinstance(decl, Group):
            out += [
                (v._replace(description=v.description + decl.suffix), f"{f.name}.{path}") for v, path in paths(decl.cls)
            ]
        elif isinstance(decl, Var):
            default = f.default
            start = int(default) if isinstance(default, enum.IntEnum) else default
            out.append((Variable(f.name, start, decl.unit, decl.description, decl.unsigned, decl.range), f.name))
    return out


def variables(cls: type) -> list[Variable]:
    """The FMU variables of parameter set `cls`, in field order (groups in their place), with the
    defaults as start values."""
    out = [v for v, _ in paths(cls)]
    names = [v.name for v in out]
    if len(set(names)) != len(names):
        raise TypeError(
            f"{cls.__name__}: FMU variables declared twice: {sorted({n for n in names if names.count(n) > 1})}"
        )
    return out


def build(cls: type, read: Callable[[str], Any]) -> Any:
    """The parameter set `cls` from the values of its FMU variables (`read`: name -> value); the
    internal fields keep their defaults."""
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        decl = declaration(f)
        if isinstance(decl, Group):
            values[f.name] = build(decl.cls, read)
        elif isinstance(decl, Var):
            values[f.name] = read(f.name)
    return cls(**values)


class Parts(NamedTuple):
    """What an FMU is made of, in the order it declares them: its parameter sets, the NamedTuples of
    signals of its inputs and those of its outputs."""

    parameters: tuple[type, ...]
    inputs: tuple[type, ...]
    outputs: tuple[type, ...]


# -- signals ---------------------------------------------------------------------------------
class Array(NamedTuple):
    """An FMI 3.0 array of signals: its name and what it holds (its members name it in their Signal)."""

    name: str
    description: str


class Signal(NamedTuple):
    """An FMU input or output as the model declares it, on its NamedTuple field."""

    unit: str | None  # None: not a Real
    description: str
    array: Array | None = None  # the FMI 3.0 array it is a member of (in field order)
    initial: tuple[str, ...] | None = None  # an output: the parameters its initial value is calculated from


class Reads(NamedTuple):
    """An input fed by another FMU's output: the NamedTuple of signals that declares that output, and
    its field; optionally (NamedTuple, field) of the value it stands for, when that is another output
    (the true value beside a sensed one); `fmu`: the instance that has them in the scenarios."""

    source: type
    name: str
    instead: tuple[type, str] | None = None
    fmu: str = "plant"

    def signal(self) -> Signal:
        """The input's Signal: the unit and description of the value it stands for, and where it comes from."""
        cls, name = self.instead or (self.source, self.name)
        base = _declared_signals(cls)[name]
        feeds = f"{self.name} or {name}" if self.instead else self.name
        return Signal(base.unit, f"{base.description} ({self.fmu} output {feeds})")


def _declared_signals(cls: type) -> dict[str, Signal]:
    hints = typing.get_type_hints(cls, include_extras=True)
    out = {}
    for name in cls._fields:
        found = [m for m in getattr(hints.get(name), "__metadata__", ()) if isinstance(m, (Signal, Reads))]
        if not found:
            raise TypeError(f"{cls.__name__}.{name}: no Signal(unit, description) or Reads(...) in its annotation")
        out[name] = found[0].signal() if isinstance(found[0], Reads) else found[0]
    return out


def signals(cls: type) -> dict[str, Signal]:
    """The Signal of each field of a NamedTuple of signals, in field order (TypeError for a field
    without one); an input declared by Reads gets the unit and description of what feeds it."""
    return _declared_signals(cls)


def sources(cls: type) -> dict[str, Reads]:
    """The inputs of a NamedTuple of signals that another FMU's outputs feed: field -> its Reads."""
    hints = typing.get_type_hints(cls, include_extras=True)
    out = {}
    for name in cls._fields:
        found = [m for m in getattr(hints.get(name), "__metadata__", ()) if isinstance(m, Reads)]
        if found:
            out[name] = found[0]
    return out


def signal_docs(cls: type) -> dict[str, tuple[str | None, str]]:
    """The unit and description of each field of a NamedTuple of signals (see `signals`)."""
    return {name: (s.unit, s.description) for name, s in signals(cls).items()}


def arrays(*classes: type) -> dict[str, tuple[Array, tuple[str, ...]]]:
    """The FMI 3.0 arrays of NamedTuples of signals: array name -> (its Array, its members in order)."""
    out: dict[str, tuple[Array, tuple[str, ...]]] = {}
    for cls in classes:
        for name, s in signals(cls).items():
            if s.array is not None:
                array, members = out.get(s.array.name, (s.array, ()))
                out[s.array.name] = (array, (*members, name))
    return out


def initial_dependencies(*classes: type) -> dict[str, tuple[str, ...]]:
    """The outputs whose initial value is calculated from parameters: output -> those parameters."""
    return {name: s.initial for cls in classes for name, s in signals(cls).items() if s.initial is not None}
