"""SSP 1.0 package of a scenario's coupled system, for FMI/SSP tools (fmpy.ssp, libcosim, ...).

`export_ssp` writes NAME.ssp: SystemStructure.ssd with every component, a connector for every
parameter, input and output (with units), every connection of the scenario, the start values as
inline parameter bindings, a default experiment (start, stop, and the fixed step as an OSP
annotation that libcosim reads), and the FMUs under resources/. SSP importers step Jacobi-style.
FMI 3.0 components get the SSP 1.0 type of each variable (Float64: Real, Int32 and UInt64:
Integer); SSP 1.0 has no arrays, so an FMI 3.0 array variable has no connector, and a connection to
or from one of its elements cannot be written: `unconnectable` lists those, `export_ssp` leaves them out
and names them in the system's description.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, register_namespace, tostring

from .scenario import Scenario
from .system import Component

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
for _prefix, _uri in NS.items():
    register_namespace(_prefix, _uri)
KINDS = {"parameter": "parameter", "input": "input", "output": "output"}


def _q(tag: str) -> str:
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


# the SSP 1.0 connector type of each FMI 2.0 and 3.0 type (SSP 1.0 knows Real, Integer, Boolean, String)
SSP_TYPES = {
    "Real": "Real",
    "Integer": "Integer",
    "Boolean": "Boolean",
    "String": "String",
    "Float64": "Real",
    "Float32": "Real",
    **{t: "Integer" for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")},
}


def _value_text(value, vtype: str) -> str:
    if vtype == "Real":
        return repr(float(value))
    if vtype == "Integer":
        return str(int(value))
    return "true" if value else "false"


def _has_connector(v) -> bool:
    """Whether a model variable gets an SSP 1.0 connector: a parameter, input or output of an SSP 1.0
    type that is no array."""
    return v.causality in KINDS and not getattr(v, "dimensions", None) and v.type in SSP_TYPES


def connectors(fmu: Path | str) -> set[str]:
    """The names of the variables of an FMU that get an SSP 1.0 connector."""
    from fmpy import read_model_description

    return {v.name for v in read_model_description(str(fmu)).modelVariables if _has_connector(v)}


def unconnectable(sc: Scenario, fmu_paths: dict[str, Path]) -> list:
    """The scenario's connections with an end that has no SSP 1.0 connector (an element of an FMI 3.0
    array, such as plant.ball_q_sensed[1]), in the scenario's order."""
    names = {inst: connectors(path) for inst, path in fmu_paths.items()}
    out = []
    for c in sc.connections:
        si, sv, di, dv = c.ends()
        if sv not in names.get(si, set()) or dv not in names.get(di, set()):
            out.append(c)
    return out


def left_out_text(left_out: list) -> str:
    """The sentence of an SSP's description that names the connections it leaves out."""
    return LEFT_OUT + ", ".join(f"{c.src} -> {c.dst}" for c in left_out) + "."


LEFT_OUT = "Not connected, as SSP 1.0 has no arrays: "


def system_description(sc: Scenario, fmu_paths: dict[str, Path], name: str, description: str = "") -> bytes:
    """The SystemStructure.ssd of scenario `sc` whose components use the FMUs in fmu_paths (instance -> file)."""
    from fmpy import read_model_description

    root = Element(_q("ssd:SystemStructureDescription"), {"version": "1.0", "name": name})
    left_out = unconnectable(sc, fmu_paths)
    if left_out:
        description = (f"{description.rstrip('.')}. " if description else "") + left_out_text(left_out)
    system = SubElement(
        root, _q("ssd:System"), {"name": name, "description": description} if description else {"name": name}
    )
    elements = SubElement(system, _q("ssd:Elements"))
    units: dict[str, dict[str, str]] = {}
    for comp in sc.components:
        md = read_model_description(str(fmu_paths[comp.name]))
        _add_units(units, md)
        _add_component(elements, comp, md, fmu_paths[comp.name])
    _add_connections(SubElement(system, _q("ssd:Connections")), sc, left_out)
    if units:
        u_el = SubElement(root, _q("ssd:Units"))
        for uname, base in units.items():
            SubElement(SubElement(u_el, _q("ssc:Unit"), {"name": uname}), _q("ssc:BaseUnit"), base)
    _add_experiment(root, sc)
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8")


def _add_units(units: dict[str, dict[str, str]], md) -> None:
    """Add the unit definitions of a model description to `units` (name -> SI base unit exponents)."""
    for u in md.unitDefinitions:
        b = u.baseUnit
        units[u.name] = {
            k: str(getattr(b, k))
            for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
            if b is not None and getattr(b, k)
        }


def _add_component(elements: Element, comp: Component, md, fmu_path: Path | str) -> None:
    """The ssd:Component of instance `comp` (of the FMU fmu_path, described by md) in `elements`: its
    connectors and its start values as inline parameter bindings; ValueError for a start value of a
    variable the FMU does not have."""
    by_name = {v.name: v for v in md.modelVariables}
    unknown = sorted(set(comp.start) - set(by_name))
    if unknown:
        raise ValueError(f"{comp.name}: start values for unknown variables {unknown}")
    el = SubElement(
        elements,
        _q("ssd:Component"),
        {"name": comp.name, "type": "application/x-fmu-sharedlibrary", "source": f"resources/{Path(fmu_path).name}"},
    )
    listed = SubElement(el, _q("ssd:Connectors"))
    for v in md.modelVariables:
        if not _has_connector(v):
            continue
        kind = SSP_TYPES[v.type]
        c = SubElement(listed, _q("ssd:Connector"), {"name": v.name, "kind": KINDS[v.causality]})
        SubElement(c, _q(f"ssc:{kind}"), {"unit": v.unit} if kind == "Real" and v.unit else {})
    if comp.start:
        bindings = SubElement(el, _q("ssd:ParameterBindings"))
        values = SubElement(SubElement(bindings, _q("ssd:ParameterBinding")), _q("ssd:ParameterValues"))
        pset = SubElement(values, _q("ssv:ParameterSet"), {"version": "1.0", "name": f"{comp.name}_start"})
        params = SubElement(pset, _q("ssv:Parameters"))
        for var, value in comp.start.items():
            vtype = SSP_TYPES[by_name[var].type]
            p = SubElement(params, _q("ssv:Parameter"), {"name": var})
            SubElement(p, _q(f"ssv:{vtype}"), {"value": _value_text(value, vtype)})


def _add_connections(connections: Element, sc: Scenario, left_out: list) -> None:
    """An ssd:Connection in `connections` for each connection of the scenario not in left_out."""
    for c in sc.connections:
        if c in left_out:
            continue
        si, sv, di, dv = c.ends()
        SubElement(
            connections,
            _q("ssd:Connection"),
            {"startElement": si, "startConnector": sv, "endElement": di, "endConnector": dv},
        )


def _add_experiment(root: Element, sc: Scenario) -> None:
    """The ssd:DefaultExperiment: start and stop time (s), and the fixed step (s) as an OSP annotation."""
    exp = SubElement(
        root, _q("ssd:DefaultExperiment"), {"startTime": repr(sc.start_time), "stopTime": repr(sc.stop_time)}
    )
    ann = SubElement(
        SubElement(exp, _q("ssd:Annotations")), _q("ssc:Annotation"), {"type": "com.opensimulationplatform"}
    )
    SubElement(SubElement(ann, _q("osp:Algorithm")), _q("osp:FixedStepAlgorithm"), {"baseStepSize": repr(sc.step)})


def export_ssp(sc: Scenario, fmu_paths: dict[str, Path], dest: Path | str, description: str = "") -> Path:
    """Write the SSP of scenario `sc` (instance -> FMU file in fmu_paths) to dest; returns its path."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    ssd = system_description(sc, fmu_paths, dest.stem, description)
    tmp = dest.with_name(dest.stem + ".tmp.ssp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for path in dict.fromkeys(Path(p) for p in fmu_paths.values()):
            z.write(path, f"resources/{path.name}")
    tmp.replace(dest)
    return dest
