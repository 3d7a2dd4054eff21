"""Scenario files (TOML): FMUs, start values, connections, experiment and output options.

Sections and keys (anything else is an error naming the key):
    [experiment] start_time, stop_time, step (s), algorithm ("gauss-seidel" | "jacobi"), order
    [output]     csv, plot (paths, relative to the working directory), every (log every N-th point)
    [components.NAME] fmu (built-in name or path relative to the scenario file), [components.NAME.start]
    [connections] links = ["inst.var -> inst.var", ...]
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .master import Component, Connection, MasterError

BUILTIN = "paper"
_KEYS = {
    "": {"experiment", "output", "components", "connections"},
    "experiment": {"start_time", "stop_time", "step", "algorithm", "order"},
    "output": {"csv", "plot", "every"},
    "component": {"fmu", "start"},
    "connections": {"links"},
}


class ScenarioError(MasterError):
    """A scenario file that cannot be used as written."""


@dataclass
class Scenario:
    """A co-simulation to run: what the master needs, plus where to write the results."""

    components: list[Component]
    connections: list[Connection]
    start_time: float = 0.0
    stop_time: float = 30.0
    step: float = 1e-3
    algorithm: str = "gauss-seidel"
    order: list[str] | None = None
    csv: str | None = "results/paper.csv"
    plot: str | None = "results/paper.png"
    every: int = 1
    source: str = "<built-in paper>"
    builtin_fmus: set[str] = field(default_factory=set)


def _check_keys(where: str, table: dict, allowed: set[str], source: str) -> None:
    unknown = set(table) - allowed
    if unknown:
        raise ScenarioError(f"{source}: unknown key(s) {', '.join(sorted(unknown))} in [{where or 'top level'}]; "
                            f"allowed: {', '.join(sorted(allowed))}")


def load(path: str | Path | None = None) -> Scenario:
    """Read a scenario file, or the built-in paper case when path is None."""
    if path is None:
        text = resources.files("ballplate").joinpath("scenarios", f"{BUILTIN}.toml").read_text()
        source, base = "<built-in paper>", Path.cwd()
    else:
        p = Path(path)
        if not p.is_file():
            raise ScenarioError(f"scenario file {p} does not exist")
        text, source, base = p.read_text(), str(p), p.resolve().parent
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML ({exc})") from None
    _check_keys("", doc, _KEYS[""], source)
    exp, out = doc.get("experiment", {}), doc.get("output", {})
    _check_keys("experiment", exp, _KEYS["experiment"], source)
    _check_keys("output", out, _KEYS["output"], source)
    _check_keys("connections", doc.get("connections", {}), _KEYS["connections"], source)
    comps, builtin = [], set()
    from .build import FMUS

    for name, table in doc.get("components", {}).items():
        _check_keys(f"components.{name}", table, _KEYS["component"], source)
        if "fmu" not in table:
            raise ScenarioError(f"{source}: [components.{name}] needs fmu = \"BallPlatePlant\" or a path")
        fmu = table["fmu"]
        if fmu in FMUS:
            builtin.add(fmu)
        else:
            fmu = str((base / fmu).resolve()) if not Path(fmu).is_absolute() else fmu
        comps.append(Component(name, fmu, dict(table.get("start", {}))))
    if not comps:
        raise ScenarioError(f"{source}: no [components.NAME] tables")
    try:
        links = [Connection.parse(s) for s in doc.get("connections", {}).get("links", [])]
    except MasterError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return Scenario(
        comps, links,
        start_time=float(exp.get("start_time", 0.0)), stop_time=float(exp.get("stop_time", 30.0)),
        step=float(exp.get("step", 1e-3)), algorithm=exp.get("algorithm", "gauss-seidel"),
        order=exp.get("order"), csv=out.get("csv"), plot=out.get("plot"), every=int(out.get("every", 1)),
        source=source, builtin_fmus=builtin,
    )


def apply_overrides(scenario: Scenario, overrides: list[str]) -> None:
    """Apply `instance.variable=value` overrides to the start values (value parsed as TOML)."""
    by_name = {c.name: c for c in scenario.components}
    for text in overrides:
        key, sep, raw = text.partition("=")
        inst, dot, var = key.strip().partition(".")
        if not sep or not dot or not var:
            raise ScenarioError(f"--set {text!r}: expected instance.variable=value, e.g. plant.xb0=0.01")
        if inst not in by_name:
            raise ScenarioError(f"--set {text!r}: no instance {inst!r} (instances: {', '.join(by_name)})")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            raise ScenarioError(f"--set {text!r}: {raw.strip()!r} is not a number or true/false") from None
        by_name[inst].start[var] = value


def resolve_fmus(scenario: Scenario, build_dir: Path) -> None:
    """Build the built-in FMUs the scenario names (if missing or stale) and point the components at them."""
    if not scenario.builtin_fmus:
        return
    from .build import build_fmus

    paths = build_fmus(build_dir)
    for comp in scenario.components:
        if comp.fmu in paths:
            comp.fmu = str(paths[comp.fmu])
