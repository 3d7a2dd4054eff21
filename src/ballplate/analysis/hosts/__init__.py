"""C hosts: the FMUs run where no Python is (cs_host.c, a plain C co-simulation master).

`compile_host` builds cs_host with the native build's toolchain (for glibc 2.17, so that it runs in
any Linux root the FMUs are meant for); `HostRun` turns a scenario (its components, start values,
connections and experiment) into cs_host's arguments, the variables by value reference from the
model descriptions; `run` runs it (optionally under a prefix: valgrind, callgrind, or inside a root
by chroot, where the host and the extracted FMUs are copied first) and reads the recorded values back,
bit for bit. Used by the tests (old-glibc root, small stacks, threads, valgrind) and by the bench.
"""

from __future__ import annotations

import array
import os
import shutil
import subprocess
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

HOST_SOURCE = Path(__file__).with_name("cs_host.c")
_TYPE_CODES = {"Real": "r", "Integer": "i", "Enumeration": "i", "Boolean": "b"}


class HostError(RuntimeError):
    """cs_host failed: its exit status and what it and the FMUs logged."""


def compile_host(dest: str | os.PathLike, target: str | None = None) -> Path:
    """cs_host compiled into dest (an executable; glibc 2.17's symbols by default; a Windows target's
    .exe loads FMUs' binaries/win64/*.dll)."""
    from ...fmu import toolchain
    from ...fmu.native import FMI_HEADERS

    kw = {} if target is None else {"target": target}
    windows = target is not None and "windows" in target
    return toolchain.compile_c(
        [HOST_SOURCE],
        Path(dest),
        shared=False,
        include_dirs=[FMI_HEADERS],
        libs=[] if windows else ["-ldl", "-lpthread"],
        warnings_as_errors=True,
        **kw,
    )


@dataclass(frozen=True)
class Unit:
    """One FMU instance of a host run: the extracted FMU, its model description's facts."""

    name: str
    folder: Path
    model: str
    guid: str
    variables: Mapping[str, tuple[int, str, str]]  # name -> (value reference, type, causality)


def extract(fmu: str | os.PathLike, dest: Path, name: str) -> Unit:
    """The FMU unzipped into dest/name, with its variables read from its model description."""
    from fmpy import read_model_description

    folder = dest / name
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    md = read_model_description(str(folder / "modelDescription.xml"))
    if md.coSimulation is None:
        raise HostError(f"{fmu}: no co-simulation interface")
    variables = {v.name: (v.valueReference, v.type, v.causality) for v in md.modelVariables}
    return Unit(name, folder, md.coSimulation.modelIdentifier, md.guid, variables)


@dataclass(frozen=True)
class HostRun:
    """A co-simulation for cs_host: units in stepping order, start values, connections, recorded
    variables ("instance.variable"), step and stop time (s)."""

    units: Sequence[Unit]
    starts: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    connections: Sequence[tuple[str, str]] = ()
    record: Sequence[str] = ()
    step: float = 1e-3
    stop: float = 1.0

    def _ref(self, qualified: str) -> tuple[int, int, str]:
        inst, var = qualified.split(".", 1)
        i = [u.name for u in self.units].index(inst)
        vr, vtype, _ = self.units[i].variables[var]
        return i, vr, vtype

    def arguments(self, root: Path | None = None) -> list[str]:
        """cs_host's arguments (without --out, --threads, ...); paths as seen from inside `root`."""
        args = ["--step", repr(self.step), "--stop", repr(self.stop)]
        for u in self.units:
            folder = u.folder if root is None else Path("/") / u.folder.relative_to(root)
            args += ["--fmu", str(folder), u.model, u.guid, u.name]
        for inst, values in self.starts.items():
            for var, value in values.items():
                i, vr, vtype = self._ref(f"{inst}.{var}")
                args += ["--set", str(i), _TYPE_CODES[vtype], str(vr), repr(float(value))]
        for src, dst in self.connections:
            (i, vr_out, _), (j, vr_in, _) = self._ref(src), self._ref(dst)
            args += ["--connect", str(i), str(vr_out), str(j), str(vr_in)]
        for qualified in self.record:
            i, vr, _ = self._ref(qualified)
            args += ["--record", str(i), str(vr)]
        return args


def from_scenario(sc, fmus: Mapping[str, str | os.PathLike], dest: Path, record: Sequence[str] = ()) -> HostRun:
    """A HostRun of scenario `sc` (Gauss-Seidel, in its order) on the FMUs `fmus` (instance -> .fmu),
    extracted under dest."""
    if sc.algorithm != "gauss-seidel":
        raise HostError(f"cs_host couples Gauss-Seidel only, not {sc.algorithm}")
    if sc.start_time != 0.0:
        raise HostError("cs_host starts at t = 0")
    order = list(sc.order or [c.name for c in sc.components])
    units = [extract(fmus[name], dest, name) for name in order]
    starts = {c.name: dict(c.start) for c in sc.components}
    connections = [(c.src, c.dst) for c in sc.connections]
    return HostRun(units, starts, connections, tuple(record), sc.step, sc.stop_time)


def read_records(path: Path, width: int) -> list[list[float]]:
    """The rows cs_host wrote, `width` doubles each (t and the recorded values), exact (machine order)."""
    values = array.array("d", path.read_bytes())
    return [list(values[k : k + width]) for k in range(0, len(values), width)]


def run(
    host: Path,
    plan: HostRun,
    *,
    prefix: Sequence[str] = (),
    root: Path | None = None,
    threads: int = 0,
    stack: int = 0,
    cycles: int = 0,
    timeout: float = 600,
) -> tuple[list[list[list[float]]], subprocess.CompletedProcess]:
    """Run cs_host on `plan`: each run's rows (one list per thread, one for no threads) and the process.
    With `root`, the host and the units (which must lie under root) run by `chroot root`; `prefix`
    goes before the host (valgrind ...). HostError when cs_host exits non-zero."""
    with tempfile.TemporaryDirectory(prefix="cs_host_", dir=root / "tmp" if root else None) as tmp:
        tmp = Path(tmp)
        exe = host
        if root is not None:
            exe = Path(shutil.copy2(host, tmp / host.name))
        out = tmp / "rows"
        inside = (lambda p: Path("/") / p.relative_to(root)) if root is not None else (lambda p: p)
        cmd = [*(["chroot", str(root)] if root is not None else []), *prefix, str(inside(exe))]
        cmd += plan.arguments(root) + ["--out", str(inside(out))]
        cmd += ["--threads", str(threads)] if threads else []
        cmd += ["--stack", str(stack)] if stack else []
        cmd += ["--cycles", str(cycles)] if cycles else []
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        if proc.returncode != 0:
            raise HostError(f"cs_host exited {proc.returncode}:\n{proc.stderr.strip()}")
        files = [Path(f"{out}.{k}") for k in range(threads)] if threads else [out]
        return [read_records(f, 1 + len(plan.record)) for f in files], proc
