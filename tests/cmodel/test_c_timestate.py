"""cmodel/timestate.c against model/timestate.py, bit for bit: the C controller and the Python one
stepped side by side on the same measurements (tests/helpers/timestate_cases.py's Twin), every
command and the whole ControllerState compared after every step, in closed loops with the Python
plant: the three turn rules from seeded starts of the robustness box, tau_max bounding the outbound
phase, command_delay 0, 1 and detected (on a Gauss-Seidel and on a one-step-late plant, and on a
plant that does not move: stalled), the motor lag (the state at rest), the orientation loops (tilt,
attitude, readings averaged), max_restarts, time_budget and eps_restart with the ball pushed off the
goal, the held first step of an importer's zeros, a state saved and restored part way, reset; and
each refusal (inputs out of range, h, a geometry mismatch, a singular command, an unplannable design)
with the Python's message, the state as the Python's exception leaves it."""

import copy
import math
import random

import pytest

from ballplate.fmu import toolchain
from ballplate.model import plant, schedule, timestate
from ballplate.model.contract import AUTO_DELAY, ControllerParams, Measurement, OrientationMode, TurnRule
from ballplate.model.lq import LqWeights
from ballplate.model.pantograph import Geometry
from helpers import controller_cases as cases
from helpers import timestate_cases as tc
from helpers.cmodel import ERR_KINEMATICS, ERR_NONE, ERR_SINGULARITY, ERR_VALUE, STRIDE, doubles, flat, outcome, same
from helpers.starts import random_starts

H = 0.01
SEED = 20261228


@pytest.fixture(scope="module")
def lib(tmp_path_factory, c_toolchain):
    return tc.compile_library(tmp_path_factory.mktemp("timestate") / "timestate_test.so", toolchain)


def starts(n: int, seed: int = 20261213) -> list[dict]:
    return [
        dict(xe0=s["xe0"], ye0=s["ye0"], theta_e0=s["theta_e0"], xb0=s["xb0"], yb0=s["yb0"])
        for s in random_starts(n, seed)
    ]


def last(outcomes):
    return outcomes[-1][0]


def test_the_controllers_parts(lib):
    import ctypes

    r = random.Random(f"{SEED}-parts")
    for params, family, designs in (
        (ControllerParams(), None, 9),
        (ControllerParams(turn_rule=TurnRule.SCHEDULED, family_size=3), None, 3),
        (ControllerParams(turn_rule=TurnRule.PAPER, weights=LqWeights(2.0, 1.0, 5.0, 0.5)), None, 0),
        (ControllerParams(family_size=4), [LqWeights(1.0, 3.0, 9.0, 1.0), LqWeights(1.0, 2.0, 8.0, 2.0)], 2),
    ):
        twin = tc.Twin(lib, params, family)
        assert (twin.c_kind, twin.c_message) == (0, "") and twin.init_kind == 0
        rows = [[r.gauss(0.0, 0.05) for _ in range(4)] + [r.uniform(-12.0, 12.0)] for _ in range(50)]
        landing, gains, model = (ctypes.c_double * 50)(), (ctypes.c_double * 16)(), (ctypes.c_double * 9)()
        n = lib.h_inspect(twin.memory, 50, doubles(flat(rows)), landing, gains, model)
        py = twin.python
        assert n == len(py.designs) == designs
        assert same(list(gains), [*flat(py.k_plus), *flat(py.k_minus)])
        assert same(list(landing), [py.predicted_landing(row[:4], row[4]) for row in rows])
        pm = py._plant_model
        assert same(
            list(model),
            [
                pm.geometry.l,
                pm.geometry.d,
                pm.board_half_width,
                pm.margin_limit,
                pm.max_joint_speed,
                int(pm.speed_limit_mode),
                pm.ball_radius,
                pm.rolling_ratio,
                pm.motor_lag,
            ],
        )
    # a design the LQ refuses: the Python's error at construction
    bad = cases.unchecked_params(weights=object.__new__(LqWeights))
    for name, x in zip(("q_ball", "q_board", "q_psi", "r_mu"), (0.0, 0.0, 0.0, 1.0)):
        object.__setattr__(bad.weights, name, x)
    twin = tc.Twin(lib, bad)
    assert (twin.c_kind, twin.c_message) == (twin.init_kind, twin.init_message) and twin.c_kind != 0


def test_check_measurement_and_chi_norm(lib):
    import ctypes

    g = Geometry()
    reach = 2.0 * g.l + g.d
    limits = (reach,) * 4 + (timestate.ANGLE_LIMIT,) * 3 + (2.0,) * 4
    base = Measurement(0.01, -0.02, 0.03, 0.35, 0.5, 1.0, 2.0, 1.0, 0.0, 0.0, 0.0)
    ys, hs = [], []
    for i, limit in enumerate(limits):
        for v in (
            limit,
            -limit,
            math.nextafter(limit, math.inf),
            -math.nextafter(limit, math.inf),
            math.inf,
            -math.inf,
            math.nan,
            0.0,
        ):
            ys.append(base._replace(**{Measurement._fields[i]: v}))
            hs.append(H)
    for h in (H, 0.0, -0.0, -1.0, math.inf, math.nan, 5e-324, 1e300):
        ys.append(base)
        hs.append(h)
    ys.append(base._replace(xb=math.nan, theta_e=math.inf))  # the first field's refusal
    hs.append(0.0)
    n = len(ys)
    out = (ctypes.c_double * n)()
    kinds, msg = (ctypes.c_int * n)(), ctypes.create_string_buffer(n * STRIDE)
    lib.h_check_measurement(n, doubles([g.l, g.d]), doubles(flat(ys)), doubles(hs), out, kinds, msg, STRIDE)
    raw = msg.raw
    for k, (y, h) in enumerate(zip(ys, hs)):
        _, kind, message = outcome(timestate._check_measurement, g, y, h)
        assert (kinds[k], raw[k * STRIDE : (k + 1) * STRIDE].split(b"\0", 1)[0].decode()) == (kind, message), k
        if kind == 0:
            assert same([out[k]], [timestate._chi_norm((y.xb, y.yb, y.xe, y.ye), y.theta_e)])
    assert {kinds[k] for k in range(n)} == {ERR_NONE, ERR_VALUE}


@pytest.mark.parametrize("rule", [TurnRule.PAPER, TurnRule.PREDICTIVE, TurnRule.SCHEDULED])
def test_closed_loops_of_each_turn_rule(lib, rule):
    pp = plant.PlantParams()
    for j, start in enumerate(starts(3, 20261213 + int(rule))):
        params = ControllerParams(turn_rule=rule, tau_max=(4.0 * math.pi, 1.0, math.inf)[j], recheck=(0.5, 0.2, 2.0)[j])
        out = tc.closed_loop(tc.Twin(lib, params), pp, start, (H, 0.02, 0.005)[j], 4000)
        assert out[-1][1] == ERR_NONE
    assert last(out).switches >= 1


def test_command_delay(lib):
    pp = plant.PlantParams()
    start = starts(1, 7)[0]
    # delay 1 given (the plant predicted one step on), on a plant whose commands act a step late
    out = tc.closed_loop(tc.Twin(lib, ControllerParams(command_delay=1)), pp, start, H, 3000, delay=1)
    assert last(out).delay == 1
    # detected: late (delay 1 found on the first move) and at once (delay 0 stays)
    out = tc.closed_loop(tc.Twin(lib, ControllerParams(command_delay=AUTO_DELAY)), pp, start, H, 3000, delay=1)
    assert last(out).delay == 1 and last(out).converged
    out = tc.closed_loop(
        tc.Twin(lib, ControllerParams(command_delay=AUTO_DELAY, turn_rule=TurnRule.PREDICTIVE)), pp, start, H, 600
    )
    assert last(out).delay == 0
    # a plant that does not move: stalled
    twin = tc.Twin(lib, ControllerParams(command_delay=AUTO_DELAY, turn_rule=TurnRule.PREDICTIVE))
    y = Measurement.of(plant.outputs(pp, plant.initial_state(pp, **start)))
    for _ in range(5):
        twin.step(y, H)
    assert twin.python.state.delay.stalled


def test_motor_lag(lib):
    for lag, delay in ((0.05, 0), (0.02, 1)):
        pp = plant.PlantParams(motor_lag=lag)
        params = ControllerParams(motor_lag=lag, command_delay=delay, turn_rule=TurnRule.PREDICTIVE)
        out = tc.closed_loop(tc.Twin(lib, params), pp, starts(1, 11)[0], H, 1500, delay=delay)
        assert out[-1][1] == ERR_NONE and len(out) > 100


@pytest.mark.parametrize("mode, samples", [(OrientationMode.TILT, 1), (OrientationMode.ATTITUDE, 3)])
def test_orientation_loops(lib, mode, samples):
    pp = plant.PlantParams()
    params = ControllerParams(
        orientation_mode=mode, orientation_samples=samples, q_goal_w=0.8, q_goal_x=0.6, turn_rule=TurnRule.PREDICTIVE
    )
    out = tc.closed_loop(tc.Twin(lib, params), pp, starts(1, 5)[0], H, 6000)
    phases = {o[0].phase for o in out if o[0] is not None}
    assert 2 in phases and out[-1][1] == ERR_NONE


def push_once(twin: tc.Twin):
    """A disturbance: the ball read 2 cm off for the first step after the controller stopped."""
    pushed = []

    def disturb(k, y):
        if not pushed and twin.python.state.converged:
            pushed.append(k)
        return y._replace(xb=y.xb + 0.02) if pushed == [k] else y

    return disturb


def test_budgets_and_restarts(lib):
    pp = plant.PlantParams()
    start = starts(1, 3)[0]
    # pushed off the goal once stopped (the ball read 2 cm off for one step): it starts over; past
    # max_restarts 0 it holds still
    outcomes = []
    for params in (
        ControllerParams(turn_rule=TurnRule.PREDICTIVE, max_restarts=0),
        ControllerParams(turn_rule=TurnRule.PREDICTIVE, max_restarts=3, eps_restart=1e-3),
        ControllerParams(turn_rule=TurnRule.SCHEDULED, family_size=2, orientation_mode=OrientationMode.TILT),
    ):
        twin = tc.Twin(lib, params)
        out = tc.closed_loop(twin, pp, start, H, 1600, disturb=push_once(twin), stop_converged=False)
        assert out[-1][1] == ERR_NONE
        outcomes.append(out)
    assert last(outcomes[0]).holding and any(o[0].restarts for o in outcomes[1])
    # out of time: holding
    out = tc.closed_loop(tc.Twin(lib, ControllerParams(time_budget=0.3)), pp, start, H, 60)
    assert last(out).holding


def test_held_start_and_a_geometry_mismatch(lib):
    pp = plant.PlantParams()
    y = Measurement.of(plant.outputs(pp, plant.initial_state(pp, **starts(1, 9)[0])))
    zeros = Measurement(*[0.0] * 11)
    twin = tc.Twin(lib, ControllerParams(orientation_mode=OrientationMode.TILT))
    assert twin.step(zeros, H)[0].holding is False and twin.python.state.held_start
    for _ in range(3):
        twin.step(y, H)
    # a controller of another l: held once, then refused with both positions in the message
    twin = tc.Twin(lib, ControllerParams(geometry=Geometry(l=0.25)))
    twin.step(y, H)
    want = twin.step(y, H)
    assert want[1] == ERR_KINEMATICS and "inputs inconsistent with l = 0.25 m" in want[2]
    # with delay 1 the mismatch is found by the prediction
    twin = tc.Twin(lib, ControllerParams(geometry=Geometry(l=0.25), command_delay=1))
    twin.step(y, H)
    assert twin.step(y, H)[1] == ERR_KINEMATICS


def test_refusals_leave_the_state_as_the_python_does(lib):
    pp = plant.PlantParams()
    start = starts(1, 13)[0]
    twin = tc.Twin(lib, ControllerParams(turn_rule=TurnRule.PREDICTIVE))
    s = plant.initial_state(pp, **start)
    kinds = set()
    for k in range(40):
        y = Measurement.of(plant.outputs(pp, s))
        bad = (y._replace(theta_e=2e3), y._replace(ball_qw=math.nan), y)[k % 3]
        want = twin.step(bad, (H, H, 0.0 if k == 5 else H)[k % 3])
        kinds.add(want[1])
        if want[1] == ERR_NONE:
            s = plant.step(pp, s, *want[0][:3], H)
    assert kinds == {ERR_NONE, ERR_VALUE}
    # a command too close to a singularity: SingularityError (the margin limit above the start's margin)
    twin = tc.Twin(lib, cases.unchecked_params(margin_limit=0.999, turn_rule=TurnRule.PREDICTIVE))
    y = Measurement.of(plant.outputs(pp, plant.initial_state(pp, **start)))
    assert twin.step(y, H)[1] == ERR_SINGULARITY


def test_a_state_saved_and_restored_part_way_and_reset(lib):
    pp = plant.PlantParams()
    start = starts(1, 17)[0]
    twin = tc.Twin(lib, ControllerParams())
    out = tc.closed_loop(twin, pp, start, H, 150, stop_converged=False)
    saved = copy.deepcopy(twin.python.state)
    assert same(twin.state_row(), cases.state_row(saved)) and saved.started
    # a fresh twin given that state goes on as the first would
    other = tc.Twin(lib, ControllerParams())
    other.set_state(copy.deepcopy(saved))
    y = Measurement.of(plant.outputs(pp, plant.initial_state(pp, **start)))
    assert same(cases.command_row(other.step(y, H)[0]), cases.command_row(twin.step(y, H)[0]))
    other.reset()
    assert same(other.state_row(), cases.state_row(timestate.ControllerState()))
    assert len(out) == 150


def test_the_phase_machines_edges(lib):
    pp = plant.PlantParams()
    start = starts(1, 19)[0]
    # at the goal from the first sample: converged without an excursion
    twin = tc.Twin(lib, ControllerParams())
    out = tc.closed_loop(twin, pp, dict(xe0=0.0, ye0=0.35, theta_e0=0.0, xb0=0.0, yb0=0.0), H, 3)
    assert last(out).converged and twin.python.state.budget.excursions == 0
    # no path keeps limits this strict: the gentlest is flown, and every re-check plans again
    strict = ControllerParams(limits=schedule.Limits(safe_margin=0.999), recheck=0.3)
    out = tc.closed_loop(tc.Twin(lib, strict), pp, start, H, 400)
    assert out[-1][1] == ERR_NONE and len({o[0].design for o in out}) >= 1
    # readings being averaged at rest are dropped when it moves off (orientation_samples 3, pushed)
    twin = tc.Twin(lib, ControllerParams(orientation_mode=OrientationMode.ATTITUDE, orientation_samples=3))
    out = tc.closed_loop(twin, pp, start, H, 1400, disturb=push_once(twin), stop_converged=False)
    assert out[-1][1] == ERR_NONE


def test_the_predictor_and_the_rest_state_at_their_edges(lib):
    pp = plant.PlantParams()
    y = Measurement.of(plant.outputs(pp, plant.initial_state(pp, **starts(1, 23)[0])))
    # command_delay 1: the plant model refuses a last command beyond its max_joint_speed (50 rad/s,
    # PlantParams' default, whatever the plant's), and the step with it
    twin = tc.Twin(lib, ControllerParams(command_delay=1))
    st = timestate.ControllerState()
    st.last_q_dot = (60.0, 0.0, 0.0)
    twin.set_state(st)
    want = twin.step(y, H)
    assert want[1] == ERR_VALUE and "60.0" in want[2]
    # motor lag: a rest pose out of reach is no rest state (y itself is controlled)
    twin = tc.Twin(lib, ControllerParams(motor_lag=0.1, turn_rule=TurnRule.PREDICTIVE))
    st = timestate.ControllerState()
    st.motor_speeds = ((math.pi - y.q1) / 0.1, -y.q2 / 0.1, 5.0)  # at rest q1 = pi, q2 = 0: the elbows too far apart
    twin.set_state(st)
    assert (
        timestate.forward_or_none(Geometry(), y.q1 + 0.1 * st.motor_speeds[0], y.q2 + 0.1 * st.motor_speeds[1]) is None
    )
    assert twin.step(y, H)[1] == ERR_NONE
