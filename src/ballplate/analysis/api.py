"""One call that runs a scenario and returns its result, as FMPy's `simulate_fmu` runs an FMU:

    import ballplate

    result = ballplate.simulate(stop_time=15.0, start={"plant.xb0": 0.01})
    print(result.converged, result.summary.t_1e6)  # True, s to |chi| <= 1e-6
    x = result["plant.xb"]                          # m, one value a logged row

It is what `ballplate simulate` runs (the command is a thin layer on it), built from the paper
case's pieces (case.py): the scenario (default: the built-in paper case) with its start values and
settings overridden, the built-in FMUs built when missing or stale, the run streamed, summarised and
drawn by `case.run_and_summarise`. Unlike the command, it writes no file unless asked: `csv` and
`plot` name them (True: where the command writes them).
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cosim.scenario import Scenario, apply_overrides
from ..fmu.build import DEFAULT_DEST, STANDARDS
from . import case
from .results import Summary
from .runlimits import MAX_STEPS, PLOT_SUFFIXES, check_steps

__all__ = ["MAX_STEPS", "PLOT_SUFFIXES", "Result", "simulate"]

ALGORITHMS = ("gauss-seidel", "jacobi")


@dataclass(frozen=True, eq=False)
class Result:
    """A run of `simulate`: its columns and rows, its summary, the files written.

    `data` is a 2-D float64 array, one row per logged communication point and one column per name
    of `columns` (time in s first, then "instance.variable" in the FMU's units; Booleans and
    Integers as 0.0, 1.0, ...): the values of the CSV the run writes, to the last bit. It has no
    rows when the call was made with keep=False; after a resume, the rows after the checkpoint.
    `result["plant.xb"]` is one column.
    """

    columns: tuple[str, ...]
    data: np.ndarray = field(repr=False)
    summary: Summary
    csv: Path | None  # the CSV written (and NAME.run.json beside it), None if none was asked for
    plot: Path | None  # the figure drawn, None if none was asked for
    steps: int  # communication steps this call made
    scenario: Scenario = field(repr=False)  # as run: overrides applied, FMUs resolved to files
    whole_run: bool = True  # False: a resumed run whose summary is of the resumed part only (see `partial`)
    partial: str = ""  # why the summary is of the resumed part only
    seconds: dict[str, float] = field(default_factory=dict, repr=False)  # wall s: setup (build check), run, plot
    timings: dict[str, float] = field(default_factory=dict, repr=False)  # the master's s: load, init, run, csv

    @property
    def converged(self) -> bool:
        """Whether the controller stopped at the goal (the summary's `converged`)."""
        return self.summary.converged

    def __getitem__(self, name: str) -> np.ndarray:
        """The column `name` ("time" or "instance.variable") of `data`; KeyError naming the columns."""
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}") from None


def simulate(
    scenario: str | Path | None = None,
    *,
    stop_time: float | None = None,
    step: float | None = None,
    start: Mapping[str, float | int | bool] | Iterable[str] | None = None,
    fmi: int = 2,
    algorithm: str | None = None,
    order: str | Sequence[str] | None = None,
    every: int | None = None,
    csv: str | Path | bool = False,
    plot: str | Path | bool = False,
    build_dir: str | Path = DEFAULT_DEST,
    keep: bool = True,
    checkpoint: str | Path | None = None,
    resume: str | Path | None = None,
    progress: Callable[[float], None] | None = None,
) -> Result:
    """Co-simulate a scenario and return its rows and summary.

    Args:
        scenario: a scenario TOML file; None: the built-in paper case (goal (0, 0.35) m, h = 1 ms, 30 s).
        stop_time: simulated time to stop at, s; step: the communication step h, s; algorithm:
            "gauss-seidel" or "jacobi"; every: log every N-th communication point; order: the
            Gauss-Seidel stepping order, a list or "plant,controller". None: the scenario's.
        start: start values to override, {"instance.variable": value} (a number or a bool, in the
            variable's unit), or the command line's "instance.variable=value" texts (`--set`).
        fmi: the FMI version of the built-in FMUs, 2 or 3.
        csv: False: no CSV; True: the scenario's [output] csv, else results/NAME.csv (where `ballplate
            simulate` writes it); or a path ending in .csv. NAME.run.json is written beside it.
        plot: False: no figure; True: the scenario's [output] plot, else the CSV's name with .png; or a
            .png, .pdf or .svg path. Needs `csv`.
        build_dir: where the built-in FMUs are built when missing or stale (FMI 3.0: its fmi3/).
        keep: hold the rows in `Result.data` (False: constant memory, no rows; the CSV has them).
            Without `csv` they pass through a temporary CSV, removed before the call returns.
        checkpoint: a file to write the FMU states to at the end; resume: one to continue from.
        progress: called with the fraction done (0 to 1) as the run goes.

    Raises:
        ValueError: a bad argument (of the wrong kind or out of range), or a stop time and step
            giving less than 1 or more than MAX_STEPS steps: one line naming it, before any build.
        MasterError: a scenario that cannot be used (ScenarioError, also for a bad "--set" text), or
            a run that cannot start or finish (an unknown variable, an FMU's error).
        BuildError: the FMUs could not be built.
    """
    t0 = time.perf_counter()
    _check_arguments(fmi, keep, progress)
    sc = _scenario(scenario, start, stop_time, step, algorithm, order, every)
    csv_path, png = _outputs(sc, csv, plot, checkpoint, resume)
    case.resolve_fmus(sc, Path(_path("build_dir", build_dir)), fmi)
    setup = time.perf_counter() - t0
    run = case.run_and_summarise(sc, csv_path, png, progress=progress, checkpoint=checkpoint, resume=resume, keep=keep)
    return _result(run, sc, csv_path, keep, setup)


def _result(run: case.CaseRun, sc: Scenario, csv_path: Path | None, keep: bool, setup: float) -> Result:
    """The Result of `simulate` from its run of the scenario `sc` (`setup`: the wall time before the run, s)."""
    columns = tuple(run.result.columns)
    data = run.result.data if keep else np.empty((0, len(columns)))
    return Result(
        columns,
        data,
        run.summary,
        csv_path,
        run.png,
        run.result.steps,
        sc,
        run.whole_run,
        run.partial,
        dict(setup=setup, **run.seconds),
        dict(run.result.timings),
    )


def _scenario(
    scenario: str | Path | None,
    start,
    stop_time: float | None,
    step: float | None,
    algorithm: str | None,
    order,
    every: int | None,
) -> Scenario:
    """The scenario to run: loaded (None: the paper case), its start values and settings overridden, checked."""
    for name, value in (("stop_time", stop_time), ("step", step)):
        if value is not None and not (_is_number(value) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} {value!r}: must be a finite number > 0 s")
    if algorithm is not None and algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm {algorithm!r}: must be {' or '.join(map(repr, ALGORITHMS))}")
    if every is not None and not (
        isinstance(every, numbers.Integral) and not isinstance(every, bool) and 1 <= every <= MAX_STEPS
    ):
        raise ValueError(f"every {every!r}: must be a whole number from 1 to {MAX_STEPS:.0e}")
    order = _order(order)
    sc = case.load_scenario(_path("scenario", scenario) if scenario is not None else None)
    _apply_start(sc, start)
    for name, value in (("stop_time", stop_time), ("step", step), ("algorithm", algorithm), ("order", order)):
        if value is not None:
            setattr(sc, name, float(value) if name in ("stop_time", "step") else value)
    if every is not None:
        sc.every = int(every)
    check_steps(sc.stop_time, sc.step, sc.start_time)
    return sc


def _outputs(
    sc: Scenario,
    csv: str | Path | bool,
    plot: str | Path | bool,
    checkpoint: str | Path | None,
    resume: str | Path | None,
) -> tuple[Path | None, Path | None]:
    """The CSV and the figure to write (None: not asked for), checked against the checkpoint files."""
    csv_path = Path(sc.csv) if csv is True else _output("csv", csv, (".csv",))
    png = _output("plot", plot, PLOT_SUFFIXES)
    if plot is True or png is not None:
        if csv_path is None:
            raise ValueError(f"plot {plot!r}: the figure is drawn from the run's CSV; give csv too (True or a path)")
        png = case.plot_path(sc, csv_path) if plot is True else png
    for name, other in (("checkpoint", checkpoint), ("resume", resume)):
        if other is not None and csv_path is not None and Path(_path(name, other)).resolve() == csv_path.resolve():
            raise ValueError(f"{name} {other}: the run's CSV too; give the CSV or the {name} another name")
    return csv_path, png


def _check_arguments(fmi: int, keep: bool, progress) -> None:
    """ValueError naming the first of these arguments of `simulate` that is of the wrong kind."""
    if fmi not in STANDARDS or isinstance(fmi, bool):
        raise ValueError(f"fmi {fmi!r}: must be {' or '.join(map(str, STANDARDS))}")
    if not isinstance(keep, bool):
        raise ValueError(f"keep {keep!r}: must be True or False")
    if progress is not None and not callable(progress):
        raise ValueError(f"progress {progress!r}: must be a function of the fraction done, or None")


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _path(name: str, value: object) -> str | Path:
    """A path argument: a str or Path that is not empty."""
    if not isinstance(value, (str, Path)) or not str(value).strip():
        raise ValueError(f"{name} {value!r}: must be a path (str or Path), not empty")
    return value


def _output(name: str, value: object, suffixes: tuple[str, ...]) -> Path | None:
    """csv or plot: None for False (and True, which the caller resolves), else the path, checked."""
    if value is False or value is None or value is True:
        return None
    path = Path(_path(name, value))
    if path.suffix.lower() not in suffixes:
        raise ValueError(f"{name} {str(value)!r}: must be False, True or a path ending in {' or '.join(suffixes)}")
    if path.is_dir():
        raise ValueError(f"{name} {str(value)!r}: a folder; give a file name")
    return path


def _order(order: str | Sequence[str] | None) -> list[str] | None:
    """The stepping order as a list of instance names ("plant,controller" split at its commas)."""
    if order is None:
        return None
    names = [n.strip() for n in order.split(",")] if isinstance(order, str) else order
    if not (isinstance(names, Sequence) and names and all(isinstance(n, str) and n for n in names)):
        raise ValueError(
            f"order {order!r}: must list instance names, e.g. ['controller', 'plant'] or 'controller,plant'"
        )
    return list(names)


def _apply_start(sc: Scenario, start: Mapping[str, float | int | bool] | Iterable[str] | None) -> None:
    """Set the start values `start` gives on the scenario's instances (see `simulate`)."""
    if start is None:
        return
    if isinstance(start, str):
        start = [start]
    if not isinstance(start, Mapping):
        texts = list(start) if isinstance(start, Iterable) else None
        if texts is None or not all(isinstance(t, str) for t in texts):
            raise ValueError(
                f"start {start!r}: must be a mapping {{'instance.variable': value}} or 'instance.variable=value' texts"
            )
        apply_overrides(sc, texts)
        return
    by_name = {c.name: c for c in sc.components}
    for key, value in start.items():
        inst, dot, var = (part.strip() for part in key.partition(".")) if isinstance(key, str) else ("", "", "")
        if not (dot and inst and var):
            raise ValueError(f"start {key!r}: expected 'instance.variable', e.g. 'plant.xb0'")
        if inst not in by_name:
            raise ValueError(f"start {key!r}: no instance {inst!r} (instances: {', '.join(by_name)})")
        value = value.item() if isinstance(value, np.generic) else value
        if not isinstance(value, (bool, int, float)) or (isinstance(value, float) and math.isnan(value)):
            raise ValueError(f"start {key!r}: {value!r} is not a number (NaN neither) or True/False")
        by_name[inst].start[var] = value
