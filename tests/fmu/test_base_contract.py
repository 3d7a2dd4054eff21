"""The FMU base's parts and its dialects keep the contract of fmu/protocol.py: each uses of the others
only what the contract lists, each dialect has all the base needs, and the tables cover every call
and causality."""

import ast
import inspect
from pathlib import Path

import pytest

from ballplate.fmu import fmi2, fmi3, protocol
from ballplate.fmu.build import fmu_class
from ballplate.fmu.protocol import ALLOWED, SETTABLE, Call, Causality, Mode

FMU = Path(protocol.__file__).parent
BASE = ("slave.py", "variables.py", "state.py")  # the base's parts: SafeSlave and its Variables and StateStore
DIALECTS = {2: ("fmi2.py", fmi2.Fmi2Dialect, fmi2.Fmi2Slave), 3: ("fmi3.py", fmi3.Fmi3Dialect, fmi3.Fmi3Slave)}


def _tree(module: str) -> ast.Module:
    return ast.parse((FMU / module).read_text())


def _self_attributes(module: str, ctx: type) -> set[str]:
    """The attributes of self that `module` reads (ctx ast.Load) or assigns (ast.Store), but dunders."""
    return {
        node.attr
        for node in ast.walk(_tree(module))
        if isinstance(node, ast.Attribute)
        and isinstance(node.value, ast.Name)
        and node.value.id == "self"
        and isinstance(node.ctx, ctx)
        and not node.attr.startswith("__")
    }


def _class_body(module: str) -> list[ast.stmt]:
    return [stmt for node in _tree(module).body if isinstance(node, ast.ClassDef) for stmt in node.body]


def used(module: str) -> set[str]:
    return _self_attributes(module, ast.Load)


def defined(*modules: str) -> set[str]:
    """What the classes of `modules` define: methods, class attributes with a value, attributes of self assigned."""
    names = set()
    for module in modules:
        names |= _self_attributes(module, ast.Store)
        for stmt in _class_body(module):
            if isinstance(stmt, ast.FunctionDef):
                names.add(stmt.name)
            elif isinstance(stmt, ast.Assign):
                names |= {n.id for t in stmt.targets for n in ast.walk(t) if isinstance(n, ast.Name)}
            elif isinstance(stmt, ast.AnnAssign) and stmt.value is not None:
                names.add(stmt.target.id)
    return names


def needs(module: str) -> set[str]:
    """What the classes of `module` declare they use of the others: class annotations without a value."""
    return {stmt.target.id for stmt in _class_body(module) if isinstance(stmt, ast.AnnAssign) and stmt.value is None}


def members(proto: type) -> set[str]:
    """The members a protocol lists: its annotated attributes and its methods."""
    methods = {n for n, v in vars(proto).items() if inspect.isfunction(v) and not n.startswith("__")}
    return set(proto.__annotations__) | methods


def _runtime_slave(fmi: int):
    """An instance of pythonfmu's (pythonfmu3's) slave class alone, with no part of ours."""
    _, _, runtime = DIALECTS[fmi]
    return type("Bare", (runtime,), {"do_step": lambda self, t, h: True})(instance_name="bare", resources=None)


def test_every_call_has_the_modes_it_is_allowed_in_and_every_causality_those_it_may_be_set_in():
    assert set(ALLOWED) == set(Call) and set(SETTABLE) == set(Causality)
    assert all(modes <= protocol.ANY for modes in (*ALLOWED.values(), *SETTABLE.values()))
    assert protocol.ANY == frozenset(Mode)


@pytest.mark.parametrize("fmi", [2, 3])
def test_each_dialect_has_every_member_the_base_needs(fmi):
    _, dialect, _ = DIALECTS[fmi]
    bare = type("Bare", (dialect,), {"do_step": lambda self, t, h: True})(instance_name="bare", resources=None)
    assert sorted(m for m in members(protocol.Dialect) if not hasattr(bare, m)) == []


def test_the_base_uses_of_a_dialect_only_what_the_dialect_protocol_lists():
    for module in BASE:
        assert sorted(used(module) - defined(*BASE) - members(protocol.Dialect)) == [], module


@pytest.mark.parametrize("module", ["variables.py", "state.py"])
def test_each_part_of_the_base_declares_exactly_what_it_uses_of_the_others(module):
    # what a part reads or assigns is its own or declared; what it declares, another part or the dialect has
    touched = used(module) | _self_attributes(module, ast.Store)
    assert sorted(touched - (defined(module) - needs(module))) == sorted(needs(module))
    others = defined(*(m for m in BASE if m != module))
    assert sorted(needs(module) - others - members(protocol.Dialect)) == []


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_dialect_uses_of_the_base_only_what_the_base_protocol_lists(fmi):
    module, _, _ = DIALECTS[fmi]
    runtime = set(dir(_runtime_slave(fmi)))  # pythonfmu's own
    assert sorted(used(module) - defined(module) - runtime - members(protocol.Base)) == []


def test_the_base_has_every_member_a_dialect_may_use():
    slave = fmu_class("BallPlatePlant", 2)(instance_name="contract", resources=None)
    assert sorted(m for m in members(protocol.Base) if not hasattr(slave, m)) == []
    assert sorted(members(protocol.Base) - defined(*BASE)) == []  # the base's own, none the dialect's
