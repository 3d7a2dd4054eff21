"""What a run was made of, kept beside its CSV as NAME.run.json: the scenario (components, start
values, connections, experiment) and each FMU file's identity (model, GUID, generation tool,
version, build digest, SHA-256). Written before the run starts, so a failed run has it too;
read by `ballplate animate` and `ballplate report` for the geometry, the goal and the page."""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

from .. import __version__
from ..cosim.master import Component, Connection
from ..cosim.scenario import Scenario
from ..fmu.build import DIGEST_NAME


def info_path(csv: str | Path) -> Path:
    """NAME.run.json beside NAME.csv (also for NAME.partial.csv)."""
    csv = Path(csv)
    stem = csv.name.removesuffix(".csv").removesuffix(".partial")
    return csv.with_name(f"{stem}.run.json")


def fmu_identity(path: str | Path) -> dict:
    """Model identifier, GUID, generation tool, version, build digest and SHA-256 of an FMU file
    (for a file that is not a readable FMU: its name as the model, and why; the run then reports it)."""
    from fmpy import read_model_description

    found = dict(
        file=str(path),
        model=Path(path).stem,
        guid=None,
        generation_tool=None,
        version=None,
        build_digest=None,
        sha256=None,
    )
    try:
        md = read_model_description(str(path))
        with zipfile.ZipFile(path) as z:
            digest = z.read(DIGEST_NAME).decode() if DIGEST_NAME in z.namelist() else None
        return dict(
            found,
            model=md.coSimulation.modelIdentifier,
            guid=md.guid,
            generation_tool=md.generationTool,
            version=md.version,
            build_digest=digest,
            sha256=hashlib.sha256(Path(path).read_bytes()).hexdigest(),
        )
    except Exception as exc:  # not our business here: the master refuses the file with a clear message
        return dict(found, error=f"not a readable FMU ({exc})")


def write_run_info(csv: str | Path, sc: Scenario) -> Path:
    """Write NAME.run.json for a run of scenario `sc` (FMUs resolved to files) logged to csv."""
    doc = dict(
        ballplate=__version__,
        source=sc.source,
        experiment=dict(
            start_time=sc.start_time,
            stop_time=sc.stop_time,
            step=sc.step,
            algorithm=sc.algorithm,
            order=sc.order,
            every=sc.every,
        ),
        components=[dict(name=c.name, start=dict(c.start), **fmu_identity(c.fmu)) for c in sc.components],
        connections=[f"{c.src} -> {c.dst}" for c in sc.connections],
    )
    path = info_path(csv)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1))
    return path


def read_run_info(csv: str | Path) -> dict | None:
    """The run information beside a CSV, or None if there is none (or it is not readable)."""
    try:
        return json.loads(info_path(csv).read_text())
    except (OSError, ValueError):
        return None


def scenario_of(info: dict | None) -> Scenario:
    """The scenario recorded in run information (an empty one for None): what `roles` reads its
    goal and geometry from."""
    if info is None:
        return Scenario([], [])
    comps = [Component(c["name"], c["model"], dict(c["start"])) for c in info["components"]]  # FMUs by model
    return Scenario(comps, [Connection.parse(s) for s in info["connections"]], source=info["source"])
