"""Scenario files (TOML): FMUs, start values, connections, experiment and output options.

Sections and keys (anything else is an error naming the key):
    [experiment] start_time, stop_time, step (s), algorithm ("gauss-seidel" | "jacobi"), order
    [output]     csv, plot (paths, relative to the working directory), every (log every N-th point)
    [components.NAME] fmu (a named FMU or a path relative to the scenario file), [components.NAME.start]
    [connections] links = ["inst.var -> inst.var", ...]

Named FMUs are names (without ".fmu") that the caller knows how to provide, e.g. FMUs it builds:
`load` keeps them as names and `resolve` points them at files.
"""

from __future__ import annotations

import tomllib
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .system import Component, Connection, MasterError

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
    csv: str | None = None
    plot: str | None = None
    every: int = 1
    source: str = "<scenario>"
    named_fmus: set[str] = field(default_factory=set)  # FMUs given by name, not yet resolved to files


def _check_keys(where: str, table: dict, allowed: set[str], source: str) -> None:
    unknown = set(table) - allowed
    if unknown:
        raise ScenarioError(
            f"{source}: unknown key(s) {', '.join(sorted(unknown))} in [{where or 'top level'}]; "
            f"allowed: {', '.join(sorted(allowed))}"
        )


def load(path: str | Path, named: Collection[str] = ()) -> Scenario:
    """Read a scenario file; FMUs whose name is in `named` stay names (see `resolve`)."""
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"scenario file {p} does not exist")
    return parse(p.read_text(), str(p), p.resolve().parent, named)


def parse(text: str, source: str, base: Path, named: Collection[str] = ()) -> Scenario:
    """A scenario from its TOML text; `source` names it in errors, FMU paths are relative to `base`."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML ({exc})") from None
    _check_keys("", doc, _KEYS[""], source)
    exp, out = doc.get("experiment", {}), doc.get("output", {})
    _check_keys("experiment", exp, _KEYS["experiment"], source)
    _check_keys("output", out, _KEYS["output"], source)
    _check_keys("connections", doc.get("connections", {}), _KEYS["connections"], source)
    comps, by_name = [], set()
    for name, table in doc.get("components", {}).items():
        _check_keys(f"components.{name}", table, _KEYS["component"], source)
        if "fmu" not in table:
            raise ScenarioError(
                f"{source}: [components.{name}] needs fmu = a named FMU ({', '.join(named) or 'none'}) or a path"
            )
        fmu = table["fmu"]
        if fmu in named:
            by_name.add(fmu)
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
        comps,
        links,
        start_time=float(exp.get("start_time", 0.0)),
        stop_time=float(exp.get("stop_time", 30.0)),
        step=float(exp.get("step", 1e-3)),
        algorithm=exp.get("algorithm", "gauss-seidel"),
        order=exp.get("order"),
        csv=out.get("csv"),
        plot=out.get("plot"),
        every=int(out.get("every", 1)),
        source=source,
        named_fmus=by_name,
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
        if not isinstance(value, (int, float, bool)) or value != value:  # value != value: NaN
            raise ScenarioError(f"--set {text!r}: {raw.strip()!r} is not a number (NaN neither) or true/false")
        by_name[inst].start[var] = value


def resolve(scenario: Scenario, paths: Mapping[str, Path]) -> None:
    """Point the components that name an FMU at its file (paths: name -> file)."""
    missing = sorted(scenario.named_fmus - set(paths))
    if missing:
        raise ScenarioError(f"{scenario.source}: no file for the named FMU(s) {', '.join(missing)}")
    for comp in scenario.components:
        if comp.fmu in scenario.named_fmus:
            comp.fmu = str(paths[comp.fmu])
    scenario.named_fmus = set()
