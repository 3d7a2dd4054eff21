"""The FMU variables of the model, declared once, on the fields they stand for (no FMI here).

A parameter set is a frozen dataclass, and each of its fields is made by one of these:
- `var`: an FMU parameter. It carries the unit, the description, the checked range, and how an FMI
  value maps to the field's value (`codec`: `Names`, `ZeroMeans`, `Prefix`, `Split`; by default
  the value itself, of the default's type: float Real, int Integer, bool Boolean).
- `group`: a nested parameter set, whose own variables are declared in its place.
- `internal`: not an FMU variable, with the reason why.

What comes from the declarations:
- `check(params)`, called by `__post_init__`, raises ValueError for a value out of its range.
- `variables(cls)` lists the FMU variables in field order, with the defaults as start values.
- `build(cls, read)` makes the parameter set from the variables' values, with read(name) -> value.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable
from typing import Any, NamedTuple

KEY = "ballplate.declared"  # the key of a field's declaration in its dataclass metadata


class Variable(NamedTuple):
    """An FMU parameter as the model declares it; the start value's type gives the FMI type."""

    name: str
    start: float | int | bool
    unit: str | None  # None: not a Real
    description: str
    unsigned: bool = False  # an Integer that is unsigned by nature (a seed): UInt64 in FMI 3.0


class Codec:
    """How a field's value is its FMU variables: by default one variable holding the value itself."""

    def variables(self, name: str, default: Any, decl: Declaration) -> list[Variable]:
        """The field's FMU variables, with `default` as their start value."""
        return [Variable(name, default, decl.unit, decl.description, decl.unsigned)]

    def value(self, name: str, read: Callable[[str], Any], default: Any) -> Any:
        """The field's value from its FMU variables (`read`: variable name -> value)."""
        return read(name)


class Names(Codec):
    """A name from a table, as its index (an Integer)."""

    def __init__(self, table: tuple[str, ...]) -> None:
        self.table = table

    def variables(self, name: str, default: Any, decl: Declaration) -> list[Variable]:
        return [Variable(name, self.table.index(default), decl.unit, decl.description)]

    def value(self, name: str, read: Callable[[str], Any], default: Any) -> Any:
        index = read(name)
        if index not in range(len(self.table)):
            choices = [f"{i} ({n})" for i, n in enumerate(self.table)]
            raise ValueError(f"{name} = {index!r}: must be {', '.join(choices[:-1])} or {choices[-1]}")
        return self.table[index]


class ZeroMeans(Codec):
    """A value with a meaning outside the Real range (None, inf), written 0 in the FMU."""

    def __init__(self, meaning: Any) -> None:
        self.meaning = meaning

    def variables(self, name: str, default: Any, decl: Declaration) -> list[Variable]:
        return [Variable(name, 0.0 if default == self.meaning else default, decl.unit, decl.description)]

    def value(self, name: str, read: Callable[[str], Any], default: Any) -> Any:
        return read(name) or self.meaning


class Prefix(Codec):
    """The first n items of the default tuple, as the Integer n (1 to all of them)."""

    def variables(self, name: str, default: Any, decl: Declaration) -> list[Variable]:
        return [Variable(name, len(default), decl.unit, decl.description)]

    def value(self, name: str, read: Callable[[str], Any], default: Any) -> Any:
        n = read(name)
        if not 1 <= n <= len(default):
            raise ValueError(f"{name} = {n!r}: must be 1 to {len(default)}")
        return default[:n]


class Split(Codec):
    """A tuple as one variable per item, named field_SUFFIX; the description's {} is the suffix."""

    def __init__(self, suffixes: tuple[str, ...]) -> None:
        self.suffixes = suffixes

    def variables(self, name: str, default: Any, decl: Declaration) -> list[Variable]:
        return [
            Variable(f"{name}_{s}", v, decl.unit, decl.description.format(s)) for s, v in zip(self.suffixes, default)
        ]

    def value(self, name: str, read: Callable[[str], Any], default: Any) -> Any:
        return tuple(read(f"{name}_{s}") for s in self.suffixes)


IDENTITY = Codec()


def positive(x: float) -> bool:
    """The usual range of a length, speed or tolerance: finite and > 0."""
    return math.isfinite(x) and x > 0


class Declaration(NamedTuple):
    """A field's declaration (in its metadata under KEY)."""

    unit: str | None = None
    description: str = ""
    ok: Callable[..., bool] | None = None  # ok(value), or ok(value, params) for a rule across fields
    allowed: str | Callable[[Any], str] = (
        ""  # the range after "must be", or allowed(params) (the message gives the unit)
    )
    name: str | None = None  # the FMU variable's name, when it is not the field's
    codec: Codec = IDENTITY
    unsigned: bool = False
    internal: str | None = None  # why the field is no FMU variable
    group: type | None = None  # the nested parameter set of a group
    into: Callable[[Any], dict] | None = None  # a group's fields of the parameter set from the nested one
    suffix: str = ""  # added to a group's descriptions


def _field(decl: Declaration, default: Any, default_factory: Any) -> Any:
    metadata = {KEY: decl}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def var(
    default: Any = dataclasses.MISSING,
    unit: str | None = None,
    description: str = "",
    ok: Callable[..., bool] | None = None,
    allowed: str | Callable[[Any], str] = "",
    *,
    name: str | None = None,
    codec: Codec = IDENTITY,
    unsigned: bool = False,
    default_factory: Any = dataclasses.MISSING,
) -> Any:
    """A field that is an FMU parameter (see the module docstring); `ok` checks the model's value."""
    return _field(Declaration(unit, description, ok, allowed, name, codec, unsigned), default, default_factory)


def internal(
    default: Any = dataclasses.MISSING,
    why: str = "",
    ok: Callable[..., bool] | None = None,
    allowed: str | Callable[[Any], str] = "",
    *,
    default_factory: Any = dataclasses.MISSING,
) -> Any:
    """A field that is no FMU variable (`why`: the reason), optionally with a checked range."""
    return _field(Declaration(ok=ok, allowed=allowed, internal=why), default, default_factory)


def group(
    cls: type,
    *,
    suffix: str = "",
    into: Callable[[Any], dict] | None = None,
    default_factory: Any = dataclasses.MISSING,
) -> Any:
    """A field holding the nested parameter set `cls`, whose variables are declared in its place.
    `into(nested)`: the parameter set's field values made from it (default: this field's value)."""
    decl = Declaration(group=cls, into=into, suffix=suffix)
    return _field(decl, dataclasses.MISSING, cls if default_factory is dataclasses.MISSING else default_factory)


def declaration(f: dataclasses.Field) -> Declaration | None:
    """The declaration of a dataclass field, or None for a field made without var, group or internal."""
    return f.metadata.get(KEY)


def undeclared(cls: type) -> list[str]:
    """The fields of a parameter set that are neither an FMU variable nor marked internal."""
    return [f.name for f in dataclasses.fields(cls) if declaration(f) is None]


def check(params: Any) -> None:
    """Raise ValueError for the first field whose value is out of its declared range."""
    for f in dataclasses.fields(params):
        decl = declaration(f)
        if decl is None or decl.ok is None:
            continue
        value = getattr(params, f.name)
        two = getattr(decl.ok, "__code__", None) is not None and decl.ok.__code__.co_argcount == 2
        if not (decl.ok(value, params) if two else decl.ok(value)):
            label = f"{decl.name} ({f.name})" if decl.name else f.name
            unit = f" {decl.unit}" if decl.unit not in (None, "1") else ""
            allowed = decl.allowed(params) if callable(decl.allowed) else decl.allowed
            raise ValueError(f"{label} = {value!r}{unit}: must be {allowed}")


def _default(f: dataclasses.Field) -> Any:
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


def variables(cls: type) -> list[Variable]:
    """The FMU variables of parameter set `cls`, in field order (groups in their place), with the
    defaults as start values."""
    out = []
    for f in dataclasses.fields(cls):
        decl = declaration(f)
        if decl is None or decl.internal is not None:
            continue
        if decl.group is not None:
            out += [v._replace(description=v.description + decl.suffix) for v in variables(decl.group)]
        else:
            out += decl.codec.variables(decl.name or f.name, _default(f), decl)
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
        if decl is None or decl.internal is not None or f.name in values:
            continue
        if decl.group is not None:
            nested = build(decl.group, read)
            values.update(decl.into(nested) if decl.into else {f.name: nested})
        else:
            values[f.name] = decl.codec.value(decl.name or f.name, read, _default(f))
    return cls(**values)


class Signal(NamedTuple):
    """An FMU input or output as the model declares it, on its NamedTuple field:
    `name: Annotated[float, Signal("m", "what it is")] = start`."""

    unit: str | None  # None: not a Real
    description: str


def signal_docs(cls: type) -> dict[str, tuple[str | None, str]]:
    """The unit and description of each field of a NamedTuple of signals, from its Annotated hints
    (TypeError for a field without a Signal)."""
    hints = typing.get_type_hints(cls, include_extras=True)
    docs = {}
    for name in cls._fields:
        signal = next((m for m in getattr(hints.get(name), "__metadata__", ()) if isinstance(m, Signal)), None)
        if signal is None:
            raise TypeError(f"{cls.__name__}.{name}: no Signal(unit, description) in its annotation")
        docs[name] = (signal.unit, signal.description)
    return docs
