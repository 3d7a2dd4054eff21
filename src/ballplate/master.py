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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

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
    """What a run produced: column names, the logged samples, the CSV path (None if not written)."""

    columns: list[str]
    data: np.ndarray
    csv: Path | None
    steps: int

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
    """Values of one type read from one instance per step: the logged outputs and connection sources."""

    def __init__(self, inst: _Instance, vtype: str, names: list[str]):
        from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference

        self.inst, self.vtype, self.names = inst, vtype, names
        n = len(names)
        self.n = n
        self.vrs = (fmi2ValueReference * n)(*[inst.vars[x].valueReference for x in names])
        ctype = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}[vtype]
        self.buf = (ctype * n)()
        self.view = np.ctypeslib.as_array(self.buf)
        self.get = _raw(inst.fmu, f"fmi2Get{vtype}")
        self.index = {x: i for i, x in enumerate(names)}


class _Link:
    """Values copied from one block to one instance's inputs each time the block is read."""

    def __init__(self, block: _Block, dst: _Instance, pairs: list[tuple[str, str]]):
        from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference

        n = len(pairs)
        self.n = n
        self.dst = dst
        self.src_index = np.array([block.index[s] for s, _ in pairs], dtype=np.intp)
        self.vrs = (fmi2ValueReference * n)(*[dst.vars[d].valueReference for _, d in pairs])
        ctype = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}[block.vtype]
        self.buf = (ctype * n)()
        self.view = np.ctypeslib.as_array(self.buf)
        self.set = _raw(dst.fmu, f"fmi2Set{block.vtype}")
        self.block = block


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
) -> RunResult:
    """Co-simulate `components` coupled by `connections` from start_time to stop_time (s) with step h (s).

    Every output (and every connection's source) of every instance is logged at every `every`-th
    communication point. `order` is the Gauss-Seidel stepping order (default: as listed).
    Raises MasterError with one clear line (and the FMU's log) on any failure.
    """
    if algorithm not in ("gauss-seidel", "jacobi"):
        raise MasterError(f"algorithm {algorithm!r}: expected 'gauss-seidel' or 'jacobi'")
    if not (math.isfinite(step) and step > 0):
        raise MasterError(f"step = {step!r} s: must be finite and > 0")
    if not (math.isfinite(start_time) and math.isfinite(stop_time) and stop_time >= start_time):
        raise MasterError(f"start/stop time {start_time!r}/{stop_time!r} s: need finite values with stop >= start")
    if int(every) != every or every < 1:
        raise MasterError(f"every = {every!r}: must be a whole number >= 1")
    names = [c.name for c in components]
    if len(set(names)) != len(names) or any(not n or "." in n for n in names):
        raise MasterError(f"instance names {names}: must be unique, non-empty and without '.'")
    order = list(order) if order else names
    if sorted(order) != sorted(names):
        raise MasterError(f"order {order}: must list every instance {names} once")
    conns = [Connection.parse(c) if isinstance(c, str) else c for c in connections]
    n_steps = int(round((stop_time - start_time) / step))
    if abs(n_steps * step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
        raise MasterError(f"stop_time - start_time = {stop_time - start_time!r} s is not a whole number of steps of {step!r} s")

    csv_path = Path(csv) if csv is not None else None
    partial = csv_path.with_name(csv_path.stem + ".partial.csv") if csv_path else None
    workdir = Path(tempfile.mkdtemp(prefix="ballplate_"))
    instances: dict[str, _Instance] = {}
    writer = None
    try:
        for comp in components:
            instances[comp.name] = _Instance(comp, workdir, log_to)

        # connections resolved once: (src instance, dst instance, type) -> pairs
        groups: dict[tuple[str, str, str], list[tuple[str, str]]] = {}
        for c in conns:
            si, sv = c.src.split(".", 1)
            di, dv = c.dst.split(".", 1)
            for inst_name, text in ((si, c.src), (di, c.dst)):
                if inst_name not in instances:
                    raise MasterError(f"connection {c.src} -> {c.dst}: no instance {inst_name!r} (instances: {', '.join(names)})")
            src_var = instances[si].variable(sv, ("output",))
            dst_var = instances[di].variable(dv, ("input",))
            if src_var.type != dst_var.type:
                raise MasterError(f"connection {c.src} -> {c.dst}: {src_var.type} output to {dst_var.type} input")
            groups.setdefault((si, di, src_var.type), []).append((sv, dv))

        # blocks: per instance and type, every output plus connection sources
        blocks: dict[tuple[str, str], _Block] = {}
        for name, inst in instances.items():
            for vtype in ("Real", "Integer", "Boolean"):
                logged = [v.name for v in inst.md.modelVariables if v.causality == "output" and v.type == vtype]
                if logged:
                    blocks[(name, vtype)] = _Block(inst, vtype, logged)
        links_from: dict[str, list[_Link]] = {n: [] for n in names}
        for (si, di, vtype), pairs in groups.items():
            links_from[si].append(_Link(blocks[(si, vtype)], instances[di], pairs))
        blocks_of = {n: [b for (i, _), b in blocks.items() if i == n] for n in names}

        columns = ["time"] + [f"{b.inst.name}.{x}" for b in blocks.values() for x in b.names]

        # initialisation
        for comp in components:
            inst = instances[comp.name]
            try:
                inst.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
                inst.fmu.enterInitializationMode()
                for var, value in comp.start.items():
                    _set_start(inst, var, value)
                inst.fmu.exitInitializationMode()
            except MasterError:
                raise
            except Exception as exc:
                raise MasterError(inst.failure(f"initialisation failed ({exc})")) from None

        n_rows = n_steps // every + 1
        data = np.empty((n_rows, len(columns)))
        row = flushed = 0
        slices = []
        col = 1
        for b in blocks.values():
            slices.append((b, slice(col, col + b.n)))
            col += b.n
        if csv_path is not None:
            csv_path.parent.mkdir(parents=True, exist_ok=True)
            for stale in (csv_path, partial):
                if stale.exists():
                    stale.unlink()
            writer = _CsvWriter(partial, columns)

        def read(name: str) -> None:
            for b in blocks_of[name]:
                status = b.get(b.inst.fmu.component, b.vrs, b.n, b.buf)
                if status > 1:
                    _fail(b.inst, f"fmi2Get{b.vtype}", status, t)

        def push(name: str) -> None:
            for link in links_from[name]:
                np.take(link.block.view, link.src_index, out=link.view)
                status = link.set(link.dst.fmu.component, link.vrs, link.n, link.buf)
                if status > 1:
                    _fail(link.dst, f"fmi2Set{link.block.vtype}", status, t)

        def record(row: int, t: float) -> None:
            data[row, 0] = t
            for b, s in slices:
                data[row, s] = b.view

        # initial outputs, propagated before the first step
        t = start_time
        for name in names:
            read(name)
        for name in names:
            push(name)
        record(0, t)
        row = 1

        steppers = [(instances[n], _raw(instances[n].fmu, "fmi2DoStep"), instances[n].fmu.component, n) for n in order]
        progress_every = max(1, n_steps // 100)
        for k in range(n_steps):
            t = start_time + k * step
            if algorithm == "gauss-seidel":
                for inst, do_step, comp, name in steppers:
                    status = do_step(comp, t, step, 1)
                    if status > 1:
                        _fail(inst, "fmi2DoStep", status, t)
                    read(name)
                    push(name)
            else:
                for inst, do_step, comp, name in steppers:
                    status = do_step(comp, t, step, 1)
                    if status > 1:
                        _fail(inst, "fmi2DoStep", status, t)
                for name in names:
                    read(name)
                for name in names:
                    push(name)
            if (k + 1) % every == 0:
                record(row, start_time + (k + 1) * step)
                row += 1
                if writer is not None and row - flushed >= 2000:
                    writer.write(data[flushed:row])
                    flushed = row
            if progress is not None and k % progress_every == 0:
                progress(k / n_steps)
        if writer is not None:
            writer.write(data[flushed:row])
            writer.close()
            writer = None
            os.replace(partial, csv_path)
        if progress is not None:
            progress(1.0)
        return RunResult(columns, data[:row], csv_path, n_steps)
    except MasterError:
        raise
    except Exception as exc:  # anything unexpected still frees the instances and names itself
        raise MasterError(f"co-simulation failed: {type(exc).__name__}: {exc}") from exc
    finally:
        if writer is not None:
            try:
                writer.write(data[flushed:row])
            except Exception:
                pass
            writer.close()
        for inst in instances.values():
            inst.free()
        shutil.rmtree(workdir, ignore_errors=True)


def _fail(inst: _Instance, function: str, status: int, t: float) -> None:
    if status >= 4:
        inst.fatal = True
    name = STATUS[status] if 0 <= status < len(STATUS) else str(status)
    raise MasterError(inst.failure(f"{function} returned {name} at t = {t:.9g} s"))


class _CsvWriter:
    """Streams rows to a CSV file (cross-check rules; %.17g round-trips every double)."""

    def __init__(self, path: Path, columns: list[str]):
        self.f = open(path, "w", newline="")
        self.f.write(",".join(f'"{c}"' for c in columns) + "\n")

    def write(self, rows: np.ndarray) -> None:
        if len(rows):
            np.savetxt(self.f, rows, fmt="%.17g", delimiter=",")
            self.f.flush()

    def close(self) -> None:
        if not self.f.closed:
            self.f.close()
