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

`simulate` reads as validate -> plan -> initialise -> loop -> finish. The step loop calls the FMI
functions directly through ctypes with preallocated arrays (plan.py). A failing FMU stops the run
with a MasterError naming the instance, the time, the status and the FMU's own log; the CSV
written so far is kept as NAME.partial.csv and never renamed to NAME.csv.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .checkpoint import read_checkpoint, restore, write_checkpoint
from .csvout import CsvWriter
from .instance import Instance
from .plan import Plan, exchange
from .rowlog import RowLog
from .system import Component, Connection, MasterError

ALGORITHMS = ("gauss-seidel", "jacobi")
__all__ = ["ALGORITHMS", "Component", "Connection", "MasterError", "RunResult", "simulate"]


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
    """A validated run: what to step, how, and from where (k0 steps done before, by a checkpoint)."""

    names: list[str]
    order: list[str]
    connections: list[Connection]
    start_time: float
    stop_time: float
    step: float
    algorithm: str
    every: int
    k0: int
    n_steps: int
    saved: dict | None


def simulate(
    components: Sequence[Component],
    connections: Sequence[Connection | str],
    stop_time: float,
    step: float,
    start_time: float = 0.0,
    algorithm: str = "gauss-seidel",
    order: Sequence[str] | None = None,
    csv: Path | str | None = None,
    every: int = 1,
    progress: Callable[[float], None] | None = None,
    log_to: Callable[[str], None] | None = None,
    keep: bool = True,
    on_rows: Callable[[list[str], np.ndarray], None] | None = None,
    checkpoint: Path | str | None = None,
    resume: Path | str | None = None,
    stop_when: str | None = None,
    stop_after: float = 0.0,
    on_start: Callable[[], None] | None = None,
) -> RunResult:
    """Co-simulate `components` coupled by `connections` from start_time to stop_time (s) with step h (s).

    Every output (and every connection's source) of every instance is logged at every `every`-th
    communication point: kept in memory (RunResult.data) when `keep`, streamed to `csv`, and passed
    in chunks of rows to `on_rows(columns, rows)`; memory stays constant when keep is False.
    `order` is the Gauss-Seidel stepping order (default: as listed).
    `checkpoint`: a file to which the serialized FMU states are written at the end of the run;
    `resume`: such a file, to continue that run from where it ended up to stop_time (same
    components, step, every and algorithm): the rows then start after the checkpoint's time, and
    the two runs' rows together are those of one uninterrupted run, bit for bit.
    `stop_when`: an output "instance.variable"; the run ends at the first logged row where it is
    nonzero (e.g. "controller.converged"), instead of at stop_time; with `stop_after` (s), at the
    first logged row at least that long after it first was (to let a plant settle), still at most
    at stop_time.
    `log_to` receives every FMU log line as it comes. `on_start()` is called once the FMUs are loaded
    and initialised (start values, and a resume file's states, accepted), before the first row is
    written: a run that cannot start leaves nothing of it behind. Raises MasterError with one clear
    line (and the FMU's log) on any failure.
    """
    t_begin = time.perf_counter()
    if not 0.0 <= stop_after < math.inf:
        raise MasterError(f"stop_after = {stop_after!r} s: must be finite and >= 0")
    run = _validate(components, connections, stop_time, step, start_time, algorithm, order, every, resume)
    csv_path = Path(csv) if csv is not None else None
    instances: dict[str, Instance] = {}
    log = RowLog(keep, on_rows, dict(load=0.0, init=0.0, run=0.0, csv=0.0))
    try:
        plan = _load(components, instances, log, run, log_to, every, t_begin)
        _begin(components, instances, plan, log, run, on_start, csv_path, t_begin)
        steps_done = _run_steps(plan, log, run, stop_when, progress, stop_after)
        _finish(log, csv_path, instances, run, every, checkpoint, progress, steps_done)
        return RunResult(log.columns, log.data(), csv_path, steps_done, log.timings)
    except MasterError:
        raise
    except Exception as exc:  # anything unexpected still frees the instances and names itself
        raise MasterError(f"co-simulation failed: {type(exc).__name__}: {exc}") from exc
    finally:
        _close_partial(log)
        for inst in instances.values():
            inst.free()


def _validate(components, connections, stop_time, step, start_time, algorithm, order, every, resume) -> Run:
    """The run's settings, checked (MasterError naming the first bad one)."""
    if algorithm not in ALGORITHMS:
        raise MasterError(f"algorithm {algorithm!r}: expected 'gauss-seidel' or 'jacobi'")
    if not (math.isfinite(step) and step > 0):
        raise MasterError(f"step = {step!r} s: must be finite and > 0")
    if not (math.isfinite(start_time) and math.isfinite(stop_time) and stop_time >= start_time):
        raise MasterError(f"start/stop time {start_time!r}/{stop_time!r} s: need finite values with stop >= start")
    if int(every) != every or every < 1:
        raise MasterError(f"every = {every!r}: must be a whole number >= 1")
    every = int(every)
    names = [c.name for c in components]
    if len(set(names)) != len(names) or any(not n or "." in n for n in names):
        raise MasterError(f"instance names {names}: must be unique, non-empty and without '.'")
    order = list(order) if order else names
    if sorted(order) != sorted(names):
        raise MasterError(f"order {order}: must list every instance {names} once")
    conns = [Connection.parse(c) if isinstance(c, str) else c for c in connections]
    saved = read_checkpoint(resume, names, step, every, algorithm, start_time) if resume is not None else None
    k0 = saved["steps"] if saved else 0  # steps already done before this run
    n_steps = int(round((stop_time - start_time) / step)) - k0
    if n_steps < 0:
        raise MasterError(f"stop_time = {stop_time!r} s is before the checkpoint's time {start_time + k0 * step!r} s")
    if abs((n_steps + k0) * step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
        raise MasterError(
            f"stop_time - start_time = {stop_time - start_time!r} s is not a whole number of steps of {step!r} s"
        )
    return Run(names, order, conns, start_time, stop_time, step, algorithm, every, k0, n_steps, saved)


def _load(
    components: Sequence[Component],
    instances: dict[str, Instance],
    log: RowLog,
    run: Run,
    log_to: Callable[[str], None] | None,
    every: int,
    t_begin: float,
) -> Plan:
    """Load every FMU into `instances` and lay out the rows (`every` as the caller gave it);
    log.timings["load"] gets the wall time since t_begin (s)."""
    for comp in components:
        instances[comp.name] = Instance(comp, log_to)
    plan = Plan(instances, run.connections)
    log.setup(plan.columns, plan.dtype, run.start_time, every * run.step)
    log.timings["load"] = time.perf_counter() - t_begin
    return plan


def _begin(
    components: Sequence[Component],
    instances: dict[str, Instance],
    plan: Plan,
    log: RowLog,
    run: Run,
    on_start: Callable[[], None] | None,
    csv_path: Path | None,
    t_begin: float,
) -> None:
    """Initialise, call on_start, open the CSV and log the first row; log.timings["init"] gets the
    wall time (s) since loading ended."""
    _initialise(components, instances, run)
    if on_start is not None:
        on_start()
    log.writer = _open_csv(csv_path, log.columns)
    _first_row(plan, log, run)
    log.timings["init"] = time.perf_counter() - t_begin - log.timings["load"]


def _initialise(components: Sequence[Component], instances: dict[str, Instance], run: Run) -> None:
    """setupExperiment, start values, exitInitializationMode; then the checkpoint's states, if resuming."""
    for comp in components:
        inst = instances[comp.name]
        try:
            inst.enter_initialization(run.start_time + run.k0 * run.step, run.stop_time)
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
        run.start_time + run.k0 * run.step,
    )
    if run.saved:
        log.rows = run.k0 // run.every + 1
    else:
        log.history.extend(plan.row)


def _loop(plan: Plan, log: RowLog, run: Run, stop_when: str | None, progress, stop_after: float = 0.0) -> int:
    """The steps; returns how many were done (fewer than run.n_steps when stop_when fired)."""
    jacobi = run.algorithm == "jacobi"
    stages = plan.stages(run.order, exchange_after_each=not jacobi)
    all_gets = [g for n in run.names for g in plan.gets(n)] if jacobi else []
    all_sets = [s for n in run.names for s in plan.sets(n)] if jacobi else []
    stop_buf, stop_i = plan.output_slot(stop_when) if stop_when is not None else (None, 0)
    history, row, chunk_bytes = log.history, plan.row, log.chunk_bytes
    start_time, step, k0, n_steps, every = run.start_time, run.step, run.k0, run.n_steps, run.every
    progress_every = max(1, n_steps // 100)
    countdown = every
    linger, stop_at = int(round(stop_after / step)), None  # steps after stop_when first fired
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


def _run_steps(
    plan: Plan,
    log: RowLog,
    run: Run,
    stop_when: str | None,
    progress: Callable[[float], None] | None,
    stop_after: float,
) -> int:
    """The step loop and the last rows flushed; returns the steps done. log.timings["run"] gets its
    wall time (s), the CSV's writing excluded."""
    t_loop = time.perf_counter()
    steps_done = _loop(plan, log, run, stop_when, progress, stop_after)
    log.flush()
    log.timings["run"] = time.perf_counter() - t_loop - log.timings["csv"]
    return steps_done


def _finish(
    log: RowLog,
    csv_path: Path | None,
    instances: dict[str, Instance],
    run: Run,
    every: int,
    checkpoint: Path | str | None,
    progress: Callable[[float], None] | None,
    steps_done: int,
) -> None:
    """The run is complete: NAME.csv in place, the checkpoint written (`every` as the caller gave
    it), progress at 1."""
    _finish_csv(log, csv_path)
    if checkpoint is not None:
        write_checkpoint(
            Path(checkpoint), instances, run.start_time, run.step, every, run.algorithm, run.k0 + steps_done
        )
    if progress is not None:
        progress(1.0)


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
