"""cmodel/loops.c against model/loops.py, bit for bit: measured and is_rotation (at and beside 0.5 and
1.5), errors and error (each orientation_mode; a zero quaternion), watch and check_live over runs of
readings (the ball rolling with inputs that never change, and inputs that do; the refusal's
message), averaged over orientation_samples readings (signs aligned, a reading that is no rotation
refused with the state untouched), start (tilt and attitude, nothing to fly, past max_restarts) and
fly over whole loops flown on the Python plant (the state after every step, the joint speeds, the
refusals of a singular pose and an unreachable target). The structs are rows of doubles
(tests/helpers/controller_cases.py)."""

import copy
import ctypes
import math
import random

import pytest

from ballplate.fmu import toolchain
from ballplate.model import loops, plant
from ballplate.model.contract import ControllerState, Measurement, OrientationMode
from ballplate.model.pantograph import forward
from helpers import controller_cases as cases
from helpers.cmodel import (
    ERR_ARITHMETIC,
    ERR_KINEMATICS,
    ERR_NONE,
    ERR_SINGULARITY,
    ERR_VALUE,
    STRIDE,
    Results,
    doubles,
    flat,
    outcome,
    same,
)

SEED = 20261227
H = 0.01
P, D, I, S, N = ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(ctypes.c_int), ctypes.c_char_p, ctypes.c_size_t


@pytest.fixture(scope="module")
def lib(tmp_path_factory, c_toolchain):
    out = tmp_path_factory.mktemp("loops") / "loops_test.so"
    lib = ctypes.CDLL(
        str(cases.compile_library(out, toolchain, "loops_harness.c", (*cases.SOURCES, "contract.c", "loops.c")))
    )
    lib.h_measured.argtypes = [N, P, P]
    lib.h_errors.argtypes = [N, P, P, P, I, S, N]
    lib.h_error.argtypes = [N, P, P, P, I, S, N]
    lib.h_watch.argtypes = [P, P, N, P, P, I, S, N]
    lib.h_averaged.argtypes = [P, P, N, P, P, P, I, S, N]
    lib.h_start.argtypes = [P, P, P, P, D, P, I, S, N]
    lib.h_fly.argtypes = [P, P, P, D, P, P, I, S, N]
    return lib


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


def buffers(n: int, width: int):
    out = (ctypes.c_double * max(1, n * width))(*([math.nan] * (n * width)))
    return out, (ctypes.c_int * max(1, n))(), ctypes.create_string_buffer(max(1, n) * STRIDE)


def messages(msg, n: int) -> list[str]:
    raw = msg.raw
    return [raw[k * STRIDE : (k + 1) * STRIDE].split(b"\0", 1)[0].decode() for k in range(n)]


def quaternion_of_norm(r: random.Random, norm: float) -> tuple:
    q = [r.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(x * x for x in q))
    return tuple(x / n * norm for x in q)


def measurements(r: random.Random, count: int) -> list[Measurement]:
    out = []
    for k in range(count):
        norm = [1.0, r.uniform(0.3, 1.7), 0.5, 1.5, math.nextafter(0.5, 0.0), math.nextafter(1.5, 2.0), 0.0][k % 7]
        base = cases.random_measurement(r)
        out.append(
            base._replace(**dict(zip(("ball_qw", "ball_qx", "ball_qy", "ball_qz"), quaternion_of_norm(r, norm))))
        )
    return out + [
        Measurement(0.0, 0.0, 0.0, 0.35, 0.0, 1.0, 2.0, math.nan, 0.0, 0.0, 0.0),
        Measurement(0.0, 0.0, 0.0, 0.35, 0.0, 1.0, 2.0, 0.5, 0.0, 0.0, 0.0),
    ]


def random_params(r: random.Random, count: int):
    out = []
    for k in range(count):
        goal = quaternion_of_norm(r, r.uniform(0.1, 3.0)) if k % 3 else (1.0, 0.0, 0.0, 0.0)
        mode = OrientationMode(k % 3)
        out.append(
            cases.unchecked_params(
                orientation_mode=mode, **dict(zip(("q_goal_w", "q_goal_x", "q_goal_y", "q_goal_z"), goal))
            )
        )
    return out


def test_measured_and_is_rotation(lib):
    ys = measurements(rng("measured"), 200)
    out, _, _ = buffers(len(ys), 6)
    lib.h_measured(len(ys), doubles(flat(ys)), out)
    for k, y in enumerate(ys):
        q, norm = loops.measured(y)
        assert same(out[6 * k : 6 * k + 5], [*q, norm]) and bool(out[6 * k + 5]) == loops.is_rotation(norm), y


def test_errors_and_error(lib):
    r = rng("errors")
    ys = measurements(r, 300)
    params = random_params(r, len(ys))
    out, kinds, msg = buffers(len(ys), 2)
    lib.h_errors(
        len(ys), doubles(flat(cases.params_row(p) for p in params)), doubles(flat(ys)), out, kinds, msg, STRIDE
    )
    got = Results(list(out), 2, list(kinds), messages(msg, len(ys)))
    assert got.differences([outcome(loops.errors, p, y) for p, y in zip(params, ys)]) == []
    qs = [quaternion_of_norm(r, r.uniform(0.3, 2.0)) for _ in params[:-3]] + [
        (0.0, 0.0, 0.0, 0.0),
        (-0.0, 0.0, 0.0, 0.0),
        (1e-170, 0.0, 0.0, 0.0),
    ]
    out, kinds, msg = buffers(len(qs), 1)
    lib.h_error(len(qs), doubles(flat(cases.params_row(p) for p in params)), doubles(flat(qs)), out, kinds, msg, STRIDE)
    got = Results(list(out), 1, list(kinds), messages(msg, len(qs)))
    expected = [outcome(loops.error, p, q) for p, q in zip(params, qs)]
    assert got.differences(expected, to_row=lambda v: [v]) == []
    assert {k for _, k, _ in expected} == {ERR_NONE, ERR_ARITHMETIC}


def run_watch(lib, p, st: ControllerState, ys):
    """C and Python: the state after each watch and check_live's outcome then."""
    n = len(ys)
    states, kinds, msg = buffers(n, cases.STATE_ROW)
    lib.h_watch(
        doubles(cases.params_row(p)), doubles(cases.state_row(st)), n, doubles(flat(ys)), states, kinds, msg, STRIDE
    )
    got = Results(list(states), cases.STATE_ROW, list(kinds), messages(msg, n))
    expected = []
    for y in ys:
        loops.watch(p, st.watch, y)
        _, kind, message = outcome(loops.check_live, p, st.watch)
        expected.append((cases.state_row(st), kind, message))
    return got, expected


def test_watch_and_check_live(lib):
    r = rng("watch")
    p = cases.unchecked_params(orientation_mode=OrientationMode.TILT)
    q = quaternion_of_norm(r, 1.0)
    # the ball rolls (its centre moves by 1 mm a step) with inputs that never change: refused once past STALE_ROLL
    ys = [Measurement(0.001 * k, 0.0005 * k, 0.0, 0.35 + 0.0002 * k, 0.0, 1.0, 2.0, *q) for k in range(40)]
    got, expected = run_watch(lib, p, ControllerState(), ys)
    assert got.differences(expected) == []
    assert expected[0][1] == ERR_NONE and expected[-1][1] == ERR_VALUE
    # inputs that change at the fifth reading (and -0.0 for 0.0 is no change), with another ball radius
    p = cases.unchecked_params(orientation_mode=OrientationMode.ATTITUDE, ball_radius=0.013)
    q0 = (1.0, 0.0, 0.0, 0.0)
    ys = [
        Measurement(
            r.uniform(-0.03, 0.03),
            r.uniform(-0.03, 0.03),
            r.uniform(-0.1, 0.1),
            0.35,
            0.0,
            1.0,
            2.0,
            *(q0 if k < 5 else q),
        )
        for k in range(12)
    ]
    ys[2] = ys[2]._replace(ball_qx=-0.0)
    got, expected = run_watch(lib, p, ControllerState(), ys)
    assert got.differences(expected) == []
    assert (
        cases.state_of(expected[3][0]).watch.q_moved is False and cases.state_of(expected[-1][0]).watch.q_moved is True
    )


def run_averaged(lib, p, st: ControllerState, ys):
    n = len(ys)
    out, kinds, msg = buffers(n, 5)
    states, _, _ = buffers(n, cases.STATE_ROW)
    lib.h_averaged(
        doubles(cases.params_row(p)),
        doubles(cases.state_row(st)),
        n,
        doubles(flat(ys)),
        out,
        states,
        kinds,
        msg,
        STRIDE,
    )
    found = []
    for k, y in enumerate(ys):
        value, kind, message = outcome(loops.averaged, p, st.loop, y)
        assert (kinds[k], messages(msg, n)[k]) == (kind, message), k
        assert bool(out[5 * k]) == (value is not None), k
        if value is not None:
            assert same(out[5 * k + 1 : 5 * k + 5], list(value)), k
            found.append(k)
        assert same(states[cases.STATE_ROW * k : cases.STATE_ROW * (k + 1)], cases.state_row(st)), k
    return found


def test_averaged(lib):
    r = rng("averaged")
    for samples in (1, 2, 3, 5):
        p = cases.unchecked_params(orientation_mode=OrientationMode.ATTITUDE, orientation_samples=samples)
        q = quaternion_of_norm(r, 1.0)
        ys = []
        for k in range(17):
            noisy = tuple(x + r.gauss(0.0, 1e-3) for x in q)
            if k % 4 == 1:
                noisy = tuple(-x for x in noisy)  # the same rotation, signs flipped: aligned before summing
            ys.append(Measurement(0.0, 0.0, 0.0, 0.35, 0.0, 1.0, 2.0, *noisy))
        ys[6] = ys[6]._replace(ball_qw=0.0, ball_qx=0.0, ball_qy=0.0, ball_qz=0.2)  # no rotation: refused
        found = run_averaged(lib, p, ControllerState(), ys)
        assert len(found) >= (17 - 1) // samples


def start_case(lib, p, st: ControllerState, y: Measurement, q, h=H):
    state_out, kind, msg = buffers(1, cases.STATE_ROW)
    started = lib.h_start(
        doubles(cases.params_row(p)),
        doubles(cases.state_row(st)),
        doubles(list(y)),
        doubles(list(q)),
        h,
        state_out,
        kind,
        msg,
        STRIDE,
    )
    value, want_kind, want_message = outcome(loops.start, p, st, y, q, h)
    assert (kind[0], messages(msg, 1)[0]) == (want_kind, want_message)
    if want_kind == ERR_NONE:
        assert bool(started) == value
    assert same(list(state_out), cases.state_row(st))
    return value


def test_start(lib):
    r = rng("start")
    y = Measurement(0.001, -0.002, 0.0, 0.35, 0.1, 1.2, 1.9, 1.0, 0.0, 0.0, 0.0)
    results = []
    for mode in (OrientationMode.TILT, OrientationMode.ATTITUDE):
        for _ in range(3):
            p = cases.unchecked_params(orientation_mode=mode)
            results.append(start_case(lib, p, ControllerState(), y, quaternion_of_norm(r, 1.0)))
    p = cases.unchecked_params(orientation_mode=OrientationMode.ATTITUDE)
    results.append(start_case(lib, p, ControllerState(), y, (1.0, 0.0, 0.0, 0.0)))  # at the goal: nothing to fly
    st = ControllerState()
    st.budget.excursions = 1
    results.append(
        start_case(
            lib,
            cases.unchecked_params(orientation_mode=OrientationMode.TILT, max_restarts=0),
            st,
            y,
            quaternion_of_norm(r, 1.0),
        )
    )
    assert st.budget.holding
    assert set(results) == {True, False}
    # refused: math.cos of an infinite board angle in attitude.check
    assert start_case(lib, p, ControllerState(), y._replace(theta_e=math.inf), quaternion_of_norm(r, 1.0)) is None


def fly_loop(lib, p, st: ControllerState, pp, s, h: float, max_steps: int = 5000, disturb=None) -> list[int]:
    """Fly the loop in st on the Python plant from its state s, comparing C and Python each step;
    the kinds of the steps."""
    kinds = []
    for k in range(max_steps):
        y = Measurement.of(plant.outputs(pp, s))
        if disturb:
            y = disturb(k, y)
        q_dot, kind, msg = buffers(1, 3)
        state_out, _, _ = buffers(1, cases.STATE_ROW)
        lib.h_fly(
            doubles(cases.params_row(p)),
            doubles(cases.state_row(st)),
            doubles(list(y)),
            h,
            q_dot,
            state_out,
            kind,
            msg,
            STRIDE,
        )
        pose = outcome(forward, p.geometry, y.q1, y.q2)
        if pose[1]:
            want = pose
        else:
            want = outcome(loops.fly, p, st, y, h, pose[0])
        assert (kind[0], messages(msg, 1)[0]) == want[1:], k
        assert same(list(state_out), cases.state_row(st)), k
        kinds.append(want[1])
        if want[1]:
            return kinds
        assert same(list(q_dot), list(want[0])), k
        if st.phase != 2:
            return kinds
        s = plant.step(pp, s, *want[0], h)
    return kinds


def test_fly_whole_loops_on_the_plant(lib):
    r = rng("fly")
    pp = plant.PlantParams()
    flown = 0
    for j in range(4):
        mode = (OrientationMode.TILT, OrientationMode.ATTITUDE)[j % 2]
        h = (H, 0.005, 0.02, 0.013)[j]
        p = cases.unchecked_params(orientation_mode=mode, loop_speed=(0.25, 0.4, 0.15, 0.25)[j])
        s = plant.initial_state(
            pp,
            r.uniform(-0.03, 0.03),
            0.35 + r.uniform(-0.03, 0.03),
            r.uniform(-0.5, 0.5),
            r.uniform(-0.01, 0.01),
            r.uniform(-0.01, 0.01),
        )
        y = Measurement.of(plant.outputs(pp, s))
        st = ControllerState()
        assert loops.start(p, st, y, quaternion_of_norm(r, 1.0), h)
        # a tracking error to correct: the ball measured off its path now and then
        disturb = (lambda k, y: y._replace(xb=y.xb + 1e-4) if k % 7 == 3 else y) if j == 1 else None
        kinds = fly_loop(lib, p, st, pp, s, h, disturb=disturb)
        assert kinds[-1] == ERR_NONE and st.phase == 0 and st.loop.loop is None
        flown += len(kinds)
    assert flown > 100


def test_fly_refusals(lib):
    r = rng("fly refusals")
    pp = plant.PlantParams()
    s = plant.initial_state(pp, 0.0, 0.35, 0.0, 0.0, 0.0)
    y = Measurement.of(plant.outputs(pp, s))
    p = cases.unchecked_params(orientation_mode=OrientationMode.ATTITUDE)
    st = ControllerState()
    assert loops.start(p, st, y, quaternion_of_norm(r, 1.0), H)
    kinds = set()
    # a margin limit above the pose's (SingularityError naming it), a target out of reach (a loop far out), h 0
    for p2, st2, y2, h in (
        (cases.unchecked_params(orientation_mode=OrientationMode.ATTITUDE, margin_limit=0.999), st, y, H),
        (p, st, y._replace(xb=2.0), H),
        (p, st, y, 0.0),
    ):
        st_c = copy.deepcopy(st2)
        q_dot, kind, msg = buffers(1, 3)
        state_out, _, _ = buffers(1, cases.STATE_ROW)
        lib.h_fly(
            doubles(cases.params_row(p2)),
            doubles(cases.state_row(st_c)),
            doubles(list(y2)),
            h,
            q_dot,
            state_out,
            kind,
            msg,
            STRIDE,
        )
        want = outcome(loops.fly, p2, st_c, y2, h, forward(p2.geometry, y2.q1, y2.q2))
        assert (kind[0], messages(msg, 1)[0]) == want[1:]
        assert same(list(state_out), cases.state_row(st_c))
        kinds.add(want[1])
    assert kinds == {ERR_SINGULARITY, ERR_KINEMATICS, ERR_ARITHMETIC}
