"""The native controller's FMU states: taken mid-run and set again, or serialized and read into a fresh
instance, the run goes on with the bits it had and as the pythonfmu controller's does; state scripts
answer and log as on the pythonfmu controller; a state holds the controller's state, not its
attitude-plan storage (scratch); bytes whose excursion names a design the controller does not have
(which would index out of bounds) are refused, the instance untouched."""

from __future__ import annotations

import math
import struct

import pytest

from ballplate.model import pantograph
from helpers import fmi_calls as fc
from helpers.fmu import Slave, replay_from_state

TRACKED = ("q1_dot", "q2_dot", "q3_dot", "mu1", "mu3", "phase", "switches", "design", "delay", "chi_norm", "holding")
STARTS = dict(motor_lag=0.02, orientation_mode=2)  # the motors' lag and the orientation watch in the state too


def plant_like(k: int) -> dict[str, float]:
    """Inputs of a plant whose motors turn at constant speeds, sample k (1 ms): a pose of the pantograph
    at every sample (as the controller checks), the board and the ball moving."""
    q1, q2 = 2.0 + 1e-4 * k, 1.0 - 2e-4 * k
    pose = pantograph.forward(pantograph.Geometry(), q1, q2)
    return dict(xb=0.01 - 1e-6 * k, yb=-0.005, xe=pose.xe, ye=pose.ye, theta_e=pose.phi1 + 2e-3 * k, q1=q1, q2=q2)


def driven(slave: Slave, first: int, n: int) -> list:
    out = []
    for k in range(first, first + n):
        slave.set(**plant_like(k))
        slave.step()
        out.append(slave.get(*TRACKED))
    return out


@pytest.fixture(scope="module")
def controllers(fmus, native_fmus) -> dict[str, str]:
    return {"pythonfmu": fmus["TimeStateController"], "native": native_fmus["TimeStateController"]}


@pytest.fixture(scope="module")
def replays(controllers) -> dict[str, tuple]:
    """kind -> replay_from_state's three continuations of 60 driven steps from a state taken after 40."""
    out = {}
    for kind, fmu in controllers.items():
        slave = Slave(fmu, start=STARTS)
        try:
            driven(slave, 0, 40)
            k = 40
            out[kind] = replay_from_state(slave, fmu, lambda s: driven(s, k, 60))
        finally:
            slave.close()
    return out


def test_a_state_set_again_continues_with_the_same_bits(replays):
    first, again, _ = replays["native"]
    assert first[-1] != first[0]  # the commands change over the 60 steps
    assert again == first


def test_a_state_serialized_and_read_into_a_fresh_instance_continues_with_the_same_bits(replays):
    first, _, restored = replays["native"]
    assert restored == first


def test_the_continuation_is_the_pythonfmu_controllers(replays):
    assert replays["native"][0] == replays["pythonfmu"][0]


START = [*fc.init(), *(("set", n, v) for n, v in STARTS.items()), ("exit",)]
READ = [("get", n) for n in TRACKED]
STATE_SCRIPTS = {
    "set again mid-run": [*START, ("steps", 30), ("save",), ("steps", 20), *READ, ("restore",), ("steps", 20), *READ],
    "serialized, read back after a reset": [
        *START, ("steps", 30), ("save",), ("serialize",), ("steps", 20), *READ, ("raw", "reset"), ("deserialize",),
        ("steps", 20), *READ,
    ],
    "taken over an older one": [
        *START, ("steps", 10), ("save",), ("steps", 10), ("save",), ("steps", 10), ("restore",), ("steps", 1), *READ,
    ],
    "set again after a refused input: the inputs restored": [
        *START, ("steps", 10), ("save",), ("set", "theta_e", math.nan), ("step",), ("restore",), ("steps", 5), *READ,
    ],
    "of invalid parameters: still refused": [
        *fc.with_parameters(eps_stop=0.0), ("save",), ("serialize",), ("raw", "reset"), *fc.init(), ("exit",),
        ("steps", 3), ("deserialize",), ("step",),
    ],
    "before initialisation: back to it": [
        ("save",), ("serialize",), *fc.init(), ("exit",), ("steps", 3), ("deserialize",), ("step",), ("get", "mu3"),
    ],
    "in initialisation: its start values back": [
        *fc.init(), ("set", "x_g", 0.01), ("save",), ("serialize",), ("exit",), ("steps", 3), ("deserialize",),
        ("get", "x_g"), ("exit",), ("step",), ("get", "chi_norm"),
    ],
}  # fmt: skip


@pytest.mark.parametrize("name", list(STATE_SCRIPTS))
def test_a_state_script_answers_and_logs_as_on_the_pythonfmu_controller(controllers, name):
    python, native = (fc.run(controllers[kind], STATE_SCRIPTS[name]) for kind in ("pythonfmu", "native"))
    assert [op for op, _, _ in native] == [op for op, _, _ in python]
    for (op, want, want_logged), (_, got, got_logged) in zip(python, native):
        assert (got, got_logged) == (want, want_logged), op


def test_a_state_leaves_out_the_attitude_plan_storage(controllers):
    # the controller is ~800 KiB, nearly all of it the storage of attitude.plan's candidates, which no
    # step reads before writing it: a state is a few tens of KiB
    slave = Slave(controllers["native"], start=STARTS)
    try:
        driven(slave, 0, 5)
        state = slave.get_state()
        size = len(bytes(slave.serialize(state)))
        slave.free_state(state)
    finally:
        slave.close()
    assert 10_000 < size < 64 * 1024, size


# -- bytes that are no state of the native controller -------------------------------------------------


def _design_offset(fmu: str) -> tuple[bytes, int]:
    """The bytes of a native state (the scheduler's 9 designs, after 5 steps) and where in them the
    controller keeps its excursion's design: the last place the int64 of the design chosen of 9 lies
    where a state of 6 designs has the one chosen of 6 (the first is the output's slot)."""
    found, designs = [], []
    for family in (9, 6):
        slave = Slave(fmu, start=dict(family_size=family))
        driven(slave, 0, 5)
        designs.append(slave.get("design"))
        state = slave.get_state()
        found.append(bytes(slave.serialize(state)))
        slave.free_state(state)
        slave.close()
    (a, b), (x, y) = found, designs
    assert x != y and x >= 0 and y >= 0, designs
    at = [i for i in range(len(a) - 7) if a[i : i + 8] == struct.pack("<q", x) and b[i : i + 8] == struct.pack("<q", y)]
    assert len(at) == 2, at
    return a, at[-1]


def _set_bytes(fmu: str, data: bytes) -> tuple[list, list, list]:
    """A fresh instance (9 designs, 8 steps: its outputs not the state's) given the bytes as a state:
    what it logged, its outputs before and after."""
    messages: list = []
    slave = Slave(fmu, start=dict(family_size=9), logging=True, logger=messages.append)
    try:
        driven(slave, 0, 8)
        before = slave.get(*TRACKED)
        del messages[:]
        state = slave.deserialize(data)
        slave.set_state(state)
        slave.free_state(state)
        return messages, before, slave.get(*TRACKED)
    finally:
        slave.close()


@pytest.mark.parametrize(
    "design, says",
    [
        (9, "the state's excursion (design 9, direction "),
        (-2, "the state's excursion (design -2, direction "),
        (2**40, "the state's excursion (design 1099511627776, direction "),
    ],
)
def test_a_state_whose_excursion_would_index_out_of_bounds_is_refused(controllers, design, says):
    data, at = _design_offset(controllers["native"])
    messages, before, after = _set_bytes(controllers["native"], data[:at] + struct.pack("<q", design) + data[at + 8 :])
    assert [status for status, _ in messages] == [3] and says in messages[0][1], messages
    assert "is not one of 9 designs" in messages[0][1]
    assert after == before  # untouched


def test_the_same_bytes_with_another_design_of_the_family_are_taken(controllers):
    # the control of the test above: only a design the controller does not have makes the refusal
    data, at = _design_offset(controllers["native"])
    messages, before, after = _set_bytes(controllers["native"], data[:at] + struct.pack("<q", 3) + data[at + 8 :])
    assert messages == []
    assert after != before  # taken: the outputs are the state's (after 5 steps, not 8)
