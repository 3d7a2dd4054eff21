"""What a co-simulated system is made of: components, connections; and the master's error."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


class MasterError(RuntimeError):
    """A co-simulation that could not be set up or could not finish (one clear line, then the FMU log)."""


@dataclass
class Component:
    """An FMU instance: its name in the system, the .fmu file, and start values by variable name."""

    name: str
    fmu: Path | str
    start: dict[str, float | int | bool] = field(default_factory=dict)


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
