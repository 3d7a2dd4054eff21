"""cmodel/contract.c against model/contract.py: ControllerParams' rules across fields (each at and
beside its bound, with the Python's messages, goal_reachable's KinematicsError inside its own),
q_goal, restart_threshold and budget, Measurement.of and the fields' names and units, the defaults of
Command and ControllerState (one row of doubles per struct, tests/cmodel/controller_rows.h, which the
harnesses of loops and timestate share: the layout is checked both ways here), Budget's exhausted and
restarts. The binding is tests/helpers/controller_cases.py."""

import ctypes
import math
import random

import pytest

from ballplate.fmu import toolchain
from ballplate.model import contract, plant
from ballplate.model.contract import MEASUREMENT_DOC, Budget, Command, ControllerState, Measurement
from helpers import controller_cases as cases
from helpers.cmodel import ERR_VALUE, STRIDE, Results, doubles, flat, same

SEED = 20261226


@pytest.fixture(scope="module")
def lib(tmp_path_factory, c_toolchain):
    out = tmp_path_factory.mktemp("contract") / "contract_test.so"
    return ctypes.CDLL(str(cases.compile_library(out, toolchain, "contract_harness.c", (*cases.SOURCES, "contract.c"))))


def rule(lib, which: int, params) -> Results:
    n = len(params)
    out = (ctypes.c_double * (4 * n))(*([math.nan] * (4 * n)))
    kinds, msg = (ctypes.c_int * n)(), ctypes.create_string_buffer(n * STRIDE)
    lib.h_rules.argtypes = [
        ctypes.c_int,
        ctypes.c_size_t,
        ctypes.c_void_p,
        ctypes.c_void_p,
        ctypes.c_void_p,
        ctypes.c_char_p,
        ctypes.c_size_t,
    ]
    lib.h_rules(which, n, doubles(flat(cases.params_row(p) for p in params)), out, kinds, msg, STRIDE)
    raw = msg.raw
    return Results(
        list(out), 4, list(kinds), [raw[k * STRIDE : (k + 1) * STRIDE].split(b"\0", 1)[0].decode() for k in range(n)]
    )


def expected_rule(f, p):
    message = f(p)
    return (None, 0, "") if message is None else (None, ERR_VALUE, message)


def test_restart_not_below_stop(lib):
    r = random.Random(f"{SEED}-restart")
    pairs = [(r.uniform(0.0, 2e-6), 1e-6) for _ in range(100)]
    pairs += [
        (0.0, 1e-6),
        (-0.0, 1e-6),
        (1e-6, 1e-6),
        (math.nextafter(1e-6, 0.0), 1e-6),
        (5e-324, 1e-300),
        (math.inf, 1.0),
        (math.nan, 1.0),
        (0.5, math.nan),
    ]
    params = [cases.unchecked_params(eps_restart=a, eps_stop=b) for a, b in pairs]
    got = rule(lib, 0, params)
    assert got.differences([expected_rule(contract.restart_not_below_stop, p) for p in params]) == []
    assert {k for k in got.kinds} == {0, ERR_VALUE}
    # restart_threshold and budget, on the same rows and on time budgets
    assert same([got.value(i)[0] for i in range(len(params))], [p.restart_threshold for p in params])
    budgets = [cases.unchecked_params(time_budget=t) for t in (0.0, -0.0, 5.0, math.inf, 1e-300)]
    assert same([rule(lib, 0, budgets).value(i)[1] for i in range(len(budgets))], [p.budget for p in budgets])


def test_goal_is_rotation(lib):
    r = random.Random(f"{SEED}-goal")
    goals = [tuple(r.gauss(0.0, 1.0) * 10.0 ** r.uniform(-8, 0) for _ in range(4)) for _ in range(300)]
    goals += [
        (0.0, 0.0, 0.0, 0.0),
        (-0.0, 0.0, -0.0, 0.0),
        (1e-6, 0.0, 0.0, 0.0),
        (math.nextafter(1e-6, 1.0), 0.0, 0.0, 0.0),
    ]
    goals += [
        (5e-7, 5e-7, 5e-7, 5e-7),
        (5e-7, 5e-7, 5e-7, math.nextafter(5e-7, 1.0)),
        (1e-300, 1e-310, 5e-324, 0.0),
        (math.nan, 0.0, 0.0, 0.0),
    ]
    params = [cases.unchecked_params(q_goal_w=w, q_goal_x=x, q_goal_y=y, q_goal_z=z) for w, x, y, z in goals]
    got = rule(lib, 1, params)
    assert got.differences([expected_rule(contract.goal_is_rotation, p) for p in params]) == []
    assert {k for k in got.kinds} == {0, ERR_VALUE}
    # q_goal where the rule holds (components beyond 1.3e154 overflow the Python's sum of squares: zeros)
    kept = [p for p in params if contract.goal_is_rotation(p) is None]
    kept += [cases.unchecked_params(q_goal_w=1e200), cases.unchecked_params(q_goal_w=2.0, q_goal_z=-2.0)]
    got = rule(lib, 3, kept)
    assert got.differences([(p.q_goal, 0, "") for p in kept]) == []


def test_goal_reachable(lib):
    r = random.Random(f"{SEED}-reach")
    g = contract.Geometry()
    goals = [(r.uniform(-0.5, 0.55), r.uniform(-0.5, 0.5)) for _ in range(300)]
    goals += [
        (0.0, 0.0),
        (g.d, 0.0),
        (0.0, 2.0 * g.l),
        (g.d, 2.0 * g.l),
        (0.0, math.nextafter(2.0 * g.l, 0.0)),
        (1e300, 0.0),
        (math.inf, 0.0),
        (0.0, math.nan),
    ]
    params = [cases.unchecked_params(x_g=x, y_g=y) for x, y in goals]
    got = rule(lib, 2, params)
    assert got.differences([expected_rule(contract.goal_reachable, p) for p in params]) == []
    assert {k for k in got.kinds} == {0, ERR_VALUE}


def test_the_defaults_and_the_state_layout(lib):
    state, command = (ctypes.c_double * cases.STATE_ROW)(), (ctypes.c_double * cases.COMMAND_ROW)()
    lib.h_defaults(state, command)
    assert same(list(state), cases.state_row(ControllerState()))
    assert same(list(command), cases.command_row(Command()))
    assert cases.state_of(list(state)) == ControllerState()
    assert [type(v) for v in cases.command_of(list(command))] == [type(v) for v in Command()]
    # a state with every field set (each a different value) goes through the C struct unchanged
    ints, bools = (0, 1, 11, 18, 19, 21, 48, 54), (2, 3, 4, 12, 17, 23, 24, 39, 49, 55, 60)
    row = [float(k + 1) if k in ints else float(k % 2) if k in bools else k + 0.25 for k in range(cases.STATE_ROW)]
    for flag in (12, 24, 39, 55):  # the has_ flags: a value present
        row[flag] = 1.0
    back = (ctypes.c_double * cases.STATE_ROW)()
    lib.h_state_round_trip(doubles(row), back)
    assert same(list(back), row)
    st = cases.state_of(row)
    assert cases.state_row(st) == row and st.loop.loop is not None and st.watch.q_first is not None


def test_measurement_of_and_its_fields(lib):
    buf = ctypes.create_string_buffer(512)
    lib.h_measurement_doc(buf, 512)
    words = buf.value.decode().split()
    assert list(zip(words[::2], words[1::2])) == [(name, doc[0]) for name, doc in MEASUREMENT_DOC.items()]
    assert tuple(words[::2]) == Measurement._fields
    r = random.Random(f"{SEED}-measurement")
    for ball in (None, (0.01, -0.02), (0.01, -0.02, 0.5, 0.5, 0.5, -0.5), (0.01, -0.02, 0.5, 0.5, 0.5)):
        values = [r.uniform(-1.0, 1.0) for _ in plant.PlantOutputs._fields]
        y = plant.PlantOutputs(*values)
        out = (ctypes.c_double * 11)()
        b = list(ball or [0.0])
        lib.h_measurement_of.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
        lib.h_measurement_of(doubles(values), doubles(b), 0 if ball is None else len(ball), out)
        assert same(list(out), cases.measurement_row(Measurement.of(y, ball)))


def test_budget(lib):
    rows, params = [], []
    for max_restarts in (-1, 0, 1, 5):
        for excursions in (0, 1, 2, 6, 7):
            rows.append([excursions, 1.5, 0.0])
            params.append(cases.unchecked_params(max_restarts=max_restarts))
    out = (ctypes.c_double * (2 * len(rows)))()
    lib.h_budget.argtypes = [ctypes.c_size_t, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    lib.h_budget(len(rows), doubles(flat(cases.params_row(p) for p in params)), doubles(flat(rows)), out)
    for k, (row, p) in enumerate(zip(rows, params)):
        b = Budget(int(row[0]), row[1], False)
        assert (bool(out[2 * k]), int(out[2 * k + 1])) == (b.exhausted(p), b.restarts)
