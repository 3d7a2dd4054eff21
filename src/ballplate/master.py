"""A fixed-step FMI 2.0 co-simulation master on fmpy, generic over FMUs.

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

The step loop calls the FMI functions directly through ctypes with preallocated arrays (fmpy's
wrapper methods cost several microseconds per call). A failing FMU stops the run with a MasterError
naming the instance, the time, the status and the FMU's own log; the CSV written so far is kept as
NAME.partial.csv and never renamed to NAME.csv.
"""
from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from .csvout import CsvWriter

STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


class MasterError(RuntimeError):
    """A co-simulation that could not be set up or could not finish (one clear line, then the FMU log)."""


@dataclass
class Component:
    """An FMU instance: its name in the system, the .fmu file, and start values by variable name."""

    name: str
    fmu: Path | str
    start: dict[str, float | int | bool] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    """`src` output -> `dst` input, each "instance.variable"."""

    src: str
    dst: str

    @classmethod
    def parse(cls, text: str) -> "Connection":
        """From "plant.xb -> controller.xb"."""
        parts = [p.strip() for p in text.split("->")]
        if len(parts) != 2 or not all("." in p for p in parts):
            raise MasterError(f"connection {text!r}: expected 'instance.variable -> instance.variable'")
        return cls(parts[0], parts[1])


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


class _Instance:
    """One loaded, instantiated FMU with its log and variables by name."""

    def __init__(self, comp: Component, workdir: Path, log_to: Callable[[str], None] | None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
            fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
        from fmpy import calloc, free

        self.name = comp.name
        self.path = Path(comp.fmu)
        self.log: list[str] = []
        self.fmu = None
        self.instantiated = False
        self.fatal = False
        if not self.path.is_file():
            raise MasterError(f"{self.name}: FMU file {self.path} does not exist")
        try:
            self.md = read_model_description(str(self.path))
        except Exception as exc:
            raise MasterError(f"{self.name}: {self.path} is not a readable FMU ({exc})") from None
        if self.md.fmiVersion != "2.0" or self.md.coSimulation is None:
            raise MasterError(f"{self.name}: {self.path} is not an FMI 2.0 co-simulation FMU "
                              f"(fmiVersion {self.md.fmiVersion!r})")
        self.vars = {v.name: v for v in self.md.modelVariables}
        try:
            unzipdir = extract(str(self.path), unzipdir=str(workdir / self.name))
        except Exception as exc:
            raise MasterError(f"{self.name}: cannot extract {self.path} ({exc})") from None

        def logger(env, instance_name, status, category, message):
            text = f"[{STATUS[status] if 0 <= status < len(STATUS) else status}] {message.decode('utf-8', 'replace')}"
            self.log.append(text)
            if log_to is not None:
                log_to(f"{self.name}: {text}")

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                                 modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        except Exception as exc:
            raise MasterError(f"{self.name}: cannot load the binary of {self.path} ({exc})") from None
        try:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:
            raise MasterError(self.failure(f"instantiate failed ({exc})")) from None
        self.instantiated = True

    def variable(self, name: str, causality: Iterable[str] | None = None):
        v = self.vars.get(name)
        if v is None:
            close = sorted(self.vars)
            raise MasterError(f"{self.name} ({self.path.name}) has no variable {name!r}; it has: {', '.join(close)}")
        if causality is not None and v.causality not in causality:
            raise MasterError(f"{self.name}.{name} is a {v.causality}, expected {' or '.join(causality)}")
        return v

    def failure(self, what: str) -> str:
        log = "".join(f"\n    {line}" for line in self.log[-20:])
        return f"{self.name} ({self.path.name}): {what}" + (f"\n  FMU log:{log}" if log else "")

    def free(self) -> None:
        if self.fmu is None or not self.instantiated:
            return
        if self.fatal:  # after fmi2Fatal the FMU may not survive further calls: leave it
            return
        try:
            self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        except Exception:
            pass
        self.instantiated = False


def _raw(fmu, name: str):
    """The FMI C function itself (fmpy 0.3.x keeps them in `_functions`; its methods add a Python layer)."""
    functions = getattr(fmu, "_functions", None)
    return functions[name] if functions and name in functions else getattr(fmu, name)


def _set_start(inst: _Instance, name: str, value) -> None:
    v = inst.variable(name, ("parameter", "input"))
    vr = [v.valueReference]
    try:
        if v.type == "Real":
            inst.fmu.setReal(vr, [float(value)])
        elif v.type == "Integer":
            inst.fmu.setInteger(vr, [int(value)])
        elif v.type == "Boolean":
            inst.fmu.setBoolean(vr, [bool(value)])
        else:
            raise MasterError(f"{inst.name}.{name}: type {v.type} not supported as a start value")
    except (TypeError, ValueError) as exc:
        raise MasterError(f"{inst.name}.{name} = {value!r}: not a {v.type} value ({exc})") from None


class _Block:
    """Values of one type read from one instance per step: its outputs (logged) and connection sources.

    The buffer lives inside the master's row buffer, so a get writes straight into the logged row.
    """

    def __init__(self, inst: _Instance, vtype: str, names: list[str]):
        self.inst, self.vtype, self.names = inst, vtype, names
        self.n = len(names)
        self.vr_list = [inst.vars[x].valueReference for x in names]
        self.index = {x: i for i, x in enumerate(names)}
        self.get = _raw(inst.fmu, f"fmi2Get{vtype}")

    def bind(self, row: bytearray, offset: int) -> None:
        from fmpy.fmi2 import fmi2ValueReference

        self.vrs = (fmi2ValueReference * self.n)(*self.vr_list)
        self.buf = (_ctype(self.vtype) * self.n).from_buffer(row, offset)


class _Link:
    """Values passed from one block to one instance's inputs each time the block is read.

    When the inputs take the block's first values in order, the block's buffer is passed as is;
    otherwise the values are gathered into a buffer of the link's own.
    """

    def __init__(self, block: _Block, dst: _Instance, pairs: list[tuple[str, str]]):
        self.block, self.dst, self.pairs = block, dst, pairs
        self.n = len(pairs)
        self.set = _raw(dst.fmu, f"fmi2Set{block.vtype}")

    def bind(self) -> None:
        from fmpy.fmi2 import fmi2ValueReference

        self.vrs = (fmi2ValueReference * self.n)(*[self.dst.vars[d].valueReference for _, d in self.pairs])
        src_index = [self.block.index[s] for s, _ in self.pairs]
        if src_index == list(range(self.n)):
            self.buf, self.gather = self.block.buf, None
        else:
            self.buf = (_ctype(self.block.vtype) * self.n)()
            src, dst = self.block.buf, self.buf

            def gather() -> None:
                for i, j in enumerate(src_index):
                    dst[i] = src[j]

            self.gather = gather


def _ctype(vtype: str):
    """The ctypes type of an FMI 2.0 variable type (fmpy imported only when a run starts)."""
    from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real

    return {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}[vtype]


_NUMPY_TYPES = {"Real": "<f8", "Integer": "<i4", "Boolean": "<i4"}
CHUNK_ROWS = 2000  # rows kept before they are converted, written to CSV and passed on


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
    nonzero (e.g. "controller.converged"), instead of at stop_time.
    Raises MasterError with one clear line (and the FMU's log) on any failure.
    """
    t_begin = time.perf_counter()
    if algorithm not in ("gauss-seidel", "jacobi"):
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
    saved = _read_checkpoint(resume, names, step, every, algorithm, start_time) if resume is not None else None
    k0 = saved["steps"] if saved else 0  # steps already done before this run
    n_steps = int(round((stop_time - start_time) / step)) - k0
    if n_steps < 0:
        raise MasterError(f"stop_time = {stop_time!r} s is before the checkpoint's time {start_time + k0 * step!r} s")
    if abs((n_steps + k0) * step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
        raise MasterError(f"stop_time - start_time = {stop_time - start_time!r} s is not a whole number of steps of {step!r} s")

    csv_path = Path(csv) if csv is not None else None
    partial = csv_path.with_name(csv_path.stem + ".partial.csv") if csv_path else None
    workdir = Path(tempfile.mkdtemp(prefix="ballplate_"))
    instances: dict[str, _Instance] = {}
    writer = None
    timings = dict(load=0.0, init=0.0, run=0.0, csv=0.0)
    log = _RowLog(keep, on_rows, timings)
    try:
        for comp in components:
            instances[comp.name] = _Instance(comp, workdir, log_to)

        # connections resolved once: (src instance, dst instance, type) -> pairs
        groups: dict[tuple[str, str, str], list[tuple[str, str]]] = {}
        for c in conns:
            si, sv = c.src.split(".", 1)
            di, dv = c.dst.split(".", 1)
            for inst_name in (si, di):
                if inst_name not in instances:
                    raise MasterError(f"connection {c.src} -> {c.dst}: no instance {inst_name!r} (instances: {', '.join(names)})")
            src_var = instances[si].variable(sv, ("output",))
            dst_var = instances[di].variable(dv, ("input",))
            if src_var.type != dst_var.type:
                raise MasterError(f"connection {c.src} -> {c.dst}: {src_var.type} output to {dst_var.type} input")
            groups.setdefault((si, di, src_var.type), []).append((sv, dv))

        # blocks: per instance and type, every output; the first link's sources first, in its order
        blocks: dict[tuple[str, str], _Block] = {}
        for vtype in ("Real", "Integer", "Boolean"):  # Reals first: 8-byte aligned in the row
            for name, inst in instances.items():
                logged = [v.name for v in inst.md.modelVariables if v.causality == "output" and v.type == vtype]
                first = next((pairs for (si, _, t), pairs in groups.items() if si == name and t == vtype), [])
                head = list(dict.fromkeys(s for s, _ in first))
                if logged:
                    blocks[(name, vtype)] = _Block(inst, vtype, head + [x for x in logged if x not in head])
        links_from: dict[str, list[_Link]] = {n: [] for n in names}
        for (si, di, vtype), pairs in groups.items():
            links_from[si].append(_Link(blocks[(si, vtype)], instances[di], pairs))
        blocks_of = {n: [b for (i, _), b in blocks.items() if i == n] for n in names}

        # one row buffer holds every block's values: logging a row is one copy of it
        dtype = np.dtype([(f"b{i}", _NUMPY_TYPES[b.vtype], (b.n,)) for i, b in enumerate(blocks.values())])
        row_buf = bytearray(dtype.itemsize)
        for i, b in enumerate(blocks.values()):
            b.bind(row_buf, dtype.fields[f"b{i}"][1])
        for links in links_from.values():
            for link in links:
                link.bind()
        log.setup(["time"] + [f"{b.inst.name}.{x}" for b in blocks.values() for x in b.names], dtype,
                  start_time, every * step)
        timings["load"] = time.perf_counter() - t_begin

        # initialisation
        for comp in components:
            inst = instances[comp.name]
            try:
                inst.fmu.setupExperiment(startTime=start_time + k0 * step, stopTime=stop_time)
                inst.fmu.enterInitializationMode()
                for var, value in comp.start.items():
                    _set_start(inst, var, value)
                inst.fmu.exitInitializationMode()
                if saved:
                    _restore(inst, saved["states"][comp.name])
            except MasterError:
                raise
            except Exception as exc:
                raise MasterError(inst.failure(f"initialisation failed ({exc})")) from None

        if csv_path is not None:
            csv_path.parent.mkdir(parents=True, exist_ok=True)
            for stale in (csv_path, partial):
                if stale.exists():
                    stale.unlink()
            writer = CsvWriter(partial, log.columns)
            log.writer = writer

        # the step loop's calls, bound once
        def gets(name):
            return [(b.get, b.inst.fmu.component, b.vrs, b.n, b.buf, b.inst, f"fmi2Get{b.vtype}") for b in blocks_of[name]]

        def sets(name):
            return [(link.gather, link.set, link.dst.fmu.component, link.vrs, link.n, link.buf, link.dst,
                     f"fmi2Set{link.block.vtype}") for link in links_from[name]]

        def exchange(calls_get, calls_set, t):
            for get, comp, vrs, n, buf, inst, fname in calls_get:
                status = get(comp, vrs, n, buf)
                if status > 1:
                    _fail(inst, fname, status, t)
            for gather, set_, comp, vrs, n, buf, inst, fname in calls_set:
                if gather is not None:
                    gather()
                status = set_(comp, vrs, n, buf)
                if status > 1:
                    _fail(inst, fname, status, t)

        all_gets = [g for n in names for g in gets(n)]
        all_sets = [x for n in names for x in sets(n)]
        t = start_time + k0 * step
        exchange(all_gets, all_sets, t)  # initial outputs, propagated before the first step
        history = log.history
        if saved:
            log.rows = k0 // every + 1  # the row at the checkpoint's time was logged by the first run
        else:
            history.extend(row_buf)
        timings["init"] = time.perf_counter() - t_begin - timings["load"]

        t_loop = time.perf_counter()
        if algorithm == "gauss-seidel":
            stages = [(_raw(instances[n].fmu, "fmi2DoStep"), instances[n].fmu.component, instances[n], gets(n), sets(n))
                      for n in order]
        else:
            stages = [(_raw(instances[n].fmu, "fmi2DoStep"), instances[n].fmu.component, instances[n], [], [])
                      for n in order]
        jacobi = algorithm == "jacobi"
        stop_buf, stop_i = None, 0
        if stop_when is not None:
            si, sv = stop_when.split(".", 1) if "." in stop_when else (stop_when, "")
            if si not in instances:
                raise MasterError(f"stop_when {stop_when!r}: no instance {si!r}")
            var = instances[si].variable(sv, ("output",))
            block = blocks[(si, var.type)]
            stop_buf, stop_i = block.buf, block.index[sv]
        steps_done = n_steps
        progress_every = max(1, n_steps // 100)
        show = progress if progress is not None else (lambda fraction: None)
        chunk_bytes = CHUNK_ROWS * dtype.itemsize
        countdown = every
        for k in range(k0, k0 + n_steps):
            t = start_time + k * step
            for do_step, comp, inst, calls_get, calls_set in stages:
                status = do_step(comp, t, step, 1)
                if status > 1:
                    _fail(inst, "fmi2DoStep", status, t)
                if calls_get:
                    exchange(calls_get, calls_set, t)
            if jacobi:
                exchange(all_gets, all_sets, t)
            countdown -= 1
            if not countdown:
                countdown = every
                history.extend(row_buf)
                if len(history) >= chunk_bytes:
                    log.flush()
                if stop_buf is not None and stop_buf[stop_i]:
                    steps_done = k + 1 - k0
                    break
            if k % progress_every == 0:
                show((k - k0) / n_steps)
        log.flush()
        timings["run"] = time.perf_counter() - t_loop - timings["csv"]
        if writer is not None:
            writer.close()
            writer = None
            os.replace(partial, csv_path)
        if checkpoint is not None:
            _write_checkpoint(Path(checkpoint), instances, start_time, step, every, algorithm, k0 + steps_done)
        if progress is not None:
            progress(1.0)
        return RunResult(log.columns, log.data(), csv_path, steps_done, timings)
    except MasterError:
        raise
    except Exception as exc:  # anything unexpected still frees the instances and names itself
        raise MasterError(f"co-simulation failed: {type(exc).__name__}: {exc}") from exc
    finally:
        if writer is not None:
            try:
                log.flush()
            except Exception:
                pass
            writer.close()
        for inst in instances.values():
            inst.free()
        shutil.rmtree(workdir, ignore_errors=True)


class _RowLog:
    """Logged rows: raw bytes per step, converted per chunk to float rows for CSV, callback and memory."""

    def __init__(self, keep: bool, on_rows, timings: dict):
        self.keep, self.on_rows, self.timings = keep, on_rows, timings
        self.history = bytearray()
        self.kept: list[np.ndarray] = []
        self.rows = 0
        self.writer = None
        self.columns: list[str] = []

    def setup(self, columns: list[str], dtype: np.dtype, t0: float, dt: float) -> None:
        self.columns, self.dtype, self.t0, self.dt = columns, dtype, t0, dt

    def flush(self) -> None:
        if not self.history:
            return
        raw = np.frombuffer(self.history, dtype=self.dtype)
        rows = np.empty((len(raw), len(self.columns)))
        rows[:, 0] = self.t0 + np.arange(self.rows, self.rows + len(raw)) * self.dt
        col = 1
        for name in self.dtype.names:
            n = self.dtype[name].shape[0]
            rows[:, col:col + n] = raw[name]
            col += n
        del raw
        self.history.clear()
        self.rows += len(rows)
        if self.writer is not None:
            t = time.perf_counter()
            self.writer.write(rows)
            self.timings["csv"] += time.perf_counter() - t
        if self.on_rows is not None:
            self.on_rows(self.columns, rows)
        if self.keep:
            self.kept.append(rows)

    def data(self) -> np.ndarray:
        if not self.kept:
            return np.empty((0, len(self.columns)))
        return np.concatenate(self.kept) if len(self.kept) > 1 else self.kept[0]


def _write_checkpoint(path: Path, instances: dict[str, _Instance], start_time: float, step: float, every: int,
                      algorithm: str, steps: int) -> None:
    import json

    states = {}
    for name, inst in instances.items():
        if not inst.md.coSimulation.canSerializeFMUstate:
            raise MasterError(f"{name} ({inst.path.name}) cannot serialize its state: no checkpoint possible")
        try:
            state = inst.fmu.getFMUstate()
            states[name] = bytes(inst.fmu.serializeFMUstate(state)).hex()
            inst.fmu.freeFMUstate(state)
        except Exception as exc:
            raise MasterError(inst.failure(f"saving the FMU state failed ({exc})")) from None
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(dict(start_time=start_time, step=step, every=every, algorithm=algorithm, steps=steps,
                                   states=states)))
    os.replace(tmp, path)


def _read_checkpoint(path, names, step, every, algorithm, start_time) -> dict:
    import json

    try:
        saved = json.loads(Path(path).read_text())
        mismatch = [f"{key} {saved[key]!r} (this run: {ours!r})" for key, ours in
                    (("step", step), ("every", every), ("algorithm", algorithm), ("start_time", start_time))
                    if saved[key] != ours]
        if sorted(saved["states"]) != sorted(names):
            mismatch.append(f"instances {sorted(saved['states'])} (this run: {sorted(names)})")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise MasterError(f"checkpoint {path}: not readable ({exc})") from None
    if mismatch:
        raise MasterError(f"checkpoint {path} is of another run: " + "; ".join(mismatch))
    if saved["steps"] % every:
        raise MasterError(f"checkpoint {path}: {saved['steps']} steps is not a multiple of every = {every}")
    return saved


def _restore(inst: _Instance, hex_state: str) -> None:
    try:
        state = inst.fmu.deSerializeFMUstate(bytes.fromhex(hex_state))
        inst.fmu.setFMUstate(state)
        inst.fmu.freeFMUstate(state)
    except Exception as exc:
        raise MasterError(inst.failure(f"restoring the FMU state failed ({exc})")) from None


def _fail(inst: _Instance, function: str, status: int, t: float) -> None:
    if status >= 4:
        inst.fatal = True
    name = STATUS[status] if 0 <= status < len(STATUS) else str(status)
    raise MasterError(inst.failure(f"{function} returned {name} at t = {t:.9g} s"))
