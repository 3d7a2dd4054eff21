"""Both FMUs under bad input and random FMI call sequences: never a crash, never a faked number."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers.fmu import Slave, run_script
from helpers.inputs import nominal_inputs


@pytest.fixture(scope="module", params=[2, 3], ids=["FMI2", "FMI3"])
def fault_table(request, fmus, fmus3):
    f = fmus if request.param == 2 else fmus3
    proc = run_script("fault_cases.py", f["BallPlatePlant"], f["TimeStateController"], timeout=600)
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    return proc, rows, request.param


def test_the_host_survives_every_fault_case_and_frees_every_instance(fault_table):
    proc, rows, fmi = fault_table
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert proc.stdout.rstrip().endswith("alive")
    # every case ran to the end (FMI 3.0 has no sensor_seed = -1: the seed is a UInt64)
    assert len(rows) == (90 if fmi == 2 else 89) and all(r["freed"] for r in rows)


def test_every_fault_is_refused_with_a_discard_or_ignored_never_accepted(fault_table):
    _, rows, _ = fault_table
    bad = [(r["fmu"], r["case"], r["status"]) for r in rows if r["status"] not in ("discard", "ignored")]
    assert bad == []


def test_every_refusal_logs_a_message_that_names_the_variable(fault_table):
    _, rows, _ = fault_table
    for r in rows:
        assert r["messages"], r
        first_word = r["case"].split()[0]
        if first_word in (
            "q1_dot",
            "q2_dot",
            "q3_dot",
            "xb",
            "yb",
            "xe",
            "ye",
            "theta_e",
            "q1",
            "q2",
            "l",
            "d",
            "mu3_max",
            "eps_stop",
            "tau_max",
            "command_delay",
            "turn_margin",
            "board_half_width",
            "turn_rule",
            "family_size",
            "ball_edge",
            "max_restarts",
            "mismatch_tol",
            "max_joint_speed",
            "theta_e0",
            "rolling_ratio",
            "motor_lag",
            "ball_radius",
            "sensor_noise",
            "sensor_delay",
            "sensor_seed",
            "speed_limit_mode",
            "time_budget",
        ):
            assert any(first_word in m for m in r["messages"]), r


def test_outputs_stay_readable_and_finite_after_every_refusal(fault_table):
    _, rows, _ = fault_table
    assert [r["case"] for r in rows if r["readable"] is not True] == []


# -- fuzzing the FMI call sequence -------------------------------------------------------------
IMPERFECT = dict(rolling_ratio=0.48, motor_lag=0.01, sensor_noise=1e-4, sensor_delay=2, speed_limit_mode=1)
VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 1e-3, -1.0, 1e300]))
CALLS = st.lists(
    st.one_of(
        st.tuples(st.just("set"), st.integers(0, 50), VALUES),
        st.tuples(st.just("step"), st.sampled_from([1e-3, 0.0, -1e-3, math.nan, 0.5]), st.booleans()),
        st.tuples(st.just("get"), st.integers(0, 50), st.integers(0, 3)),  # one of the standard's types
        st.tuples(st.just("state"), st.booleans(), st.booleans()),
    ),
    max_size=25,
)
GET_TYPES = {2: ("Real", "Integer", "Boolean", "Real"), 3: ("Float64", "Int32", "Boolean", "UInt64")}


def _fuzz(path, calls, start=None):
    from fmpy.fmi1 import FMICallException

    s = Slave(path, logging=False, start=start)
    real = "Real" if s.version == 2 else "Float64"
    statuses = []
    saved = None
    try:
        for call in calls:
            try:
                if call[0] == "set":
                    getattr(s.fmu, f"set{real}")([call[1]], [call[2]])
                elif call[0] == "step":
                    s.fmu.doStep(currentCommunicationPoint=s.t if call[2] else s.t + 1.0, communicationStepSize=call[1])
                    s.t += call[1]
                elif call[0] == "get":
                    getattr(s.fmu, f"get{GET_TYPES[s.version][call[2]]}")([call[1]])
                elif call[1]:
                    saved = s.get_state() if saved is None else saved
                    if call[2]:
                        s.set_state(saved)
                statuses.append(0)
            except FMICallException as e:
                statuses.append(e.status)
    finally:
        if saved is not None:
            s.free_state(saved)
        s.close()
    return statuses


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", ["BallPlatePlant", "TimeStateController"])
def test_random_call_sequences_never_crash_and_return_only_ok_or_discard(fmus, fmus3, model, fmi):
    fmus = fmus if fmi == 2 else fmus3

    @settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
    @given(CALLS)
    def run(calls):
        assert set(_fuzz(fmus[model], calls)) <= {0, 2}  # OK or Discard, never Error/Fatal

    run()
    if model == "BallPlatePlant":  # the imperfect plant too: its sensor and motor state go through get/setFMUstate

        @settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
        @given(CALLS)
        def run_imperfect(calls):
            assert set(_fuzz(fmus[model], calls, IMPERFECT)) <= {0, 2}

        run_imperfect()
    # and a fresh instance afterwards still simulates exactly
    s = Slave(fmus[model])
    try:
        if model == "BallPlatePlant":
            s.set(q1_dot=0.5, q2_dot=-0.2, q3_dot=1.0)
        else:
            s.set(**nominal_inputs())
        for _ in range(20):
            s.step()
        out = s.get("xb" if model == "BallPlatePlant" else "q1_dot")
    finally:
        s.close()
    expected = _library_value(model)
    assert out == expected


def _library_value(model):
    from ballplate.model import plant, reference, timestate

    if model == "BallPlatePlant":
        p = plant.PlantParams()
        s = plant.initial_state(p, **reference.NOMINAL_START)
        for _ in range(20):
            s = plant.step(p, s, 0.5, -0.2, 1.0, 1e-3)
        return plant.outputs(p, s).xb
    c = timestate.TimeStateController()
    inputs = nominal_inputs()
    for _ in range(20):
        cmd = c.step(timestate.Measurement(**inputs), 1e-3)
    return cmd.q1_dot


# -- FMU states from anywhere: refused whole, never a Fatal -----------------------------------
def _crafted(s, **changes):
    """The serialised state of s now with some of its variables changed (or added)."""
    state = json.loads(bytes(s.serialize(saved := s.get_state())).decode())
    s.free_state(saved)
    state["variables"] = {**changes, **state["variables"], **changes}
    return s.deserialize(json.dumps(state).encode())


def test_a_state_that_gives_an_unsigned_seed_a_fraction_is_refused_and_the_seed_still_reads(pythonfmu_fmus3):
    # pythonfmu's state is JSON; the native kind's is binary (tests/native/test_native_fmu_state.py)
    messages = []
    s = Slave(pythonfmu_fmus3["BallPlatePlant"], logging=True, logger=messages.append)
    try:
        s.set_state(_crafted(s, sensor_seed=1.5))  # getUInt64 raised in Python on it: Fatal
        assert s.fmu.getUInt64([s.vr("sensor_seed")]) == [1]  # its start value
    finally:
        s.close()
    assert any("state gives sensor_seed = 1.5, which is no int" in m for status, m in messages if status == 3)


def test_a_state_with_an_unknown_variable_is_refused_whole(pythonfmu_fmus):
    # pythonfmu's state is JSON; the native kind's is binary (tests/native/test_native_fmu_state.py)
    messages = []
    s = Slave(pythonfmu_fmus["BallPlatePlant"], logging=True, logger=messages.append)
    try:
        s.set_state(_crafted(s, xb=0.5, no_such_variable=1.0))  # xb, before it, was taken
        assert s.get("xb") == 0.03
    finally:
        s.close()
    assert any("unknown variable 'no_such_variable'" in m for status, m in messages if status == 3)


def test_a_state_that_cannot_be_serialised_gives_the_bytes_of_one_that_says_why():
    from ballplate.fmu.state import StateStore

    data = StateStore._fmu_state_to_bytes({"variables": {"xb": object()}})  # json.dumps raised: Fatal
    assert StateStore._fmu_state_from_bytes(data)["invalid"].startswith("cannot serialize the FMU state: ")


# -- every callback of the wrappers, in this process: none raises (pythonfmu would return Fatal) ----
# the methods pythonfmu 0.7.0's and pythonfmu3 0.3.4's wrappers call (PySlaveInstance.cpp), and the C
# type of each accessor's values
ACCESSORS = {
    2: {"real": float, "integer": int, "boolean": bool, "string": str},
    3: {"float64": float, "int32": int, "int64": int, "uint64": int, "boolean": bool, "string": str},
}
ODD_VALUES = {
    float: [0.0, -0.0, math.nan, math.inf, -math.inf, 1e300],
    int: [0, -1, 2**31 - 1, -(2**31)],
    bool: [False, True],
    str: ["", "x"],
}
ODD_STATES = [
    None,
    [],
    {},
    {"invalid": 1},
    {"variables": []},
    {"variables": {}, "mode": "x"},
    {"variables": {"l": "x"}},
]
ODD_BYTES = [b"", b"\xff", b"[]", b"{}", b"null", b'{"variables": 1}']


def _in_every_mode(fmi, model):
    """The FMU class's Python object in each mode, as a master brings it there."""
    from ballplate.fmu.build import fmu_class

    for steps in range(4):
        s = fmu_class(model, fmi)(instance_name="callbacks", resources=None)
        calls = [s.enter_initialization_mode, s.exit_initialization_mode, lambda: s.do_step(0.0, 1e-3), s.terminate]
        if fmi == 2:
            s.setup_experiment(0.0, None, None)
        for call in calls[: steps + (steps == 3)]:
            call()
        yield s


def _value_count(s, vrs):
    return sum(len(s._registered[vr].attributes) if vr in s._registered else 1 for vr in vrs)


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", ["BallPlatePlant", "TimeStateController"])
def test_no_accessor_raises_and_each_returns_a_value_of_its_type_for_every_value_asked(fmi, model):
    for s in _in_every_mode(fmi, model):
        every = [*s._registered, 10**6]  # and a value reference that is no variable
        for name, ctype in ACCESSORS[fmi].items():
            get, put = getattr(s, f"get_{name}"), getattr(s, f"set_{name}")
            for vrs in [[], every, *([vr] for vr in every)]:
                values = get(vrs)
                assert len(values) == _value_count(s, vrs), (name, vrs)
                if name == "uint64":
                    values = [v.value for v in values]  # ctypes.c_uint64, as pythonfmu3 reads them
                assert all(isinstance(v, ctype) or (ctype is float and type(v) is int) for v in values), (name, vrs)
                for value in ODD_VALUES[ctype]:
                    put(vrs, [value] * _value_count(s, vrs))
        s.log_queue.clear()


@pytest.mark.parametrize("fmi", [2, 3])
def test_no_lifecycle_or_state_callback_raises_on_odd_calls(fmi):
    for s in _in_every_mode(fmi, "BallPlatePlant"):
        for t, h in [(math.nan, 1e-3), (0.0, math.nan), (math.inf, 1.0), (0.0, -1.0), (1e300, 1e300)]:
            assert s.do_step(t, h) in (True, False)
        if fmi == 2:
            s.setup_experiment(math.nan, math.inf, -1.0)
        for state in [*ODD_STATES, *map(type(s)._fmu_state_from_bytes, ODD_BYTES), s._get_fmu_state()]:
            data = type(s)._fmu_state_to_bytes(state)
            assert isinstance(data, bytes) and isinstance(type(s)._fmu_state_from_bytes(data), dict)
            s._set_fmu_state(state)
        for call in (s.enter_initialization_mode, s.exit_initialization_mode, s.terminate):
            call()


@pytest.mark.parametrize("get, fallback", [("getInt32", 0), ("getBoolean", False), ("getUInt64", 0), ("getString", "")])
def test_a_get_of_the_wrong_type_on_an_fmi3_array_gives_a_fallback_for_each_member(fmus3, get, fallback):
    # pythonfmu3's wrapper reads as many values as the host asks (4 for ball_q): one fallback was read
    # past, a crash of the host for Boolean, UInt64 and String; in a fresh process, so that one would show
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parents[1])!r})\n"
        "from helpers.fmu import Slave\n"
        f"s = Slave({fmus3['BallPlatePlant']!r})\n"
        f"values = list(s.fmu.{get}([s.vr('ball_q')], 4))\n"
        "s.close()\n"
        "print([v.decode() if isinstance(v, bytes) else v for v in values])\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.splitlines()[-1] == repr([fallback] * 4)
