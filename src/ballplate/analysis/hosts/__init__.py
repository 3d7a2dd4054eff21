"""C hosts: the FMUs run where no Python is (cs_host.c, a plain C co-simulation master).

`compile_host` builds cs_host with the native build's toolchain for a platform (platforms.py: linux64
for glibc 2.17, so that it runs in any Linux root the FMUs are meant for; win64, run by Wine;
aarch64-linux, run by qemu-user: launchers.py finds them); `HostRun` turns a scenario (its components, start values,
connections and experiment) into cs_host's arguments, the variables by value reference from the
model descriptions; `run` runs it (optionally under a prefix: valgrind, callgrind, Wine or qemu; or
inside a root by chroot, where the host and the extracted FMUs are copied first) and reads the
recorded values back, bit for bit. Used by the tests (old-glibc root, small stacks, threads, valgrind) and by the bench.
"""

from __future__ import annotations

import array
import math
import os
import shutil
import subprocess
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

HOST_SOURCE = Path(__file__).with_name("cs_host.c")
_TYPE_CODES = {"Real": "r", "Float64": "r", "Integer": "i", "Int32": "i", "Enumeration": "i", "Boolean": "b"}


class HostError(RuntimeError):
    """cs_host failed: its exit status and what it and the FMUs logged."""


def compile_host(dest: str | os.PathLike, platform: str = "linux64") -> Path:
    """cs_host compiled into dest for `platform` (platforms.PLATFORMS: linux64 with glibc 2.17's
    symbols; a win64 .exe loads FMUs' binaries/win64/*.dll, an aarch64-linux one binaries/aarch64-linux)."""
    from ...fmu import platforms, toolchain
    from ...fmu.native import FMI_HEADERS

    target = platforms.PLATFORMS[platform]
    Path(dest).parent.mkdir(parents=True, exist_ok=True)
    return toolchain.compile_c(
        [HOST_SOURCE],
        Path(dest),
        target=target.target,
        shared=False,
        include_dirs=[FMI_HEADERS],
        libs=[] if target.windows else ["-ldl", "-lpthread"],
        warnings_as_errors=True,
    )


@dataclass(frozen=True)
class Unit:
    """One FMU instance of a host run: the extracted FMU, its model description's facts."""

    name: str
    folder: Path
    model: str
    guid: str  # FMI 3.0: the instantiationToken
    variables: Mapping[str, tuple[int, str, str]]  # name -> (value reference, type, causality)
    fmi: int = 2
    sizes: Mapping[str, int] = field(default_factory=dict)  # FMI 3.0 arrays: name -> values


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
    fmi = int(md.fmiVersion.split(".")[0])
    token = md.guid if fmi == 2 else md.instantiationToken
    sizes = {v.name: math.prod(int(d.start) for d in v.dimensions) for v in md.modelVariables if v.dimensions}
    return Unit(name, folder, md.coSimulation.modelIdentifier, token, variables, fmi, sizes)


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
        if var not in self.units[i].variables:
            raise HostError(f"{qualified}: no such variable (an FMI 3.0 array is connected whole, ARRAY[1] .. [n])")
        vr, vtype, _ = self.units[i].variables[var]
        return i, vr, vtype

    def _links(self) -> list[tuple[str, str, int, int]]:
        """The connections as cs_host takes them: (source, destination, the values each holds), an FMI
        3.0 array named whole (ARRAY for ARRAY[k]); its elements must be connected in order, from [1]."""
        links, next_element = [], {}
        for end_pair in self.connections:
            link = []
            for end in end_pair:
                base, _, index = end.partition("[")
                size = self._size(base)
                if index:
                    k = int(index.rstrip("]"))
                    if k != next_element.get((end_pair.index(end), base), 1) or k > size:
                        raise HostError(f"{end}: an FMI 3.0 array is connected whole and in order, from [1]")
                    next_element[(end_pair.index(end), base)] = k % size + 1
                elif size != 1:
                    raise HostError(f"{end}: an array of {size} is connected element by element, {end}[1] ..")
                link.append((base, size))
            (src, n_src), (dst, n_dst) = link
            links.append((src, dst, n_src, n_dst))
        return links

    def _size(self, qualified: str) -> int:
        inst, var = qualified.split(".", 1)
        unit = self.units[[u.name for u in self.units].index(inst)]
        return unit.sizes.get(var, 1)

    def arguments(self, root: Path | None = None) -> list[str]:
        """cs_host's arguments (without --out, --threads, ...); paths as seen from inside `root`."""
        args = ["--step", repr(self.step), "--stop", repr(self.stop)]
        for u in self.units:
            folder = u.folder if root is None else Path("/") / u.folder.relative_to(root)
            args += ["--fmu" if u.fmi == 2 else "--fmu3", str(folder), u.model, u.guid, u.name]
        for inst, values in self.starts.items():
            for var, value in values.items():
                i, vr, vtype = self._ref(f"{inst}.{var}")
                args += ["--set", str(i), _TYPE_CODES[vtype], str(vr), repr(float(value))]
        for src, dst, n_src, n_dst in self._links():
            (i, vr_out, _), (j, vr_in, _) = self._ref(src), self._ref(dst)
            args += ["--connect", str(i), str(vr_out), str(j), str(vr_in)]
            args += [str(n_src), str(n_dst)] if (n_src, n_dst) != (1, 1) else []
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
    reopen: bool = False,
    logging: bool = False,
    env: Mapping[str, str] | None = None,
    timeout: float = 600,
) -> tuple[list[list[list[float]]], subprocess.CompletedProcess]:
    """Run cs_host on `plan`: each run's rows (one list per thread, one for no threads; with `reopen`,
    the run after the binaries were closed and loaded again last) and the process; `logging`: the
    instances log (their messages in the process's stderr). With `root`, the
    host and the units (which must lie under root) run by `chroot root`; `prefix` goes before the host
    (valgrind, wine, qemu ...), `env` is its environment. HostError when cs_host exits non-zero."""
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
        cmd += ["--reopen"] if reopen else []
        cmd += ["--logging"] if logging else []
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
        if proc.returncode != 0:
            raise HostError(f"cs_host exited {proc.returncode}:\n{proc.stderr.strip()}")
        files = [Path(f"{out}.{k}") for k in range(threads)] if threads else [out]
        files += [Path(f"{out}.reopened")] if reopen else []
        return [read_records(f, 1 + len(plan.record)) for f in files], proc
