"""A fixed-step FMI 2.0 and 3.0 co-simulation master on fmpy, generic over FMUs (both standards may
be mixed in one system).

It loads FMUs, sets start values, couples outputs to inputs by variable name, steps every
instance over a fixed communication step h, and streams every (or every N-th) communication
point to CSV (FMI cross-check rules: quoted names, `time` first, comma separator, columns named
`instance.variable`).

Coupling orders:
- Gauss-Seidel (default): the instances step one after another in the given order; after each
  step its outputs are passed on at once, so an instance later in the order reads the outputs
  its predecessors have just produced for t + h.
- Jacobi: every instance steps from t on the values of the communication point t (as libcosim
  and fmpy.ssp do); outputs are exchanged after all have stepped.
In both, the initial outputs (after exitInitializationMode) are propagated before the first step.

How to run is one `RunOptions` (options.py), checked when it is made. `simulate` reads as plan (the
instances, the order, the checkpoint) -> load -> initialise -> loop -> finish. The step loop calls the FMI
functions directly through ctypes with preallocated arrays (plan.py). A failing FMU stops the run
with a MasterError naming the instance, the time, the status and the FMU's own log; the CSV
written so far is kept as NAME.partial.csv and never renamed to NAME.csv.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .checkpoint import read_checkpoint, restore, write_checkpoint
from .csvout import CsvWriter
from .instance import Instance
from .options import ALGORITHMS, RunOptions
from .plan import Plan, exchange
from .rowlog import RowLog
from .system import Component, Connection, MasterError

__all__ = ["ALGORITHMS", "Component", "Connection", "MasterError", "RunOptions", "RunResult", "simulate"]


@dataclass
class RunResult:
    """What a run produced: column names, the logged samples (empty unless kept), the CSV path (None if
    not written), the number of steps, and where the wall time went."""

    columns: list[str]
    data: np.ndarray
    csv: Path | None
    steps: int
    timings: dict[str, float] = field(default_factory=dict)  # s: load, init, run (CSV excluded), csv

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]


class Run(NamedTuple):
    """A run planned: its options, its components and what to step how (k0 steps done before, by a
    checkpoint, n_steps to do now)."""

    options: RunOptions
    components: Sequence[Component]
    names: list[str]
    order: list[str]
    connections: list[Connection]
    k0: int
    n_steps: int
    saved: dict | None


def simulate(
    components: Sequence[Component],
    connections: Sequence[Connection | str],
    options: RunOptions | None = None,
    /,
    **settings,
) -> RunResult:
    """Co-simulate `components` coupled by `connections` as `options` say: a RunOptions, or its fields
    as keywords (`simulate(components, connections, stop_time=30.0, step=1e-3)`); keywords given with
    options replace those fields.

    Every output (and every connection's source) of every instance is logged at every `every`-th
    communication point: kept in memory (RunResult.data) when `keep`, streamed to `csv`, and passed
    in chunks of rows to `on_rows(columns, rows)`; memory stays constant when keep is False.
    A run resumed from a checkpoint continues that run up to stop_time: its rows start after the
    checkpoint's time, and the two runs' rows together are those of one uninterrupted run, bit for bit.
    Raises ValueError for options that cannot be (RunOptions says which), and MasterError with one
    clear line (and the FMU's log) on any other failure.
    """
    t_begin = time.perf_counter()
    run = _plan_run(components, connections, _options(options, settings))
    instances: dict[str, Instance] = {}
    log = RowLog(run.options.keep, run.options.on_rows, dict(load=0.0, init=0.0, run=0.0, csv=0.0))
    try:
        plan = _load(instances, log, run, t_begin)
        _begin(instances, plan, log, run, t_begin)
        steps_done = _run_steps(plan, log, run)
        _finish(log, instances, run, steps_done)
        return RunResult(log.columns, log.data(), run.options.csv, steps_done, log.timings)
    except MasterError:
        raise
    except Exception as exc:  # anything unexpected still frees the instances and names itself
        raise MasterError(f"co-simulation failed: {type(exc).__name__}: {exc}") from exc
    finally:
        _close_partial(log)
        for inst in instances.values():
            inst.free()


def _options(options: RunOptions | None, settings: dict) -> RunOptions:
    """The options of a run: `options` with the fields `settings` replace, or those fields alone."""
    if options is None:
        return RunOptions(**settings)
    if not isinstance(options, RunOptions):
        raise TypeError(f"options {options!r}: must be a RunOptions (or give its fields as keywords)")
    return dataclasses.replace(options, **settings) if settings else options


def _plan_run(components: Sequence[Component], connections: Sequence[Connection | str], options: RunOptions) -> Run:
    """The run of these components with these (checked) options: MasterError naming the first instance
    name, order or checkpoint that does not fit them."""
    names = [c.name for c in components]
    if len(set(names)) != len(names) or any(not n or "." in n for n in names):
        raise MasterError(f"instance names {names}: must be unique, non-empty and without '.'")
    order = list(options.order) if options.order else names
    if sorted(order) != sorted(names):
        raise MasterError(f"order {order}: must list every instance {names} once")
    conns = [Connection.parse(c) if isinstance(c, str) else c for c in connections]
    o = options
    saved = read_checkpoint(o.resume, names, o.step, o.every, o.algorithm, o.start_time) if o.resume else None
    k0 = saved["steps"] if saved else 0  # steps already done before this run
    n_steps = o.steps - k0
    if n_steps < 0:
        raise MasterError(
            f"stop_time = {o.stop_time!r} s is before the checkpoint's time {o.start_time + k0 * o.step!r} s"
        )
    return Run(options, components, names, order, conns, k0, n_steps, saved)


def _load(instances: dict[str, Instance], log: RowLog, run: Run, t_begin: float) -> Plan:
    """Load every FMU into `instances` and lay out the rows; log.timings["load"] gets the wall time
    since t_begin (s)."""
    for comp in run.components:
        instances[comp.name] = Instance(comp, run.options.log_to)
    plan = Plan(instances, run.connections)
    log.setup(plan.columns, plan.dtype, run.options.start_time, run.options.every * run.options.step)
    log.timings["load"] = time.perf_counter() - t_begin
    return plan


def _begin(instances: dict[str, Instance], plan: Plan, log: RowLog, run: Run, t_begin: float) -> None:
    """Initialise, call on_start, open the CSV and log the first row; log.timings["init"] gets the
    wall time (s) since loading ended."""
    _initialise(instances, run)
    if run.options.on_start is not None:
        run.options.on_start()
    log.writer = _open_csv(run.options.csv, log.columns)
    _first_row(plan, log, run)
    log.timings["init"] = time.perf_counter() - t_begin - log.timings["load"]


def _initialise(instances: dict[str, Instance], run: Run) -> None:
    """setupExperiment, start values, exitInitializationMode; then the checkpoint's states, if resuming."""
    o = run.options
    for comp in run.components:
        inst = instances[comp.name]
        try:
            inst.enter_initialization(o.start_time + run.k0 * o.step, o.stop_time)
            for var, value in comp.start.items():
                inst.set_start(var, value)
            inst.exit_initialization()
            if run.saved:
                restore(inst, run.saved["states"][comp.name])
        except MasterError:
            raise
        except Exception as exc:
            raise MasterError(inst.failure(f"initialisation failed ({exc})")) from None


def _open_csv(csv_path: Path | None, columns: list[str]) -> CsvWriter | None:
    """A writer of NAME.partial.csv (stale NAME.csv and NAME.partial.csv removed), or None."""
    if csv_path is None:
        return None
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    for stale in (csv_path, _partial(csv_path)):
        if stale.exists():
            stale.unlink()
    return CsvWriter(_partial(csv_path), columns)


def _partial(csv_path: Path) -> Path:
    return csv_path.with_name(csv_path.stem + ".partial.csv")


def _first_row(plan: Plan, log: RowLog, run: Run) -> None:
    """Propagate the initial outputs and log them (a resumed run's first row was logged before)."""
    names = run.names
    exchange(
        [g for n in names for g in plan.gets(n)],
        [s for n in names for s in plan.sets(n)],
        run.options.start_time + run.k0 * run.options.step,
    )
    if run.saved:
        log.rows = run.k0 // run.options.every + 1
    else:
        log.history.extend(plan.row)


def _loop(plan: Plan, log: RowLog, run: Run) -> int:
    """The steps; returns how many were done (fewer than run.n_steps when stop_when fired)."""
    o = run.options
    jacobi = o.algorithm == "jacobi"
    stages = plan.stages(run.order, exchange_after_each=not jacobi)
    all_gets = [g for n in run.names for g in plan.gets(n)] if jacobi else []
    all_sets = [s for n in run.names for s in plan.sets(n)] if jacobi else []
    stop_buf, stop_i = plan.output_slot(o.stop_when) if o.stop_when is not None else (None, 0)
    history, row, chunk_bytes = log.history, plan.row, log.chunk_bytes
    start_time, step, k0, n_steps, every, progress = o.start_time, o.step, run.k0, run.n_steps, o.every, o.progress
    progress_every = max(1, n_steps // 100)
    countdown = every
    linger, stop_at = int(round(o.stop_after / step)), None  # steps after stop_when first fired
    for k in range(k0, k0 + n_steps):
        t = start_time + k * step
        for do_step, component, extra, inst, gets, sets in stages:
            status = do_step(component, t, step, *extra)
            if status > 1:
                inst.fail(f"{inst.prefix}DoStep", status, t)
            if gets:
                exchange(gets, sets, t)
        if jacobi:
            exchange(all_gets, all_sets, t)
        countdown -= 1
        if not countdown:
            countdown = every
            history.extend(row)
            if len(history) >= chunk_bytes:
                log.flush()
            if stop_buf is not None and (stop_at is not None or stop_buf[stop_i]):
                stop_at = k + linger if stop_at is None else stop_at
                if k >= stop_at:
                    return k + 1 - k0
        if progress is not None and k % progress_every == 0:
            progress((k - k0) / n_steps)
    return n_steps


def _run_steps(plan: Plan, log: RowLog, run: Run) -> int:
    """The step loop and the last rows flushed; returns the steps done. log.timings["run"] gets its
    wall time (s), the CSV's writing excluded."""
    t_loop = time.perf_counter()
    steps_done = _loop(plan, log, run)
    log.flush()
    log.timings["run"] = time.perf_counter() - t_loop - log.timings["csv"]
    return steps_done


def _finish(log: RowLog, instances: dict[str, Instance], run: Run, steps_done: int) -> None:
    """The run is complete: NAME.csv in place, the checkpoint written, progress at 1."""
    o = run.options
    _finish_csv(log, o.csv)
    if o.checkpoint is not None:
        write_checkpoint(o.checkpoint, instances, o.start_time, o.step, o.every, o.algorithm, run.k0 + steps_done)
    if o.progress is not None:
        o.progress(1.0)


def _finish_csv(log: RowLog, csv_path: Path | None) -> None:
    """Close the writer and rename NAME.partial.csv to NAME.csv: the run is complete."""
    if log.writer is not None:
        log.writer.close()
        log.writer = None
        os.replace(_partial(csv_path), csv_path)


def _close_partial(log: RowLog) -> None:
    """After a failure: write what was logged to the partial CSV and close it."""
    if log.writer is None:
        return
    try:
        log.flush()
    except Exception:
        pass
    log.writer.close()
    log.writer = None
