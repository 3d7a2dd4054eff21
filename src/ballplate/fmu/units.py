"""Units of the FMU variables: the unit names used and their SI base-unit exponents."""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

UNITS = ("m", "rad", "rad/s", "s", "m/s", "m/rad", "deg", "1")
# SI base-unit exponents of each unit, for <UnitDefinitions>
BASE_UNITS = {
    "m": {"m": "1"},
    "rad": {"rad": "1"},
    "rad/s": {"rad": "1", "s": "-1"},
    "s": {"s": "1"},
    "m/s": {"m": "1", "s": "-1"},
    "m/rad": {"m": "1", "rad": "-1"},
    "deg": {"rad": "1", "factor": "0.017453292519943295"},
    "1": {},
}  # deg: pi / 180 rad


def add_units(root: Element, units: dict[str, str], elements: dict[str, Element], after: str) -> None:
    """Add <UnitDefinitions> after the element `after` of a model description (the same in FMI 2.0
    and 3.0) and unit= on each variable's element that carries it (FMI 2.0: its <Real>; 3.0: its
    <Float64>).

    units: variable name -> unit name (one of UNITS); elements: variable name -> its element.
    """
    unknown = sorted(set(units.values()) - set(UNITS))
    if unknown:
        raise ValueError(f"units {unknown} are not among {UNITS}")
    definitions = Element("UnitDefinitions")
    for u in sorted(set(units.values()), key=UNITS.index):
        SubElement(SubElement(definitions, "Unit", name=u), "BaseUnit", BASE_UNITS[u])
    root.insert(list(root).index(root.find(after)) + 1, definitions)
    for name, element in elements.items():
        if name in units:
            element.set("unit", units[name])
