"""What a co-simulated system is made of: components, connections; and the master's error.

Both are values, never changed: `Component.with_start` and `dataclasses.replace` make changed copies.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

StartValue = float | int | bool


class MasterError(RuntimeError):
    """A co-simulation that could not be set up or could not finish (one clear line, then the FMU log)."""


class Starts(Mapping[str, StartValue]):
    """Start values by variable name, read-only (a copy of what it was made from)."""

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, StartValue] | None = None) -> None:
        self._values = dict(values or {})

    def __getitem__(self, name: str) -> StartValue:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return repr(self._values)

    def __hash__(self) -> int:
        return hash(frozenset(self._values.items()))

    def __reduce__(self):  # pickled for Dask workers and the sweep runner's child
        return (Starts, (self._values,))


@dataclass(frozen=True)
class Component:
    """An FMU instance: its name in the system, the .fmu file, and start values by variable name."""

    name: str
    fmu: Path | str
    start: Mapping[str, StartValue] = field(default_factory=Starts)

    def __post_init__(self) -> None:
        if not isinstance(self.start, Starts):
            object.__setattr__(self, "start", Starts(self.start))

    def with_start(self, values: Mapping[str, StartValue]) -> Component:
        """This component with the start values `values` set (over its own)."""
        return replace(self, start=Starts({**self.start, **values}))


@dataclass(frozen=True)
class Connection:
    """`src` output -> `dst` input, each "instance.variable"."""

    src: str
    dst: str

    @classmethod
    def parse(cls, text: str) -> Connection:
        """From "plant.xb -> controller.xb"."""
        parts = [p.strip() for p in text.split("->")]
        if len(parts) != 2 or not all("." in p for p in parts):
            raise MasterError(f"connection {text!r}: expected 'instance.variable -> instance.variable'")
        return cls(parts[0], parts[1])

    def ends(self) -> tuple[str, str, str, str]:
        """(source instance, source variable, destination instance, destination variable)."""
        si, sv = self.src.split(".", 1)
        di, dv = self.dst.split(".", 1)
        return si, sv, di, dv
