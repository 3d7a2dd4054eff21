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

import dataclasses
import tomllib
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

from .options import EXPERIMENT, RunOptions
from .system import Component, Connection, MasterError, StartValue

_KEYS = {
    "": {"experiment", "output", "components", "connections"},
    "experiment": {"start_time", "stop_time", "step", "algorithm", "order"},
    "output": {"csv", "plot", "every"},
    "component": {"fmu", "start"},
    "connections": {"links"},
}


class ScenarioError(MasterError):
    """A scenario file that cannot be used as written."""


@dataclass(frozen=True)
class Scenario:
    """A co-simulation to run: what the master needs (components, connections, the experiment),
    plus where to write the results. Never changed: `replace`, `with_starts`, `apply_overrides` and
    `resolve` return a new one. Its experiment is as the file gives it; `options` checks it."""

    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    start_time: float = 0.0
    stop_time: float = 30.0
    step: float = 1e-3
    algorithm: str = "gauss-seidel"
    order: tuple[str, ...] | None = None
    csv: str | None = None
    plot: str | None = None
    every: int = 1
    source: str = "<scenario>"
    named_fmus: frozenset[str] = frozenset()  # FMUs given by name, not yet resolved to files

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "components", tuple(self.components))
        set_(self, "connections", tuple(self.connections))
        set_(self, "named_fmus", frozenset(self.named_fmus))
        if isinstance(self.order, list):
            set_(self, "order", tuple(self.order))

    def replace(self, **changes) -> Scenario:
        """This scenario with the fields `changes` names changed."""
        return dataclasses.replace(self, **changes)

    def with_starts(self, values: Mapping[str, Mapping[str, StartValue]]) -> Scenario:
        """This scenario with start values set per instance, e.g. {"plant": {"xb0": 0.01}}; ScenarioError
        for an instance it does not have."""
        unknown = sorted(set(values) - {c.name for c in self.components})
        if unknown:
            raise ScenarioError(f"{self.source}: no instance {unknown[0]!r} (instances: {self.instances()})")
        return self.replace(
            components=tuple(c.with_start(values[c.name]) if c.name in values else c for c in self.components)
        )

    def instances(self) -> str:
        """The instance names, as error messages list them: "plant, controller"."""
        return ", ".join(c.name for c in self.components)

    def options(self, **changes) -> RunOptions:
        """The options of a run of this scenario, checked: its experiment (start_time, stop_time, step,
        algorithm, order, every), with the RunOptions fields `changes` gives (an experiment field given
        as None: the scenario's). ValueError as RunOptions gives it."""
        given = {name: value for name, value in changes.items() if value is not None or name not in EXPERIMENT}
        return RunOptions(**{**{name: getattr(self, name) for name in EXPERIMENT}, **given})

    def as_run(self, options: RunOptions) -> Scenario:
        """This scenario with the experiment of `options`: the record of what a run of it ran."""
        return self.replace(**options.experiment())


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
        tuple(comps),
        tuple(links),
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


def apply_overrides(scenario: Scenario, overrides: list[str]) -> Scenario:
    """The scenario with `instance.variable=value` overrides of its start values (value parsed as TOML)."""
    by_name = {c.name for c in scenario.components}
    values: dict[str, dict[str, StartValue]] = {}
    for text in overrides:
        key, sep, raw = text.partition("=")
        inst, dot, var = key.strip().partition(".")
        if not sep or not dot or not var:
            raise ScenarioError(f"--set {text!r}: expected instance.variable=value, e.g. plant.xb0=0.01")
        if inst not in by_name:
            raise ScenarioError(f"--set {text!r}: no instance {inst!r} (instances: {scenario.instances()})")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            raise ScenarioError(f"--set {text!r}: {raw.strip()!r} is not a number or true/false") from None
        if not isinstance(value, (int, float, bool)) or value != value:  # value != value: NaN
            raise ScenarioError(f"--set {text!r}: {raw.strip()!r} is not a number (NaN neither) or true/false")
        values.setdefault(inst, {})[var] = value
    return scenario.with_starts(values)


def resolve(scenario: Scenario, paths: Mapping[str, Path]) -> Scenario:
    """The scenario with the components that name an FMU pointed at its file (paths: name -> file)."""
    missing = sorted(scenario.named_fmus - set(paths))
    if missing:
        raise ScenarioError(f"{scenario.source}: no file for the named FMU(s) {', '.join(missing)}")
    components = tuple(
        dataclasses.replace(c, fmu=str(paths[c.fmu])) if c.fmu in scenario.named_fmus else c
        for c in scenario.components
    )
    return scenario.replace(components=components, named_fmus=frozenset())
