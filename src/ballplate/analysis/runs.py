"""Runs of the paper case and their summaries: a scenario through the FMUs and our master, its rows
streamed to CSV, summarised in constant memory and drawn (`run_and_summarise`), or the paper case in
the in-process loop (`reference_run`)."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from ..cosim.master import RunResult, simulate
from ..cosim.options import RunOptions
from ..cosim.scenario import Scenario
from . import roles
from .results import Decimated, RunStats, Summary
from .runinfo import write_run_info

PLOT_ROWS = 50_000  # rows drawn at most (every k-th row of a longer run)


@dataclass
class SummarisedRun:
    """A scenario run with its summary, the scenario as run, the files written and where the time went (s)."""

    result: RunResult
    summary: Summary
    scenario: Scenario  # with the experiment of the run's options
    csv: Path | None
    png: Path | None
    seconds: dict[str, float]
    whole_run: bool = True  # False: a resumed run whose earlier part's summary was not usable (this part's only)
    partial: str = ""  # why not, then: the summary file missing, of another checkpoint or of other columns


def run_and_summarise(sc: Scenario, options: RunOptions | None = None, png: str | Path | None = None) -> SummarisedRun:
    """Co-simulate the scenario (FMUs resolved) as `options` say (default: `sc.options()`, its own
    experiment, no CSV), summarise the rows in constant memory and draw the plot to png (at most
    PLOT_ROWS rows; only with a CSV). The run information (scenario, FMU identities) is written beside
    the CSV once the FMUs are loaded and initialised, before the first row (runinfo.py): a run that
    cannot start leaves no file. With options.checkpoint the summary's state is saved beside it
    (`stats_path`), and with options.resume the summary is of the whole run when that file is usable.
    The options' own on_rows and on_start are called too."""
    t0 = time.perf_counter()
    options = sc.options() if options is None else options
    ran = sc.as_run(options)
    csv, resume = options.csv, options.resume
    kept = Decimated(options.rows, PLOT_ROWS) if png and csv else None
    earlier, partial = _read_stats(resume) if resume is not None else (None, "")  # the resumed run's part before
    stats: list[RunStats] = []

    def on_rows(columns, rows):
        nonlocal earlier, partial
        if not stats:
            if earlier is not None and earlier.columns != list(columns):
                earlier, partial = None, f"{stats_path(resume)} is of a run with other columns"
            stats.append(earlier or RunStats(columns, roles.goal(ran), roles.attitude_goal(ran)))
        stats[0].update(rows)
        if kept is not None:
            kept.add(rows)
        if options.on_rows is not None:
            options.on_rows(columns, rows)

    def on_start():
        if csv is not None:
            write_run_info(csv, ran)
        if options.on_start is not None:
            options.on_start()

    result = simulate(ran.components, ran.connections, options, on_rows=on_rows, on_start=on_start)
    t1 = time.perf_counter()
    drawn = _draw(ran, result.columns, kept, csv, png) if kept is not None else None
    seconds = dict(run=t1 - t0, plot=time.perf_counter() - t1)
    if options.checkpoint is not None:
        _write_stats(options.checkpoint, stats[0])
    whole = resume is None or (earlier is not None and stats[0] is earlier)
    return SummarisedRun(result, stats[0].summary(), ran, csv, drawn, seconds, whole, partial)


def _draw(sc: Scenario, columns: list[str], kept: Decimated, csv: Path, png: str | Path) -> Path:
    """Draw the rows `kept` of a run of the scenario to png (geometry and goal in m from the scenario)."""
    from .plot import plot_run

    geometry, half_width = roles.plant_drawing(sc)
    title = f"ball between floor and board: {csv.name}" + (f" (every {kept.k}-th row drawn)" if kept.k > 1 else "")
    return plot_run(columns, kept.data(), png, geometry, roles.goal(sc), half_width, title)


def stats_path(checkpoint: str | Path) -> Path:
    """CHECKPOINT.summary.json: the summary state of the run up to a checkpoint, beside it."""
    return Path(f"{checkpoint}.summary.json")


def _write_stats(checkpoint: Path, stats: RunStats) -> None:
    steps = json.loads(checkpoint.read_text())["steps"]
    stats_path(checkpoint).write_text(json.dumps(dict(steps=steps, stats=stats.to_dict())))


def _read_stats(resume: Path) -> tuple[RunStats | None, str]:
    """The summary state saved with the checkpoint `resume`, or None and why it cannot be used."""
    path = stats_path(resume)
    try:
        saved = json.loads(path.read_text())
    except FileNotFoundError:
        return None, f"{path} was not found"
    except (OSError, ValueError) as exc:
        return None, f"{path} is not readable ({exc})"
    try:
        if saved["steps"] != json.loads(resume.read_text())["steps"]:
            return None, f"{path} is of another checkpoint ({saved['steps']} steps, not the checkpoint's)"
        return RunStats.from_dict(saved["stats"]), ""
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return None, f"{path} is not the summary of a run ({exc})"


@dataclass
class ReferenceRun:
    """The paper case in the in-process loop: converged or not, its summary, the wall time (s)."""

    converged: bool
    summary: Summary
    seconds: float


def reference_run(h: float, t_stop: float, csv: Path | None = None) -> ReferenceRun:
    """The paper case (library defaults) in the in-process reference loop, step h up to t_stop (s);
    the trajectory written to csv when given."""
    from ..model import reference
    from .builtin import load_scenario
    from .results import summarise, write_trajectory_csv

    t0 = time.perf_counter()
    result = reference.run(h=h, t_stop=t_stop)
    seconds = time.perf_counter() - t0
    tr = result.trajectory
    if csv is not None:
        write_trajectory_csv(tr, csv)
    sc = load_scenario()
    goal, attitude = roles.goal(sc), roles.attitude_goal(sc)
    return ReferenceRun(result.converged, summarise(list(tr.columns), tr.data, goal, attitude), seconds)
