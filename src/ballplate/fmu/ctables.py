"""The native FMUs' variable tables, written as C at build time from what the pythonfmu FMUs are made of.

Two sources, and nothing typed by hand: the model description of the pythonfmu FMU (each variable's
name, value reference, FMI type, causality, start value and, in FMI 3.0, its array dimension), which
its adapter declares from the model's declarations, and those declarations themselves
(ballplate.model.declared: the parameter sets' fields and ranges, the signals), in the order of the
FMU's `declared.Parts`. The two must name the same variables in the same order (else TableError).

The C file (see cmodel/tables.h) holds:
- `FMU_TABLES`: every variable's value reference, type, causality and slots (an FMI 3.0 array has
  one slot per element), and the start value of every slot (as hex floats: the same bits); the
  local variables of a Model Exchange interface (the states' derivatives, fmu/mexchange.py, after
  every declared variable) have slots but no declaration;
- `build_CLASS(slots, &params, err)` for each parameter set of the FMU: its nested sets first, then
  the check of declared.check on the values the host set: each range in field order ("name = value
  unit: must be RANGE", the Python's message), then the fields from their slots (the internal ones at
  their defaults), then each rule of the set's RULES, a hand-written C function named module_name as
  cmodel/README.md names functions (schedule.ball_edge_within_board: schedule_ball_edge_within_board);
- `read_CLASS(slots, &inputs)` and `publish_CLASS(&outputs, slots)` for the signals.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple
from xml.etree import ElementTree

from ..model import declared

_KINDS = {  # FMI type -> slot kind, the C union member
    "Real": ("SLOT_REAL", "real"),
    "Float64": ("SLOT_REAL", "real"),
    "Integer": ("SLOT_INTEGER", "integer"),
    "Int32": ("SLOT_INTEGER", "integer"),
    "UInt64": ("SLOT_UNSIGNED", "unsigned_"),
    "Boolean": ("SLOT_BOOLEAN", "boolean"),
}
_CAUSALITY = {
    "parameter": "PARAMETER",
    "input": "INPUT",
    "output": "OUTPUT",
    "independent": "INDEPENDENT",
    "local": "LOCAL",
}


class TableError(RuntimeError):
    """The model description and the declarations do not name the same variables."""


class Described(NamedTuple):
    """A variable as the model description gives it."""

    name: str
    vr: int
    fmi_type: str
    causality: str
    starts: tuple[str, ...]  # the start value's text, one per element ("" for none)
    count: int  # elements: 1, or an FMI 3.0 array's


def described(xml: bytes) -> list[Described]:
    """The variables of a model description (FMI 2.0 or 3.0), in its order."""
    root = ElementTree.fromstring(xml)
    out = []
    for v in root.find("ModelVariables"):
        element = v if root.get("fmiVersion", "").startswith("3") else next(iter(v))
        dims = v.findall("Dimension")
        count = int(dims[0].get("start")) if dims else 1
        start = element.get("start")
        starts = tuple(start.split()) if start is not None else ("",) * count
        out.append(
            Described(v.get("name"), int(v.get("valueReference")), element.tag, v.get("causality"), starts, count)
        )
    return out


def _hex(x: float) -> str:
    """A double as a C literal with its exact bits."""
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    if math.isnan(x):
        return "NAN"
    return float.hex(x) if x != 0.0 or math.copysign(1.0, x) > 0 else "-0.0"


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _slot_value(kind: str, text: str) -> str:
    if kind == "real":
        return f"{{.real = {_hex(float(text)) if text else '0.0'}}}"
    if kind == "boolean":
        return f"{{.boolean = {'true' if text in ('true', '1') else 'false'}}}"
    if kind == "unsigned_":
        return f"{{.unsigned_ = {int(text) if text else 0}ULL}}"
    return f"{{.integer = {int(text) if text else 0}LL}}"


class Slots:
    """The slot of every declared name (members of an FMI 3.0 array get consecutive slots)."""

    def __init__(self, variables: list[Described], names: list[str], arrays: dict[str, tuple[str, ...]]):
        self.index: dict[str, tuple[int, str]] = {}  # declared name -> (slot, union member)
        wanted, n = list(names), 0
        for v in variables:
            if v.causality == "independent":
                continue
            if (
                v.causality == "local"
            ):  # a state's derivative (Model Exchange, fmu/mexchange.py): a slot, no declaration
                n += v.count
                continue
            members = arrays.get(v.name, (v.name,)) if v.count > 1 else (v.name,)
            if len(members) != v.count:
                raise TableError(f"{v.name}: {v.count} elements in the model description, {len(members)} declared")
            for m in members:
                self.index[m] = (n, _KINDS[v.fmi_type][1])
                n += 1
        if list(self.index) != wanted:
            raise TableError(f"the model description's variables {list(self.index)} are not the declared {wanted}")
        self.count = n

    def __getitem__(self, name: str) -> tuple[int, str]:
        return self.index[name]


def _table(variables: list[Described]) -> list[str]:
    lines, slot = ["static const VarInfo VARIABLES[] = {"], 0
    for v in variables:
        kind = _KINDS[v.fmi_type][0]
        first = 0 if v.causality == "independent" else slot
        lines.append(
            f"    {{{_c_string(v.name)}, {v.vr}, {kind}, {_c_string(v.fmi_type)}, "
            f"CAUSALITY_{_CAUSALITY[v.causality]}, {first}, {v.count}}},"
        )
        slot += 0 if v.causality == "independent" else v.count
    return [*lines, "};", ""]


def _starts(variables: list[Described]) -> list[str]:
    lines = ["static const Slot STARTS[] = {"]
    for v in variables:
        if v.causality == "independent":
            continue
        member = _KINDS[v.fmi_type][1]
        for i, text in enumerate(v.starts):
            label = v.name if v.count == 1 else f"{v.name}[{i + 1}]"
            lines.append(f"    {_slot_value(member, text)}, /* {label} = {text} */")
    return [*lines, "};", ""]


def _side(x: str, op: str, bound: float, integer: bool, unsigned: bool = False) -> str:
    """One comparison of value x with a bound: as integers where both are, else as doubles. A signed
    slot (int64) is below every bound past INT64_MAX: that side is `true` (a comparison of int64 with
    an unsigned literal would be a signed/unsigned comparison)."""
    if integer and not isinstance(bound, float):
        if not unsigned and bound >= 2**63:
            return "true" if op in ("<", "<=") else "false"
        return f"{x} {op} {bound}{'LL' if bound < 2**63 else 'ULL'}"
    return f"{'(double)' if integer else ''}{x} {op} {_hex(float(bound))}"


def _condition(x: str, rng: declared.Range, kind: str) -> str:
    """The C condition that value x is in the range (NaN is in none)."""
    if isinstance(rng, declared.OneOf):
        return "(" + " || ".join(f"{x} == {v}" for v in rng.values) + ")"
    integer, unsigned = kind != "real", kind == "unsigned_"
    high = _side(x, "<" if rng.high_open else "<=", rng.high, integer, unsigned)
    if kind == "unsigned_" and not isinstance(rng.low, float) and rng.low <= 0 and not rng.low_open:
        return f"({high})"  # an unsigned value is never below 0
    return f"({_side(x, '>' if rng.low_open else '>=', rng.low, integer, unsigned)} && {high})"


def _format(kind: str) -> str:
    return {"real": "{r}", "integer": "{d}", "unsigned_": "{u}", "boolean": "{d}"}[kind]


def _c_type_of(kind: str) -> str:
    return {"real": "double", "integer": "long long", "unsigned_": "unsigned long long", "boolean": "int"}[kind]


class _Builder:
    """The build_* functions of one FMU's parameter sets, nested sets first."""

    def __init__(self, slots: Slots):
        self.slots, self.functions, self.done = slots, [], set()

    def add(self, cls: type) -> None:
        if cls.__name__ in self.done:
            return
        fields = dataclasses.fields(cls)
        for f in fields:
            if isinstance(declared.declaration(f), declared.Group):
                self.add(declared.declaration(f).cls)
        body = [
            f"/* {cls.__name__} from its slots, checked as declared.check does: ranges in field order, then RULES. */",
            f"int build_{cls.__name__}(const Slot *s, {cls.__name__} *p, ModelError *err) {{",
        ]
        body += self._nested(fields) + self._checks(fields) + self._assignments(fields)
        body += [f"    if ({_c_rule(rule)}(p, err)) return (int)err->kind;" for rule in declared.rules(cls)]
        if "err" not in "".join(body[2:]):  # nothing after the signature reports through err
            body.append("    (void)err; /* a set with no check and no rule */")
        self.functions += [*body, "    return 0;", "}", ""]
        self.done.add(cls.__name__)

    def _nested(self, fields) -> list[str]:
        """The nested sets first (Python builds them, and so checks them, as it reads the fields)."""
        out = []
        for f in fields:
            decl = declared.declaration(f)
            if isinstance(decl, declared.Group):
                out.append(f"    if (build_{decl.cls.__name__}(s, &p->{f.name}, err)) return (int)err->kind;")
        return out

    def _checks(self, fields) -> list[str]:
        """Each FMU variable's range, on the value the host set (its slot), in field order (the internal
        fields keep their defaults, which are in their ranges)."""
        out = []
        for f in fields:
            decl = declared.declaration(f)
            if not isinstance(decl, declared.Var) or decl.range is None:
                continue
            slot, kind = self.slots[f.name]
            value = f"s[{slot}].{kind}"
            message = (
                declared.refusal(f.name, "\0", decl.unit, decl.range.allowed()).replace("{", "{{").replace("}", "}}")
            )
            message = message.replace(repr("\0"), _format(kind))
            out.append(f"    if (!{_condition(value, decl.range, kind)})")
            out.append(f"        return model_fail(err, ERR_VALUE, {_c_string(message)}, ({_c_type_of(kind)}){value});")
        return out

    def _assignments(self, fields) -> list[str]:
        out = []
        for f in fields:
            decl = declared.declaration(f)
            if isinstance(decl, declared.Var):
                slot, member = self.slots[f.name]
                out.append(f"    p->{f.name} = s[{slot}].{member};")
            elif isinstance(decl, declared.Internal):
                out.append(f"    p->{f.name} = {_hex(float(f.default))}; /* internal: {decl.why} */")
        return out


def _c_rule(rule) -> str:
    """The C name of a rule: module_name (pantograph.d_below_two_l is pantograph_d_below_two_l, README.md)."""
    return f"{rule.__module__.rsplit('.', 1)[-1]}_{rule.__name__}"


def _signals(cls: type, slots: Slots, direction: str) -> list[str]:
    sig = "const Slot *s, {0} *v" if direction == "read" else "const {0} *v, Slot *s"
    lines = [f"void {direction}_{cls.__name__}({sig.format(cls.__name__)}) {{"]
    for name in cls._fields:
        slot, member = slots[name]
        lines.append(
            f"    v->{name} = s[{slot}].{member};" if direction == "read" else f"    s[{slot}].{member} = v->{name};"
        )
    return [*lines, "}", ""]


def _names(parts: declared.Parts) -> list[str]:
    names = [v.name for cls in parts.parameters for v in declared.variables(cls)]
    return names + [n for cls in (*parts.inputs, *parts.outputs) for n in cls._fields]


def generate(model: str, xml: bytes, parts: declared.Parts, headers: tuple[str, ...]) -> str:
    """The C source of an FMU's tables (see the module docstring) from its model description and parts;
    `headers`: the cmodel headers that declare its structs and rules."""
    root = ElementTree.fromstring(xml)
    version = 3 if root.get("fmiVersion", "").startswith("3") else 2
    token = root.get("instantiationToken" if version == 3 else "guid")
    variables = described(xml)
    arrays = {a: members for a, (_, members) in declared.arrays(*parts.outputs, *parts.inputs).items()}
    slots = Slots(variables, _names(parts), arrays)
    builder = _Builder(slots)
    for cls in parts.parameters:
        builder.add(cls)
    out = [
        f"/* {model}, FMI {version}.0: its variables, and the model's parameters, inputs and outputs from their slots.",
        " * Generated by ballplate.fmu.ctables from the model description of the pythonfmu FMU and the model's",
        " * declarations (ballplate.model.declared) when the native FMU is built: do not edit. */",
        "#include <math.h>",
        "#include <stdbool.h>",
        "",
        '#include "errors.h"',
        '#include "tables.h"',
        *(f'#include "{h}"' for h in headers),
        "",
        *_table(variables),
        *_starts(variables),
        f"const FmuTables FMU_TABLES = {{{_c_string(model)}, {_c_string(token)}, {version}, VARIABLES,",
        f"                               {len(variables)}, STARTS, {slots.count}}};",
        "",
        *builder.functions,
    ]
    for cls in parts.inputs:
        out += _signals(cls, slots, "read")
    for cls in parts.outputs:
        out += _signals(cls, slots, "publish")
    return "\n".join(out)


def prototypes(parts: declared.Parts, headers: tuple[str, ...] = ()) -> str:
    """The declarations of what `generate` writes, for the FMU's adapter (generated.h); `headers`: the
    cmodel headers that declare its structs, as for `generate`."""
    out = [
        "/* Generated by ballplate.fmu.ctables: what the FMU's tables file defines. */",
        "#ifndef BALLPLATE_GENERATED_H",
        "#define BALLPLATE_GENERATED_H",
        '#include "errors.h"',
        '#include "tables.h"',
        *(f'#include "{h}"' for h in headers),
        "",
    ]
    out.append("extern const FmuTables FMU_TABLES;")
    seen = []

    def visit(cls: type) -> None:
        for f in dataclasses.fields(cls):
            if isinstance(declared.declaration(f), declared.Group):
                visit(declared.declaration(f).cls)
        if cls.__name__ not in seen:
            seen.append(cls.__name__)

    for cls in parts.parameters:
        visit(cls)
    out += [f"int build_{name}(const Slot *s, {name} *p, ModelError *err);" for name in seen]
    out += [f"void read_{cls.__name__}(const Slot *s, {cls.__name__} *v);" for cls in parts.inputs]
    out += [f"void publish_{cls.__name__}(const {cls.__name__} *v, Slot *s);" for cls in parts.outputs]
    return "\n".join([*out, "#endif"]) + "\n"


__all__ = ["Described", "TableError", "described", "generate", "prototypes"]
