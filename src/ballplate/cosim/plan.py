"""The wiring plan: which values are read from and written to each instance at every step.

Every output of every instance is read once per step into one row buffer (a `Block` per instance
and FMI type, the widest types first so that every value is aligned); logging a row is one copy of
it. An FMI 3.0 array output is one variable with several values, logged as NAME[1] .. NAME[n].
A `Link` passes values of one block on to one instance's inputs; when the inputs take the block's
first values in order and in the same C type, the block's buffer is passed as is; otherwise the
values are gathered (and converted, between FMI 2.0 and 3.0 types of one family: Real and Float64,
Integer and Int32, Boolean and Boolean) into the link's own buffer. The calls of the step loop are
bound once, as NamedTuples of C functions and their arguments.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from .instance import Instance
from .system import Connection, MasterError


class Block:
    """Values of one type read from one instance per step: its outputs, connected ones first."""

    def __init__(self, inst: Instance, vtype: str, names: list[str]):
        self.inst, self.vtype, self.names = inst, vtype, names
        self.labels = [label for x in names for label in inst.labels(x)]  # one per value
        self.n = len(self.labels)
        self.index = {x: i for i, x in enumerate(self.labels)}

    def bind(self, row: bytearray, offset: int) -> None:
        """Put this block's buffer inside the row buffer at offset."""
        self.vrs = (self.inst.vr_type() * len(self.names))(*[self.inst.vars[x].valueReference for x in self.names])
        self.buf = (self.inst.ctype(self.vtype) * self.n).from_buffer(row, offset)

    def args(self) -> tuple:
        """The arguments of this block's get call."""
        c = self.inst.fmu.component
        return (c, self.vrs, len(self.names), self.buf) + ((self.n,) if self.inst.version == 3 else ())


class Link:
    """Values passed from one block to one instance's inputs each time the block is read."""

    def __init__(self, block: Block, dst: Instance, dst_type: str, pairs: list[tuple[str, str]]):
        self.block, self.dst, self.dst_type, self.pairs = (
            block,
            dst,
            dst_type,
            pairs,
        )  # (source label, destination label)
        self.variables = list(dict.fromkeys(_variable(d) for _, d in pairs))
        expected = [label for v in self.variables for label in dst.labels(v)]
        if [d for _, d in pairs] != expected:
            raise MasterError(
                f"connections to {dst.name}: an array input must be connected whole and in order "
                f"(got {[d for _, d in pairs]}, need {expected})"
            )
        self.n = len(pairs)

    def bind(self) -> None:
        self.vrs = (self.dst.vr_type() * len(self.variables))(
            *[self.dst.vars[v].valueReference for v in self.variables]
        )
        src_index = [self.block.index[s] for s, _ in self.pairs]
        same_ctype = self.block.inst.ctype(self.block.vtype) is self.dst.ctype(self.dst_type)
        if src_index == list(range(self.n)) and same_ctype:
            self.buf, self.gather = self.block.buf, None
        else:
            self.buf = (self.dst.ctype(self.dst_type) * self.n)()
            src, dst = self.block.buf, self.buf

            def gather() -> None:
                for i, j in enumerate(src_index):
                    dst[i] = src[j]

            self.gather = gather

    def args(self) -> tuple:
        c = self.dst.fmu.component
        return (c, self.vrs, len(self.variables), self.buf) + ((self.n,) if self.dst.version == 3 else ())


class GetCall(NamedTuple):
    """fmiXGetType of one block, bound."""

    fn: Callable
    args: tuple
    inst: Instance
    name: str


class SetCall(NamedTuple):
    """fmiXSetType of one link, bound (gather copies the values first when they are not in order)."""

    gather: Callable | None
    fn: Callable
    args: tuple
    inst: Instance
    name: str


class Stage(NamedTuple):
    """One instance's doStep, and (Gauss-Seidel) the reads and writes right after it."""

    do_step: Callable
    component: object
    extra: tuple  # doStep's arguments after (instance, t, h)
    inst: Instance
    gets: list[GetCall]
    sets: list[SetCall]


class Plan:
    """Blocks, links and the row buffer of a system; the calls of the step loop."""

    def __init__(self, instances: dict[str, Instance], connections: Sequence[Connection]):
        self.instances = instances
        groups = _resolve(instances, connections)
        self.blocks: dict[tuple[str, str], Block] = {}
        # widest first; types of one width in the order the instances list them (not a set's: its order
        # follows PYTHONHASHSEED, and so did the CSV's columns)
        kinds = dict.fromkeys(t for inst in instances.values() for t in inst.value_types())
        widths = sorted(
            kinds,
            key=lambda t: -max(np.dtype(i.numpy_type(t)).itemsize for i in instances.values() if t in i.value_types()),
        )
        for vtype in widths:
            for name, inst in instances.items():
                if vtype not in inst.value_types():
                    continue
                first = next((pairs for (si, _, t, _), pairs in groups.items() if si == name and t == vtype), [])
                head = list(dict.fromkeys(_variable(s) for s, _ in first))
                logged = inst.outputs(vtype)
                if logged:
                    self.blocks[(name, vtype)] = Block(inst, vtype, head + [x for x in logged if x not in head])
        self.links: dict[str, list[Link]] = {n: [] for n in instances}
        for (si, di, vtype, dst_type), pairs in groups.items():
            self.links[si].append(Link(self.blocks[(si, vtype)], instances[di], dst_type, pairs))
        self.dtype = np.dtype(
            [(f"b{i}", b.inst.numpy_type(b.vtype), (b.n,)) for i, b in enumerate(self.blocks.values())]
        )
        self.row = bytearray(self.dtype.itemsize)  # one row buffer holds every block's values
        for i, b in enumerate(self.blocks.values()):
            b.bind(self.row, self.dtype.fields[f"b{i}"][1])
        for links in self.links.values():
            for link in links:
                link.bind()
        self.columns = ["time"] + [f"{b.inst.name}.{x}" for b in self.blocks.values() for x in b.labels]

    def gets(self, name: str) -> list[GetCall]:
        return [
            GetCall(b.inst.raw(f"{b.inst.prefix}Get{b.vtype}"), b.args(), b.inst, f"{b.inst.prefix}Get{b.vtype}")
            for (i, _), b in self.blocks.items()
            if i == name
        ]

    def sets(self, name: str) -> list[SetCall]:
        out = []
        for link in self.links[name]:
            fn = f"{link.dst.prefix}Set{link.dst_type}"
            out.append(SetCall(link.gather, link.dst.raw(fn), link.args(), link.dst, fn))
        return out

    def stages(self, order: Sequence[str], exchange_after_each: bool) -> list[Stage]:
        """doStep of each instance in order; with exchange_after_each (Gauss-Seidel) its reads and writes too."""
        out = []
        for n in order:
            inst = self.instances[n]
            out.append(
                Stage(
                    inst.raw(f"{inst.prefix}DoStep"),
                    inst.fmu.component,
                    inst.do_step_extra(),
                    inst,
                    self.gets(n) if exchange_after_each else [],
                    self.sets(n) if exchange_after_each else [],
                )
            )
        return out

    def output_slot(self, variable: str) -> tuple[object, int]:
        """(buffer, index) where the output "instance.variable" is read each step."""
        inst_name, _, var = variable.partition(".")
        if inst_name not in self.instances:
            raise MasterError(f"stop_when {variable!r}: no instance {inst_name!r}")
        v = self.instances[inst_name].variable(var, ("output",))
        block = self.blocks[(inst_name, v.type)]
        return block.buf, block.index[var]


def _variable(label: str) -> str:
    """The variable of a value's label: NAME of NAME[i]."""
    return label.split("[", 1)[0]


def _ends(inst: Instance, name: str, causality: tuple[str, ...], what: str) -> tuple[object, list[str]]:
    """The variable of a connection end (NAME, or one element NAME[i] of an array) and the labels it stands for."""
    var = inst.variable(_variable(name), causality)
    labels = inst.labels(var.name)
    if name != var.name:  # one element
        if name not in labels:
            raise MasterError(f"connection {what}: {inst.name}.{name} is not an element of {var.name} ({labels})")
        return var, [name]
    return var, labels


def _resolve(instances: dict[str, Instance], connections: Sequence[Connection]) -> dict[tuple, list[tuple[str, str]]]:
    """Connections checked and grouped: (source instance, destination instance, source type, destination
    type) -> [(source label, destination label)], arrays taken value by value."""
    groups: dict[tuple[str, str, str, str], list[tuple[str, str]]] = {}
    for c in connections:
        si, sv, di, dv = c.ends()
        for inst_name in (si, di):
            if inst_name not in instances:
                raise MasterError(
                    f"connection {c.src} -> {c.dst}: no instance {inst_name!r} (instances: {', '.join(instances)})"
                )
        src, dst = instances[si], instances[di]
        src_var, src_labels = _ends(src, sv, ("output",), f"{c.src} -> {c.dst}")
        dst_var, dst_labels = _ends(dst, dv, ("input",), f"{c.src} -> {c.dst}")
        if src.family(src_var.type) != dst.family(dst_var.type):
            raise MasterError(f"connection {c.src} -> {c.dst}: {src_var.type} output to {dst_var.type} input")
        if len(src_labels) != len(dst_labels):
            raise MasterError(f"connection {c.src} -> {c.dst}: {len(src_labels)} value(s) to {len(dst_labels)}")
        groups.setdefault((si, di, src_var.type, dst_var.type), []).extend(zip(src_labels, dst_labels))
    return groups


def exchange(gets: list[GetCall], sets: list[SetCall], t: float) -> None:
    """Read the blocks into the row buffer, then write the links (MasterError on a failed call)."""
    for fn, args, inst, name in gets:
        status = fn(*args)
        if status > 1:
            inst.fail(name, status, t)
    for gather, fn, args, inst, name in sets:
        if gather is not None:
            gather()
        status = fn(*args)
        if status > 1:
            inst.fail(name, status, t)
