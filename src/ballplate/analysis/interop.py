"""The components for other tools: the SSP of a scenario as SSP importers run it, and validation
of FMUs (fmpy's validate_fmu) and SSPs (the SSP 1.0 schema)."""

from __future__ import annotations

import zipfile
from pathlib import Path

from ..cosim.ssp import LEFT_OUT, export_ssp
from . import builtin

DESCRIPTION = "ball between floor and board, pantograph plant and time-state controller"


def export_scenario_ssp(
    scenario: str | Path | None, build_dir: Path, out: Path | None = None, fmi: int = 2, native: bool = False
) -> Path:
    """Write the SSP of a scenario (default: the paper case) as SSP importers step it (Jacobi, see
    `builtin.for_jacobi`), with its FMUs (the built-in ones of FMI version `fmi`; with `native` the
    native ones where they exist, `builtin.built_in_fmus`), to out (default BallPlate.ssp beside those
    FMUs: BUILD_DIR/ or BUILD_DIR/fmi3/, with `native` BUILD_DIR/native/ or BUILD_DIR/native/fmi3/)."""
    sc = builtin.resolve_fmus(builtin.for_jacobi(builtin.load_scenario(scenario)), build_dir, fmi, native)
    out = Path(out) if out else builtin.fmu_folder(build_dir, fmi, native) / "BallPlate.ssp"
    return export_ssp(sc, {c.name: Path(c.fmu) for c in sc.components}, out, DESCRIPTION)


def left_out(ssp_path: Path) -> str | None:
    """The sentence of an SSP's description naming the connections SSP 1.0 could not hold, if any."""
    from fmpy.ssp.ssd import read_ssd

    description = read_ssd(str(ssp_path)).system.description or ""
    return description[description.index(LEFT_OUT) :] if LEFT_OUT in description else None


def validate(fmus: list[Path], ssps: list[Path]) -> list[tuple[Path, list[str]]]:
    """The problems found in each FMU and each SSP (empty lists: none)."""
    from fmpy.ssp.ssd import read_ssd
    from fmpy.validation import validate_fmu

    found = [(fmu, _fmu_problems(fmu, validate_fmu)) for fmu in fmus]
    for path in ssps:
        try:
            ssd = read_ssd(str(path), validate=True)  # the SSP 1.0 schema
            with zipfile.ZipFile(path) as z:
                members = set(z.namelist())
            problems = [
                f"component source {c.source} is not in the SSP" for c in ssd.system.elements if c.source not in members
            ]
            problems += _connection_problems(ssd.system)
        except Exception as exc:
            problems = [str(exc)]
        found.append((path, problems))
    return found


def _connection_problems(system) -> list[str]:
    """Each connection of an SSD system whose element or connector is not declared in it."""
    declared = {e.name: {c.name for c in e.connectors} for e in system.elements}
    problems = []
    for c in system.connections:
        for element, connector in ((c.startElement, c.startConnector), (c.endElement, c.endConnector)):
            if element not in declared:
                problems.append(
                    f"connection {c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector}: "
                    f"no element {element}"
                )
            elif connector not in declared[element]:
                problems.append(
                    f"connection {c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector}: "
                    f"{element} has no connector {connector}"
                )
    return problems


def _fmu_problems(fmu: Path, validate_fmu) -> list[str]:
    """fmpy's problems with an FMU file, or why it is not an FMU at all."""
    if not zipfile.is_zipfile(fmu):
        return ["not an FMU: not a zip archive"]
    try:
        return list(validate_fmu(str(fmu)))
    except Exception as exc:  # fmpy raises for what it cannot read at all
        return [f"not a readable FMU: {exc}"]
