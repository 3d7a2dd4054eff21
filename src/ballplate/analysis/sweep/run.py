"""One run of a sweep, in a Dask worker: the base scenario with the run's settings, co-simulated, and its row.

Every run is a co-simulation of the FMUs through our master in a Dask worker process (pythonfmu
holds the GIL in every call, so one thread per worker). The FMU files are sent to the workers as
bytes and written to each worker's temporary folder: no shared disk is assumed. Each run returns
metrics, not its trajectory; a failed run is a row with its error message.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from .spec import METRICS, Sweep, SweepError, summary_metrics

_WORKER_FMUS: dict[str, Path] = {}  # this process's FMU files, by a digest of their content
_RUNNER = None  # this worker's runner.Runner, made on the first run with a time limit


def _fmu_files(fmu_data: dict[str, bytes]) -> dict[str, Path]:
    """The FMUs as files in this process's temporary folder (written once per content)."""
    out = {}
    for model, data in fmu_data.items():
        key = hashlib.sha256(data).hexdigest()[:16]
        path = _WORKER_FMUS.get(key)
        if path is None or not path.exists():
            folder = Path(tempfile.gettempdir()) / f"ballplate_sweep_{os.getpid()}" / key
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / model  # the file keeps its name: the paper case finds its FMUs by it
            path.write_bytes(data)
            _WORKER_FMUS[key] = path
        out[model] = path
    return out


def prepare(sweep: Sweep, build_dir: Path, native: bool = False) -> tuple:
    """The base scenario with each component's FMU named by a key, and the FMU files' bytes by key
    (with `native`, the native built-in FMUs where they exist).

    Both travel to the workers, which read no file of ours.
    """
    from .. import builtin

    sc = builtin.resolve_fmus(builtin.load_scenario(sweep.scenario), Path(build_dir), native=native)
    fmu_data = {Path(comp.fmu).name: Path(comp.fmu).read_bytes() for comp in sc.components}
    return sc.replace(components=tuple(dataclasses.replace(c, fmu=Path(c.fmu).name) for c in sc.components)), fmu_data


def run_one(
    settings: dict,
    base,
    stop_time: float,
    step: float,
    fmu_data: dict[str, bytes],
    keep_runs: Path | None = None,
    settle: float = 0.0,
    run_timeout: float = 0.0,
) -> dict:
    """Co-simulate one run (the base scenario with the settings applied); return its row of settings and
    metrics. The run ends `settle` s after the controller reports converged, or at stop_time. With
    keep_runs, the run's CSV and run information are written there as run-N.*. With run_timeout > 0
    (s of wall time), the run goes in this process's runner child (runner.py) and, past the limit, is
    stopped: its row says "timed out after N s" with the metrics it had reached."""
    t0 = time.perf_counter()
    row = dict(settings)
    row.update({m: math.nan for m in METRICS})
    # a run that fails before its summary: the Summary's "not known" for the counts (as the CSV reads back)
    row.update(
        converged=False, left_board=False, holding=False, switches=-1, restarts=-1, orientation_mode=-1, error=""
    )
    try:
        files = {model: str(path) for model, path in _fmu_files(fmu_data).items()}
        job = (settings, base, stop_time, step, files, keep_runs, settle)
        row.update(_in_runner(job, run_timeout) if run_timeout > 0 else _simulate(*job))
    except Exception as exc:  # a failed run is a row with its message, never dropped
        row["error"] = _message(f"{type(exc).__name__}: {exc}")
    row["wall_time"] = time.perf_counter() - t0
    return row


def _message(text: str) -> str:
    """An error as a row's cell: on one line, at most 2000 characters."""
    return " ".join(text.split())[:2000]


def _in_runner(job: tuple, run_timeout: float) -> dict:
    """The cells of a run's row from _simulate(*job) in this process's runner child, stopped after
    run_timeout s of wall time: its metrics, or what it had reached and why it ended without them."""
    global _RUNNER
    from .runner import Runner

    _RUNNER = _RUNNER or Runner()
    kind, payload = _RUNNER.run(_simulate, job, run_timeout)
    if kind == "failed":  # what the run raised, as an inline run gives it
        return {"error": _message(payload)}
    if kind == "done":
        return payload
    # stopped, or its process ended: the metrics it had reached
    why = f"timed out after {run_timeout:g} s" if kind == "timeout" else "the run's process ended"
    reached = (payload or {}).get("sim_time")
    return {**(payload or {}), "error": why + (f" (at t = {reached:.6g} s of the run)" if reached is not None else "")}


def _simulate(
    settings: dict,
    base,
    stop_time: float,
    step: float,
    files: dict[str, str],
    keep_runs: Path | None,
    settle: float,
    report: Callable[[dict], None] | None = None,
) -> dict:
    """The metrics of one run (raises on failure); `report(metrics so far)` as it goes on."""
    from ...cosim import master
    from .. import roles
    from ..results import RunStats

    sc, step = _scenario(base, files, settings, step)
    stats = []
    n = int(round(stop_time / step))

    def metrics(sim_time: float) -> dict:
        out = dict(sim_time=sim_time)
        if stats:
            out.update(summary_metrics(stats[0].summary()))
        return out

    def on_rows(columns, rows):
        if not stats:
            stats.append(RunStats(columns, roles.goal(sc), roles.attitude_goal(sc)))
        stats[0].update(rows)
        if report is not None:
            report(metrics(float(rows[-1, 0])))

    def progress(fraction: float) -> None:
        if report is not None:
            report({**(metrics(fraction * n * step) if stats else {}), "sim_time": fraction * n * step})

    csv = _kept_run(sc, Path(keep_runs), settings["run"], n, step) if keep_runs is not None else None
    options = sc.options(
        stop_time=n * step,
        step=step,
        start_time=0.0,
        every=1,  # every row: the metrics are of the whole run, whatever the base scenario logs
        keep=False,
        on_rows=on_rows,
        stop_when=roles.stop_when_converged(sc),
        stop_after=settle,
        csv=csv,
        progress=progress if report is not None else None,
    )
    r = master.simulate(sc.components, sc.connections, options)
    return metrics(r.steps * step)


def _scenario(base, files: dict[str, str], settings: dict, step: float) -> tuple:
    """The base scenario with the run's FMU files and settings, and the run's step, s (the default
    step, or an axis experiment.step's value). SweepError on an axis that names no instance."""
    sc = base.replace(components=tuple(dataclasses.replace(c, fmu=files[c.fmu]) for c in base.components))
    names = [c.name for c in sc.components]
    starts: dict[str, dict] = {}
    for axis, value in settings.items():
        if axis == "run":
            continue
        inst, var = axis.split(".", 1)
        if inst == "experiment":
            if var != "step":
                raise SweepError(f"axis {axis!r}: only experiment.step can be swept")
            step = float(value)
            continue
        if inst not in names:
            raise SweepError(f"axis {axis!r}: no instance {inst!r} (instances: {names})")
        starts.setdefault(inst, {})[var] = value
    return sc.with_starts(starts), step


def _kept_run(sc, keep_runs: Path, run: int, n: int, step: float) -> Path:
    """The CSV a kept run is written to, keep_runs/run-N.csv, its run information written beside it
    (the scenario's stop time set to the run's n steps of `step` s)."""
    from ..runinfo import write_run_info

    csv = keep_runs / f"run-{run}.csv"
    write_run_info(csv, sc.replace(stop_time=n * step, step=step))
    return csv
