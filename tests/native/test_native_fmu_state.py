"""The native plant's FMU states: taken mid-run and set again, or serialized and read back (into the
same instance after a reset, or a fresh one), the run goes on with the bits it had; a run of our
master stopped at a checkpoint and resumed writes the uninterrupted run's CSV; state scripts answer
and log as on the pythonfmu plant; bytes that are no state of it are refused, the instance untouched."""

from __future__ import annotations

import math
import struct

import pytest

from ballplate.cosim.master import simulate
from helpers import fmi_calls as fc
from helpers.fmu import Slave, replay_from_state
from helpers.systems import paper_system

IMPERFECT = dict(sensor_noise=1e-4, sensor_seed=11, sensor_delay=3, orientation_noise=0.5, motor_lag=0.02)
SPEEDS = dict(q1_dot=0.2, q2_dot=0.2, q3_dot=3.0)
TRACKED = (
    "q1", "q2", "q3", "xe", "ye", "theta_e", "xb", "yb", "ball_qw", "ball_qx", "ball_angle", "on_board",
    "q1_dot_motor", "q3_dot_motor", "xb_sensed", "yb_sensed", "ball_qw_sensed", "ball_qz_sensed",
)  # fmt: skip


def fifty_steps(slave: Slave) -> list:
    out = []
    for _ in range(50):
        slave.step()
        out.append(slave.get(*TRACKED))
    return out


# -- through the FMI calls ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def replays(plants) -> dict[str, tuple]:
    """kind -> replay_from_state's three continuations of 50 steps from a state taken after 150 steps
    (imperfections on, speeds held): on, after setFMUstate, on a fresh instance from the bytes."""
    out = {}
    for kind, fmu in plants.items():
        slave = Slave(fmu, start=IMPERFECT)
        try:
            slave.set(**SPEEDS)
            for _ in range(150):
                slave.step()
            out[kind] = replay_from_state(slave, fmu, fifty_steps)
        finally:
            slave.close()
    return out


def test_a_state_set_again_continues_with_the_same_bits(replays):
    first, again, _ = replays["native"]
    assert first[-1] != first[0]  # the plant moves over the 50 steps
    assert again == first


def test_a_state_serialized_and_read_into_a_fresh_instance_continues_with_the_same_bits(replays):
    first, _, restored = replays["native"]
    assert restored == first


def test_the_continuation_is_the_pythonfmu_plants(replays):
    assert replays["native"][0] == replays["pythonfmu"][0]


# -- scripts on either kind -----------------------------------------------------------------------

START = [
    *fc.init(),
    *(("set", n, v) for n, v in IMPERFECT.items()),
    ("exit",),
    *(("set", n, v) for n, v in SPEEDS.items()),
]
READ = [("get", n) for n in TRACKED]
EDGE_RUN = [
    *fc.init(),
    ("set", "xb0", 0.14),
    ("exit",),
    ("set", "q1_dot", 1.0),
    ("set", "q2_dot", 1.0),
    ("steps", 2000),
]
STATE_SCRIPTS = {
    "set again mid-run": [*START, ("steps", 100), ("save",), ("steps", 50), *READ, ("restore",), ("steps", 50), *READ],
    "serialized, read back after a reset": [
        *START, ("steps", 100), ("save",), ("serialize",), ("steps", 50), *READ, ("raw", "reset"), ("deserialize",),
        ("steps", 50), *READ,
    ],
    "taken over an older one": [
        *START, ("steps", 10), ("save",), ("steps", 10), ("save",), ("steps", 10), ("restore",), ("steps", 1), *READ,
    ],
    "set again after a refused input: the inputs restored": [
        *START, ("steps", 10), ("save",), ("set", "q1_dot", math.nan), ("step",), ("restore",), ("steps", 5), *READ,
    ],
    "of the ball off the board: still refused": [
        *EDGE_RUN, ("save",), ("serialize",), ("raw", "reset"), ("deserialize",), ("step",), ("get", "on_board"),
    ],
    "of invalid parameters: still refused": [
        *fc.with_parameters(d=1.0), ("save",), ("serialize",), ("raw", "reset"), *fc.init(), ("exit",), ("steps", 3),
        ("deserialize",), ("step",),
    ],
    "before initialisation: back to it": [
        ("save",), ("serialize",), *fc.init(), ("exit",), ("steps", 3), ("deserialize",), ("step",), ("get", "xb"),
    ],
    "in initialisation: its start values back": [
        *fc.init(), ("set", "xb0", 0.05), ("save",), ("serialize",), ("exit",), ("steps", 3), ("deserialize",),
        ("get", "xb0"), ("exit",), ("step",), ("get", "xb"),
    ],
}  # fmt: skip


@pytest.mark.parametrize("name", list(STATE_SCRIPTS))
def test_a_state_script_answers_and_logs_as_on_the_pythonfmu_plant(plants, name):
    python, native = (fc.run(plants[kind], STATE_SCRIPTS[name]) for kind in ("pythonfmu", "native"))
    assert [op for op, _, _ in native] == [op for op, _, _ in python]
    for (op, want, want_logged), (_, got, got_logged) in zip(python, native):
        assert (got, got_logged) == (want, want_logged), op


def test_a_state_set_again_gives_the_values_it_had(plants):
    record = fc.run(plants["native"], STATE_SCRIPTS["set again mid-run"])
    answers = [answer for op, answer, _ in record if op[0] == "get"]
    assert answers[: len(READ)] == answers[len(READ) :]
    assert fc.messages(record) == []


# -- bytes that are no state of the native plant ---------------------------------------------------

NOT_A_STATE = {  # how the kept bytes are spoiled -> what the native plant says of them
    "a byte of the header changed": (("corrupt", 0), "not the bytes of a native FMU's state of this size"),
    "the last byte cut off": (("truncate", 1), "not the bytes of a native FMU's state of this size"),
}


@pytest.mark.parametrize("name", list(NOT_A_STATE))
def test_bytes_that_are_no_state_are_refused_and_the_run_goes_on_untouched(plants, name):
    spoil, says = NOT_A_STATE[name]
    before = [*START, ("steps", 20), ("save",), ("serialize",), spoil, ("steps", 20)]
    after = [("steps", 30), *READ]
    spoiled = fc.run(plants["native"], [*before, ("deserialize",), *after])
    untouched = fc.run(plants["native"], [*before, *after])
    deserialize = spoiled[len(before)]
    assert deserialize[1] == ("ok",)  # setFMUstate returns OK, and logs the refusal at error level
    assert [status for status, _ in deserialize[2]] == [3] and says in deserialize[2][0][1], deserialize
    assert spoiled[len(before) + 1 :] == untouched[len(before) :]


def test_a_pythonfmu_plants_state_is_no_native_state(plants):
    python = Slave(plants["pythonfmu"])
    messages: list = []
    native = Slave(plants["native"], logging=True, logger=messages.append)
    try:
        python.set(q1_dot=1.0)
        for _ in range(5):
            python.step()  # the pythonfmu plant's board moved, the native one's at rest
        native.step()
        where = native.get(*TRACKED)
        saved = python.get_state()
        state = native.deserialize(python.serialize(saved))
        native.set_state(state)
        python.free_state(saved)
        native.free_state(state)
        assert [status for status, _ in messages] == [3], messages
        assert "not a state of this FMU ('cannot deserialize the FMU state: too few bytes')" in messages[0][1]
        assert native.get(*TRACKED) == where != python.get(*TRACKED)
        native.step()  # from where it was: t = 1 ms
    finally:
        python.close()
        native.close()


# -- through our master ---------------------------------------------------------------------------


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_run_stopped_at_a_checkpoint_and_resumed_writes_the_uninterrupted_runs_csv(
    fmus, native_fmus, tmp_path, algorithm
):
    on_native = {**fmus, "BallPlatePlant": native_fmus["BallPlatePlant"]}
    sc = paper_system(on_native, plant=dict(IMPERFECT, sensor_noise=2e-5), controller=dict(motor_lag=0.02))
    kw = dict(step=1e-3, order=sc.order, algorithm=algorithm, keep=False)
    simulate(sc.components, sc.connections, stop_time=4.0, csv=tmp_path / "full.csv", **kw)
    simulate(
        sc.components, sc.connections, stop_time=1.789, csv=tmp_path / "p1.csv", checkpoint=tmp_path / "k.json", **kw
    )
    simulate(sc.components, sc.connections, stop_time=4.0, csv=tmp_path / "p2.csv", resume=tmp_path / "k.json", **kw)
    p1, p2 = (tmp_path / "p1.csv").read_bytes(), (tmp_path / "p2.csv").read_bytes()
    assert p1.count(b"\n") == 1791 and p2.count(b"\n") == 2212  # the header and the rows of each part
    assert p1 + p2[p2.index(b"\n") + 1 :] == (tmp_path / "full.csv").read_bytes()


def _delay_offset(fmu: str) -> tuple[bytes, int]:
    """The bytes of a native state (sensor_delay 3, after 10 steps) and where in them the model keeps
    its sensor's latency: the last place the int64 3 lies where a state of latency 5 has 5 (the first is
    the parameter's slot, before the model's bytes)."""
    found = []
    for delay in (3, 5):
        slave = Slave(fmu, start=dict(sensor_delay=delay, sensor_noise=1e-4))
        for _ in range(10):
            slave.step()
        state = slave.get_state()
        found.append(bytes(slave.serialize(state)))
        slave.free_state(state)
        slave.close()
    a, b = found
    at = [i for i in range(len(a) - 7) if a[i : i + 8] == struct.pack("<q", 3) and b[i : i + 8] == struct.pack("<q", 5)]
    assert len(at) == 2, at
    return a, at[-1]


@pytest.mark.parametrize(
    "delay, says",
    [
        (2000, "the state's sensor_delay = 2000 is outside [0, 1000]"),
        (-1, "the state's sensor_delay = -1 is outside [0, 1000]"),
        (0, "readings) is not one of latency 0"),  # the pipe holds the 4 readings of latency 3
    ],
)
def test_a_state_whose_sensor_pipe_would_index_out_of_bounds_is_refused(plants, delay, says):
    data, at = _delay_offset(plants["native"])
    messages: list = []
    slave = Slave(plants["native"], start=dict(sensor_delay=3, sensor_noise=1e-4), logging=True, logger=messages.append)
    try:
        slave.step()
        where = slave.get(*TRACKED)
        state = slave.deserialize(data[:at] + struct.pack("<q", delay) + data[at + 8 :])
        slave.set_state(state)
        slave.free_state(state)
        assert [status for status, _ in messages] == [3] and says in messages[0][1], messages
        assert slave.get(*TRACKED) == where
        slave.step()
    finally:
        slave.close()


def test_the_same_bytes_with_the_latency_rewritten_as_it_was_are_taken(plants):
    # the control of the test above: only the latency written there makes the refusal
    data, at = _delay_offset(plants["native"])
    messages: list = []
    slave = Slave(plants["native"], start=dict(sensor_delay=3, sensor_noise=1e-4), logging=True, logger=messages.append)
    try:
        state = slave.deserialize(data[:at] + struct.pack("<q", 3) + data[at + 8 :])
        slave.set_state(state)
        slave.free_state(state)
        slave.t = 10e-3  # within the FMU's 1e-9 of where the state's tenth step ended; not where this one is
        slave.step()
        assert messages == []
    finally:
        slave.close()
