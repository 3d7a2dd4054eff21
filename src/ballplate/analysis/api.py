"""One call that runs a scenario and returns its result, as FMPy's `simulate_fmu` runs an FMU:

    import ballplate

    result = ballplate.simulate(stop_time=15.0, start={"plant.xb0": 0.01})
    print(result.converged, result.summary.t_1e6)  # True, s to |chi| <= 1e-6
    x = result["plant.xb"]                          # m, one value a logged row

It is what `ballplate simulate` runs (the command is a thin layer on it): the scenario (default:
the built-in paper case) with its start values overridden, the run's options (`RunOptions`, made
and checked once, from the scenario's experiment and the arguments), the built-in FMUs built when
missing or stale (builtin.py), the run streamed, summarised and drawn by `runs.run_and_summarise`.
Unlike the command, it writes no file unless asked: `csv` and `plot` name them (True: where the
command writes them).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cosim.options import MAX_STEPS
from ..cosim.scenario import Scenario, apply_overrides
from ..fmu.build import DEFAULT_DEST, STANDARDS
from . import builtin, runs
from .outputs import PLOT_SUFFIXES, plot_path
from .results import Summary

__all__ = ["MAX_STEPS", "PLOT_SUFFIXES", "Result", "simulate"]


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
    native: bool = False,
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
        stop_time: simulated time to stop at, s; None: the scenario's (30 for the paper case).
        step: the communication step h, s; None: the scenario's (0.001).
        start: start values to override, {"instance.variable": value} (a number or a bool, in the
            variable's unit), or the command line's "instance.variable=value" texts (`--set`).
        fmi: the FMI version of the built-in FMUs, 2 or 3.
        native: the native kind of the built-in FMUs (the model in C, BUILD_DIR/native) for every model
            whose C adapter exists, the pythonfmu kind for the others; False: the pythonfmu kind.
        algorithm: "gauss-seidel" or "jacobi"; None: the scenario's (gauss-seidel).
        order: the Gauss-Seidel stepping order, a list or "plant,controller"; None: the scenario's.
        every: log every N-th communication point; None: the scenario's (1).
        csv: False: no CSV; True: the scenario's [output] csv, else results/NAME.csv (where `ballplate
            simulate` writes it); or a path ending in .csv. NAME.run.json is written beside it.
        plot: False: no figure; True: the scenario's [output] plot, else the CSV's name with .png; or a
            .png, .pdf or .svg path. Needs `csv`.
        build_dir: where the built-in FMUs are built when missing or stale (FMI 3.0: its fmi3/).
        keep: hold the rows in `Result.data` (False: constant memory, no rows; the CSV has them).
            Without `csv` they pass through a temporary CSV, removed before the call returns.
        checkpoint: a file to write the FMU states to at the end.
        resume: a checkpoint file to continue from.
        progress: called with the fraction done (0 to 1) as the run goes.

    Raises:
        ValueError: a bad argument (of the wrong kind or out of range, RunOptions names the master's),
            or a stop time and step giving less than 1 or more than MAX_STEPS steps: one line naming
            it, before any build.
        MasterError: a scenario that cannot be used (ScenarioError, also for a bad "--set" text), or
            a run that cannot start or finish (an unknown variable, an FMU's error).
        BuildError: the FMUs could not be built (NativeBuildError, a BuildError: the native ones).
    """
    t0 = time.perf_counter()
    if fmi not in STANDARDS or isinstance(fmi, bool):
        raise ValueError(f"fmi {fmi!r}: must be {' or '.join(map(str, STANDARDS))}")
    sc = builtin.load_scenario(_path("scenario", scenario) if scenario is not None else None)
    sc = _with_start(sc, start)
    csv_path, png = _outputs(sc, csv, plot)
    options = sc.options(
        stop_time=stop_time,
        step=step,
        algorithm=algorithm,
        order=order,
        every=every,
        csv=csv_path,
        keep=keep,
        checkpoint=checkpoint,
        resume=resume,
        progress=progress,
    )
    if not isinstance(native, bool):
        raise ValueError(f"native {native!r}: must be True or False")
    sc = builtin.resolve_fmus(sc, Path(_path("build_dir", build_dir)), fmi, native)
    setup = time.perf_counter() - t0
    return _result(runs.run_and_summarise(sc, options, png), keep, setup)


def _result(run: runs.SummarisedRun, keep: bool, setup: float) -> Result:
    """The Result of `simulate` from its run (`setup`: the wall time before the run, s)."""
    columns = tuple(run.result.columns)
    data = run.result.data if keep else np.empty((0, len(columns)))
    return Result(
        columns,
        data,
        run.summary,
        run.csv,
        run.png,
        run.result.steps,
        run.scenario,
        run.whole_run,
        run.partial,
        dict(setup=setup, **run.seconds),
        dict(run.result.timings),
    )


def _outputs(sc: Scenario, csv: str | Path | bool, plot: str | Path | bool) -> tuple[Path | None, Path | None]:
    """The CSV and the figure to write (None: not asked for)."""
    csv_path = Path(sc.csv) if csv is True else _output("csv", csv, (".csv",))
    png = _output("plot", plot, PLOT_SUFFIXES)
    if plot is True or png is not None:
        if csv_path is None:
            raise ValueError(f"plot {plot!r}: the figure is drawn from the run's CSV; give csv too (True or a path)")
        png = plot_path(sc, csv_path) if plot is True else png
    return csv_path, png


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


def _with_start(sc: Scenario, start: Mapping[str, float | int | bool] | Iterable[str] | None) -> Scenario:
    """The scenario with the start values `start` gives set on its instances (see `simulate`)."""
    if start is None:
        return sc
    if isinstance(start, str):
        start = [start]
    if not isinstance(start, Mapping):
        texts = list(start) if isinstance(start, Iterable) else None
        if texts is None or not all(isinstance(t, str) for t in texts):
            raise ValueError(
                f"start {start!r}: must be a mapping {{'instance.variable': value}} or 'instance.variable=value' texts"
            )
        return apply_overrides(sc, texts)
    names = {c.name for c in sc.components}
    values: dict[str, dict[str, float | int | bool]] = {}
    for key, value in start.items():
        inst, dot, var = (part.strip() for part in key.partition(".")) if isinstance(key, str) else ("", "", "")
        if not (dot and inst and var):
            raise ValueError(f"start {key!r}: expected 'instance.variable', e.g. 'plant.xb0'")
        if inst not in names:
            raise ValueError(f"start {key!r}: no instance {inst!r} (instances: {sc.instances()})")
        value = value.item() if isinstance(value, np.generic) else value
        if not isinstance(value, (bool, int, float)) or (isinstance(value, float) and math.isnan(value)):
            raise ValueError(f"start {key!r}: {value!r} is not a number (NaN neither) or True/False")
        values.setdefault(inst, {})[var] = value
    return sc.with_starts(values)
