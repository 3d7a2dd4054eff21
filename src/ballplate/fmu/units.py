"""Units of the FMU variables: the unit names used and their SI base-unit exponents."""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

UNITS = ("m", "rad", "rad/s", "s", "m/s", "m/rad", "1")
# SI base-unit exponents of each unit, for <UnitDefinitions>
BASE_UNITS = {"m": {"m": "1"}, "rad": {"rad": "1"}, "rad/s": {"rad": "1", "s": "-1"}, "s": {"s": "1"},
              "m/s": {"m": "1", "s": "-1"}, "m/rad": {"m": "1", "rad": "-1"}, "1": {}}


def add_units(root: Element, units: dict[str, str]) -> None:
    """Add <UnitDefinitions> after <CoSimulation> and unit= on each Real of a model description.

    units: variable name -> unit name (one of UNITS).
    """
    unknown = sorted(set(units.values()) - set(UNITS))
    if unknown:
        raise ValueError(f"units {unknown} are not among {UNITS}")
    definitions = Element("UnitDefinitions")
    for u in sorted(set(units.values()), key=UNITS.index):
        SubElement(SubElement(definitions, "Unit", name=u), "BaseUnit", BASE_UNITS[u])
    root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
    for sv in root.find("ModelVariables"):
        unit = units.get(sv.get("name"))
        real = sv.find("Real")
        if unit is not None and real is not None:
            real.set("unit", unit)
