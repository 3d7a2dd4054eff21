"""The built-in FMUs in scenarios: the paper case's scenario file, scenarios read with the built-in
FMUs kept as names, and those names resolved to FMUs built (when missing or stale) under a build
folder, as FMI 2.0 or 3.0 names their variables. Each function returns a new Scenario.

Paper case: goal (0, 0.35) m, d = 0.05 m, l = 0.238 m, |mu3| = 2 rad/s, h = 1 ms, 30 s. Every
default comes from the library's dataclasses (PlantParams, InitialPose, ControllerParams); the
built-in scenario file restates them, and a test checks that it agrees.
"""

from __future__ import annotations

import importlib
from collections.abc import Collection
from importlib import resources
from pathlib import Path

from ..cosim import scenario as scenarios
from ..cosim.scenario import Scenario
from ..cosim.system import Connection
from ..fmu import cbuild
from ..fmu.build import FMUS, STANDARDS, build_fmus
from .outputs import default_csv


def load_scenario(path: str | Path | None = None) -> Scenario:
    """A scenario file, or the built-in paper case when path is None; the built-in FMUs stay names.
    Its CSV is the one its [output] names, else `outputs.default_csv(path)`: a copied scenario writes
    its own."""
    if path is None:
        text = resources.files("ballplate.analysis").joinpath("scenarios", "paper.toml").read_text()
        sc = scenarios.parse(text, "<built-in paper>", Path.cwd(), FMUS)
    else:
        sc = scenarios.load(path, FMUS)
    return sc if sc.csv is not None else sc.replace(csv=str(default_csv(path)))


def fmu_folder(build_dir: str | Path, fmi: int = 2, native: bool = False) -> Path:
    """Where the built-in FMUs of FMI version `fmi` are built under a build folder: it, or it/fmi3;
    with `native`, where the native ones are: it/native, or it/native/fmi3."""
    return cbuild.native_folder(build_dir, fmi) if native else Path(build_dir) / STANDARDS[fmi].folder


def built_in_fmus(build_dir: str | Path, fmi: int = 2, native: bool = False) -> dict[str, Path]:
    """model -> the built-in FMU of FMI version `fmi` under build_dir, built if missing or stale: the
    pythonfmu kind (BUILD_DIR, FMI 3.0 BUILD_DIR/fmi3), or with `native` the native kind of every
    model whose C adapter exists (BUILD_DIR/native, .../native/fmi3; cbuild.NativeBuildError if it
    cannot be built) and the pythonfmu kind of the others."""
    fmus = build_fmus(fmu_folder(build_dir, fmi), fmi=fmi)
    if native:
        fmus.update(cbuild.build_natives(build_dir, fmi=fmi))
    return fmus


def resolve_fmus(sc: Scenario, build_dir: str | Path, fmi: int = 2, native: bool = False) -> Scenario:
    """The scenario with its built-in FMUs, of FMI version `fmi` (and the native kind where it exists,
    with `native`: `built_in_fmus`), built (if missing or stale) under build_dir and the components
    pointed at them. A scenario names their variables as FMI 2.0 does: for FMI 3.0, the connections
    to and from the members of an array (ball_qw of ball_q) become its elements (ball_q[1])."""
    if not sc.named_fmus:
        return sc
    if fmi == 3:
        sc = for_fmi3(sc)
    return scenarios.resolve(sc, built_in_fmus(build_dir, fmi, native))


def paper_scenario(build_dir: str | Path) -> Scenario:
    """The built-in paper case with its FMUs built into build_dir."""
    return resolve_fmus(load_scenario(), build_dir)


def for_fmi3(sc: Scenario, instances: Collection[str] | None = None) -> Scenario:
    """The scenario with the connections of its built-in FMUs (still names, not resolved; all, or
    those `instances`) named as their FMI 3.0 variants name them: a member of an array (ball_qw of
    ball_q) becomes the array's element (ball_q[1])."""
    models = {
        c.name: c.fmu for c in sc.components if c.fmu in sc.named_fmus and (instances is None or c.name in instances)
    }
    return sc.replace(
        connections=tuple(Connection(_element(c.src, models), _element(c.dst, models)) for c in sc.connections)
    )


def _element(end: str, models: dict[str, str]) -> str:
    """ "inst.var", or "inst.ARRAY[i]" when inst is a built-in FMU and var the i-th member of its ARRAY."""
    inst, var = end.split(".", 1)
    for array, members in (array_members(models[inst]) if inst in models else {}).items():
        if var in members:
            return f"{inst}.{array}[{members.index(var) + 1}]"
    return end


def array_members(model: str) -> dict[str, tuple[str, ...]]:
    """The arrays of a built-in FMU as FMI 3.0 declares them: array name -> its members' FMI 2.0 names."""
    adapter = importlib.import_module(f"ballplate.fmu.adapters.{Path(FMUS[model]).stem}")
    return {name: members for name, (_, members) in getattr(adapter, model).ARRAYS.items()}


def for_jacobi(sc: Scenario) -> Scenario:
    """The scenario stepped Jacobi-style (as SSP importers step). The controller needs no setting for
    it: it detects that its command acts one step late (ControllerParams.command_delay)."""
    return sc.replace(algorithm="jacobi")
