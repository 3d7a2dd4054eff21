"""The wiring plan: which values are read from and written to each instance at every step.

Every output of every instance is read once per step into one row buffer (a `Block` per instance
and FMI type, Reals first so that they are 8-byte aligned); logging a row is one copy of it.
A `Link` passes values of one block on to one instance's inputs; when the inputs take the block's
first values in order (the plan puts connected outputs first), the block's buffer is passed as is.
The calls of the step loop are bound once, as NamedTuples of C functions and ctypes arrays.
"""
from __future__ import annotations

from typing import Callable, NamedTuple, Sequence

import numpy as np

from .instance import Instance
from .system import Connection, MasterError

VTYPES = ("Real", "Integer", "Boolean")  # Reals first: 8-byte aligned in the row
NUMPY_TYPES = {"Real": "<f8", "Integer": "<i4", "Boolean": "<i4"}


def ctype(vtype: str):
    """The ctypes type of an FMI 2.0 variable type (fmpy imported only when a run starts)."""
    from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real

    return {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}[vtype]


class Block:
    """Values of one type read from one instance per step: its outputs, connected ones first."""

    def __init__(self, inst: Instance, vtype: str, names: list[str]):
        self.inst, self.vtype, self.names = inst, vtype, names
        self.n = len(names)
        self.index = {x: i for i, x in enumerate(names)}

    def bind(self, row: bytearray, offset: int) -> None:
        """Put this block's buffer inside the row buffer at offset."""
        from fmpy.fmi2 import fmi2ValueReference

        self.vrs = (fmi2ValueReference * self.n)(*[self.inst.vars[x].valueReference for x in self.names])
        self.buf = (ctype(self.vtype) * self.n).from_buffer(row, offset)


class Link:
    """Values passed from one block to one instance's inputs each time the block is read."""

    def __init__(self, block: Block, dst: Instance, pairs: list[tuple[str, str]]):
        self.block, self.dst, self.pairs = block, dst, pairs
        self.n = len(pairs)

    def bind(self) -> None:
        from fmpy.fmi2 import fmi2ValueReference

        self.vrs = (fmi2ValueReference * self.n)(*[self.dst.vars[d].valueReference for _, d in self.pairs])
        src_index = [self.block.index[s] for s, _ in self.pairs]
        if src_index == list(range(self.n)):
            self.buf, self.gather = self.block.buf, None
        else:
            self.buf = (ctype(self.block.vtype) * self.n)()
            src, dst = self.block.buf, self.buf

            def gather() -> None:
                for i, j in enumerate(src_index):
                    dst[i] = src[j]

            self.gather = gather


class GetCall(NamedTuple):
    """fmi2GetXxx of one block, bound."""

    fn: Callable
    component: object
    vrs: object
    n: int
    buf: object
    inst: Instance
    name: str


class SetCall(NamedTuple):
    """fmi2SetXxx of one link, bound (gather copies the values first when they are not in order)."""

    gather: Callable | None
    fn: Callable
    component: object
    vrs: object
    n: int
    buf: object
    inst: Instance
    name: str


class Stage(NamedTuple):
    """One instance's doStep, and (Gauss-Seidel) the reads and writes right after it."""

    do_step: Callable
    component: object
    inst: Instance
    gets: list[GetCall]
    sets: list[SetCall]


class Plan:
    """Blocks, links and the row buffer of a system; the calls of the step loop."""

    def __init__(self, instances: dict[str, Instance], connections: Sequence[Connection]):
        self.instances = instances
        groups = _resolve(instances, connections)
        self.blocks: dict[tuple[str, str], Block] = {}
        for vtype in VTYPES:
            for name, inst in instances.items():
                first = next((pairs for (si, _, t), pairs in groups.items() if si == name and t == vtype), [])
                head = list(dict.fromkeys(s for s, _ in first))
                logged = inst.outputs(vtype)
                if logged:
                    self.blocks[(name, vtype)] = Block(inst, vtype, head + [x for x in logged if x not in head])
        self.links: dict[str, list[Link]] = {n: [] for n in instances}
        for (si, di, vtype), pairs in groups.items():
            self.links[si].append(Link(self.blocks[(si, vtype)], instances[di], pairs))
        self.dtype = np.dtype([(f"b{i}", NUMPY_TYPES[b.vtype], (b.n,)) for i, b in enumerate(self.blocks.values())])
        self.row = bytearray(self.dtype.itemsize)  # one row buffer holds every block's values
        for i, b in enumerate(self.blocks.values()):
            b.bind(self.row, self.dtype.fields[f"b{i}"][1])
        for links in self.links.values():
            for link in links:
                link.bind()
        self.columns = ["time"] + [f"{b.inst.name}.{x}" for b in self.blocks.values() for x in b.names]

    def gets(self, name: str) -> list[GetCall]:
        return [GetCall(b.inst.raw(f"fmi2Get{b.vtype}"), b.inst.fmu.component, b.vrs, b.n, b.buf, b.inst,
                        f"fmi2Get{b.vtype}") for (i, _), b in self.blocks.items() if i == name]

    def sets(self, name: str) -> list[SetCall]:
        return [SetCall(link.gather, link.dst.raw(f"fmi2Set{link.block.vtype}"), link.dst.fmu.component, link.vrs,
                        link.n, link.buf, link.dst, f"fmi2Set{link.block.vtype}") for link in self.links[name]]

    def stages(self, order: Sequence[str], exchange_after_each: bool) -> list[Stage]:
        """doStep of each instance in order; with exchange_after_each (Gauss-Seidel) its reads and writes too."""
        return [Stage(self.instances[n].raw("fmi2DoStep"), self.instances[n].fmu.component, self.instances[n],
                      self.gets(n) if exchange_after_each else [], self.sets(n) if exchange_after_each else [])
                for n in order]

    def output_slot(self, variable: str) -> tuple[object, int]:
        """(buffer, index) where the output "instance.variable" is read each step."""
        inst_name, _, var = variable.partition(".")
        if inst_name not in self.instances:
            raise MasterError(f"stop_when {variable!r}: no instance {inst_name!r}")
        v = self.instances[inst_name].variable(var, ("output",))
        block = self.blocks[(inst_name, v.type)]
        return block.buf, block.index[var]


def _resolve(instances: dict[str, Instance], connections: Sequence[Connection]) -> dict[tuple, list[tuple[str, str]]]:
    """Connections checked and grouped: (source instance, destination instance, type) -> [(src var, dst var)]."""
    groups: dict[tuple[str, str, str], list[tuple[str, str]]] = {}
    for c in connections:
        si, sv, di, dv = c.ends()
        for inst_name in (si, di):
            if inst_name not in instances:
                raise MasterError(f"connection {c.src} -> {c.dst}: no instance {inst_name!r} "
                                  f"(instances: {', '.join(instances)})")
        src_var = instances[si].variable(sv, ("output",))
        dst_var = instances[di].variable(dv, ("input",))
        if src_var.type != dst_var.type:
            raise MasterError(f"connection {c.src} -> {c.dst}: {src_var.type} output to {dst_var.type} input")
        groups.setdefault((si, di, src_var.type), []).append((sv, dv))
    return groups


def exchange(gets: list[GetCall], sets: list[SetCall], t: float) -> None:
    """Read the blocks into the row buffer, then write the links (MasterError on a failed call)."""
    for fn, component, vrs, n, buf, inst, name in gets:
        status = fn(component, vrs, n, buf)
        if status > 1:
            inst.fail(name, status, t)
    for gather, fn, component, vrs, n, buf, inst, name in sets:
        if gather is not None:
            gather()
        status = fn(component, vrs, n, buf)
        if status > 1:
            inst.fail(name, status, t)
