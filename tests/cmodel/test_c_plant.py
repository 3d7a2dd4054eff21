"""cmodel/plant.c steps the plant as model/plant.py does, bit for bit, and refuses what it refuses
with the same exception kind and message: the module's constants, initial states and outputs,
single steps from seeded random states (steps of 1 ms, 10 ms and longer than MAX_SUBSTEP, with and
without motor lag, several rolling ratios, with and without the attitude), saturation, the ball
leaving the board (the state reached), the refusals; and whole runs: the paper case's 30000 steps
against the Python's reference loop, every state and output, and its commands fed to lagging,
slipping and attitude-free plants."""

import math
import random
import sys

import pytest

from ballplate.model import orientation, plant
from ballplate.model.plant import PlantParams, PlantState, SpeedLimitMode
from ballplate.model.reference import NOMINAL_START
from helpers import cmodel

SEED = 20260615
STATE = ("q1", "q2", "q3", "xb", "yb", "ball_qw", "ball_qx", "ball_qy", "ball_qz", "ball_angle")
STATE += ("q1_dot_motor", "q2_dot_motor", "q3_dot_motor")  # the state's fields as the outputs name them
PARAMS = [
    PlantParams(),
    PlantParams(motor_lag=0.02),
    PlantParams(motor_lag=0.001, rolling_ratio=0.3),
    PlantParams(motor_lag=0.5, rolling_ratio=1.0),
    PlantParams(rolling_ratio=0.01, ball_radius=0.005),
    PlantParams(speed_limit_mode=SpeedLimitMode.SATURATE, max_joint_speed=2.0, motor_lag=0.01),
    PlantParams(margin_limit=0.2, board_half_width=0.05),
]
STEPS = [1e-3, 1e-2, 0.0123, 0.05, 1e-6, plant.MAX_SUBSTEP]


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


def unit(r: random.Random) -> tuple[float, ...]:
    q = [r.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(x * x for x in q))
    return tuple(x / n for x in q)


def unchecked(**fields) -> PlantParams:
    """A PlantParams with these fields that no check has seen (the values no FMU lets through)."""
    params = object.__new__(PlantParams)
    for name, value in {**PlantParams().__dict__, **fields}.items():
        object.__setattr__(params, name, value)
    return params


def random_states(r: random.Random, params: PlantParams, count: int) -> list[PlantState]:
    """States the plant can be in: a reachable pose, the ball on the board (or near its edge), any
    orientation and rolled angle, joint speeds where the motors lag."""
    states = []
    while len(states) < count:
        w = params.board_half_width
        pose = (r.uniform(-0.2, 0.3), r.uniform(0.1, 0.45), r.uniform(-3.0, 3.0), r.uniform(-w, w), r.uniform(-w, w))
        state, kind, _ = cmodel.outcome(plant.initial_state, params, *pose)
        if kind:
            continue
        speeds = [r.uniform(-3.0, 3.0) for _ in range(3)] if params.motor_lag else [0.0] * 3
        q = r.choice([orientation.IDENTITY, unit(r)])
        states.append(state._replace(qw=q[0], qx=q[1], qy=q[2], qz=q[3], ball_angle=r.uniform(0, 50)))
        states[-1] = states[-1]._replace(w1=speeds[0], w2=speeds[1], w3=speeds[2])
    return states


def python_step(params, state, q1_dot, q2_dot, q3_dot, h, attitude):
    return plant.step(params, state, q1_dot, q2_dot, q3_dot, h, bool(attitude))


def check_steps(model, params: list[PlantParams], states: list[PlantState], commands: list[tuple]) -> list[str]:
    """What differs between the C and the Python step of each (params, state, command)."""
    expected = [cmodel.outcome(python_step, p, s, *c) for p, s, c in zip(params, states, commands)]
    return model.step(params, states, commands).differences(expected)


def test_the_modules_constants_are_the_pythons(model):
    constants = model.plant_constants()
    hermite = [x for row in plant.HERMITE_AT_NODES for x in row]
    expected = [*plant.GL_NODES, *plant.GL_WEIGHTS, *hermite, orientation.COMMUTATOR_WEIGHT]
    assert cmodel.same(constants, expected)


def test_initial_states_are_pythons_and_refused_as_python_refuses_them(model):
    r = rng("initial")
    params, rows = [], []
    for _ in range(8000):
        params.append(r.choice(PARAMS))
        rows.append(
            (r.uniform(-0.5, 0.5), r.uniform(-0.2, 0.6), r.uniform(-4, 4), r.uniform(-0.2, 0.2), r.uniform(-1, 1))
        )
    for k in range(5):  # each value not finite in turn
        for bad in (math.nan, math.inf, -math.inf):
            params.append(PARAMS[0])
            rows.append(tuple(bad if i == k else v for i, v in enumerate(tuple(NOMINAL_START.values()))))
    expected = [cmodel.outcome(plant.initial_state, p, *row) for p, row in zip(params, rows)]
    kinds = {kind for _, kind, _ in expected}
    assert kinds == {cmodel.ERR_NONE, cmodel.ERR_VALUE, cmodel.ERR_KINEMATICS, cmodel.ERR_SINGULARITY}
    assert model.initial_state(params, rows).differences(expected) == []


def test_outputs_are_pythons(model):
    r = rng("outputs")
    params = [p for p in PARAMS for _ in range(500)]
    states = [s for p in PARAMS for s in random_states(r, p, 500)]
    states = [s._replace(xb=s.xb * r.choice([1.0, 3.0])) for s in states]  # on the board or off it
    states += [PlantState(math.nan, 1.0, 0.0, 0.0, 0.0), PlantState(2.3, 1.0, math.inf, 0.0, 0.0)]
    params += [PARAMS[0], PARAMS[0]]
    expected = [cmodel.outcome(plant.outputs, p, s) for p, s in zip(params, states)]
    assert {v.on_board for v, _, _ in expected if v is not None} == {True, False}
    assert {kind for _, kind, _ in expected} == {cmodel.ERR_NONE, cmodel.ERR_KINEMATICS, cmodel.ERR_VALUE}
    assert model.outputs(params, states).differences(expected) == []


@pytest.mark.parametrize("p", PARAMS, ids=lambda p: f"lag{p.motor_lag}-rho{p.rolling_ratio}-{p.speed_limit_mode.name}")
@pytest.mark.parametrize("attitude", [True, False])
def test_a_step_from_a_random_state_is_pythons(model, p, attitude):
    r = rng(f"step {p} {attitude}")
    states = random_states(r, p, 1200)
    commands = [(*(r.uniform(-4.0, 4.0) for _ in range(3)), r.choice(STEPS), float(attitude)) for _ in states]
    expected = [cmodel.outcome(python_step, p, s, *c) for s, c in zip(states, commands)]
    assert sum(kind == cmodel.ERR_NONE for _, kind, _ in expected) > 600
    assert model.step([p] * len(states), states, commands).differences(expected) == []


def test_the_ball_leaving_the_board_during_a_step_carries_the_state_reached_as_python_does(model):
    r = rng("leaving")
    params, states, commands = [], [], []
    for p in PARAMS:
        w = p.board_half_width
        for state in random_states(r, p, 150):
            # in board axes: near an edge (many a step takes the ball over it) or just beyond it
            theta_e = plant.outputs(p, state).theta_e
            u, v = w * r.choice([r.uniform(0.95, 1.0), 1.01]) * r.choice([1.0, -1.0]), r.uniform(-w, w)
            xb, yb = math.cos(theta_e) * u - math.sin(theta_e) * v, math.sin(theta_e) * u + math.cos(theta_e) * v
            state = state._replace(xb=xb, yb=yb)
            params.append(p)
            states.append(state)
            commands.append((*(r.uniform(-4.0, 4.0) for _ in range(3)), r.choice([0.01, 0.05]), 1.0))
    expected = [cmodel.outcome(python_step, p, s, *c) for p, s, c in zip(params, states, commands)]
    assert sum(kind == cmodel.ERR_BALL_LEFT_BOARD for _, kind, _ in expected) > 100
    assert sum(kind == cmodel.ERR_KINEMATICS for _, kind, _ in expected) > 100  # off the board at the start
    assert model.step(params, states, commands).differences(expected) == []


def test_speeds_beyond_the_limit_are_refused_or_saturated_as_python_does(model):
    r = rng("limits")
    refuse, saturate = PlantParams(max_joint_speed=2.0), PARAMS[5]
    state = plant.initial_state(refuse, **NOMINAL_START)
    speeds = [0.0, 1.5, -2.0, 2.0, 2.5, -7.0, 1e300, math.inf, -math.inf, math.nan, -0.0]
    cases = [(a, b, c) for a in speeds for b in speeds[:6] for c in speeds[:6]] + [(0.5, 0.5, math.nan)]
    cases += [tuple(r.uniform(-3.0, 3.0) for _ in range(3)) for _ in range(300)]
    params = [refuse, saturate] * len(cases)
    rows = [(*c, r.choice([1e-3, 0.01]), 1.0) for c in cases for _ in range(2)]
    expected = [cmodel.outcome(python_step, p, state, *c) for p, c in zip(params, rows)]
    messages = {m for _, kind, m in expected if kind}
    assert any("'saturate'" in m for m in messages) and any("'refuse'" in m for m in messages)
    assert any(m.startswith("q3_dot") for m in messages) and any(m.startswith("q1_dot = nan") for m in messages)
    assert model.step(params, [state] * len(rows), rows).differences(expected) == []


def test_a_step_that_is_not_finite_and_positive_is_refused_as_python_does(model):
    p, state = PARAMS[0], plant.initial_state(PARAMS[0], **NOMINAL_START)
    steps = [0.0, -0.0, -1e-3, math.inf, -math.inf, math.nan, 5e-324, 1e308]  # 1e308 / 0.005: math.ceil(inf)
    commands = [(0.1, 0.2, -0.1, h, 1.0) for h in steps]
    expected = [cmodel.outcome(python_step, p, state, *c) for c in commands]
    assert {kind for _, kind, _ in expected} == {cmodel.ERR_NONE, cmodel.ERR_VALUE, cmodel.ERR_ARITHMETIC}
    assert check_steps(model, [p] * len(steps), [state] * len(steps), commands) == []


def test_nothing_moves_without_speeds_and_a_lagging_motor_coasts_as_python_does(model):
    r = rng("rest")
    params, states, commands = [], [], []
    for p in PARAMS:
        for state in random_states(r, p, 40):
            for w in ([0.0, 0.0, 0.0], [0.0, -0.0, 0.0], [0.0, 0.0, 1.0]):
                params.append(p)
                states.append(state._replace(w1=w[0], w2=w[1], w3=w[2]))
                commands.append((0.0, -0.0, 0.0, r.choice(STEPS), 1.0))
    assert check_steps(model, params, states, commands) == []


def test_states_no_check_lets_through_raise_what_the_pythons_arithmetic_raises(model):
    p = PARAMS[1]
    base = plant.initial_state(p, **NOMINAL_START)
    states = [base._replace(q1=math.nan), base._replace(q3=math.inf), base._replace(xb=math.nan)]
    states += [base._replace(qw=0.0, qx=0.0, qy=0.0, qz=0.0), base._replace(w1=1e308, w2=-1e308)]
    commands = [(0.5, -0.5, 0.2, 1e-3, 1.0)] * len(states)
    expected = [cmodel.outcome(python_step, p, s, *c) for s, c in zip(states, commands)]
    assert {kind for _, kind, _ in expected} >= {cmodel.ERR_KINEMATICS, cmodel.ERR_VALUE, cmodel.ERR_ARITHMETIC}
    assert check_steps(model, [p] * len(states), states, commands) == []


def test_parameters_no_check_lets_through_raise_what_the_pythons_arithmetic_raises(model):
    # a ball of radius 0 (ZeroDivisionError in _turn_ball), a lag so short that half of it is 0.0
    # (h / substep divides by zero), a limit that is not a number (every speed refused), negative
    # lags (math.expm1 overflows for -1e-6)
    params = [unchecked(ball_radius=0.0), unchecked(motor_lag=5e-324), unchecked(max_joint_speed=math.nan)]
    params += [unchecked(motor_lag=-1e-3), unchecked(motor_lag=-1e-6), unchecked(ball_radius=-0.02)]
    params += [unchecked(rolling_ratio=2.0)]
    state = plant.initial_state(PARAMS[0], **NOMINAL_START)
    commands = [(0.5, -0.5, 0.2, 1e-3, 1.0), (0.5, -0.5, 0.2, 1e-3, 0.0)] * len(params)
    params = [p for p in params for _ in range(2)]
    expected = [cmodel.outcome(python_step, p, state, *c) for p, c in zip(params, commands)]
    assert {kind for _, kind, _ in expected} == {cmodel.ERR_NONE, cmodel.ERR_VALUE, cmodel.ERR_ARITHMETIC}
    assert "math range error" in {message for _, _, message in expected}
    assert check_steps(model, params, [state] * len(params), commands) == []


def test_a_board_angle_that_overflows_during_a_step_raises_cmath_exps_value_error_as_python_does(model):
    # q3 the largest float and a speed no check lets through: q3 + a3 is inf at the nodes
    p = unchecked(max_joint_speed=math.inf)
    state = plant.initial_state(PARAMS[0], **NOMINAL_START)._replace(q3=sys.float_info.max)
    commands = [(0.0, 0.0, 1e300, 1e-3, 1.0), (0.1, 0.0, 1.0, 1e-3, 1.0)]
    expected = [cmodel.outcome(python_step, p, state, *c) for c in commands]
    assert [kind for _, kind, _ in expected] == [cmodel.ERR_VALUE, cmodel.ERR_NONE]
    assert check_steps(model, [p, p], [state, state], commands) == []


def test_a_step_of_more_than_2_63_sub_steps_is_refused_where_the_pythons_loop_would_not_end(model):
    # the one place where the C cannot do as the Python does: math.ceil(h / MAX_SUBSTEP) beyond int64
    state = plant.initial_state(PARAMS[0], **NOMINAL_START)
    got = model.step([PARAMS[0]], [state], [(0.1, 0.0, 0.0, 1e17, 1.0)])
    assert (got.kinds, got.messages) == ([cmodel.ERR_VALUE], ["h = 1e+17 s: more than 2**63 sub-steps"])


# ---- whole runs --------------------------------------------------------------------------------


def paper_commands(paper_run, h: float = 1e-3) -> list[tuple[float, float, float, float]]:
    """The controller's commands of the paper case, each held over a step of h."""
    tr = paper_run.trajectory
    return [(a, b, c, h) for a, b, c in zip(tr["q1_dot"][:-1], tr["q2_dot"][:-1], tr["q3_dot"][:-1])]


def python_run(params: PlantParams, state: PlantState, commands, attitude: bool = True):
    """The Python plant stepped with each command: the states after each step made (the state
    reached included when the ball left the board) and the error that stopped it."""
    states = []
    for q1_dot, q2_dot, q3_dot, h in commands:
        value, kind, message = cmodel.outcome(plant.step, params, state, q1_dot, q2_dot, q3_dot, h, attitude)
        if value is not None:
            states.append(list(value))
        if kind:
            return states, (kind, message)
        state = value
    return states, (cmodel.ERR_NONE, "")


def differing_steps(got: list[list[float]], expected: list[list[float]]) -> list[int]:
    return [k for k, (a, b) in enumerate(zip(got, expected)) if not cmodel.same(a, b)] + (
        [] if len(got) == len(expected) else [min(len(got), len(expected))]
    )


def test_the_paper_case_is_the_pythons_every_state_of_30000_steps(model, paper_run):
    p = PlantParams()
    start = plant.initial_state(p, **NOMINAL_START)
    commands = paper_commands(paper_run)
    assert len(commands) == 30000 and paper_run.stopped is None
    states, stopped = model.run(p, start, commands)
    assert stopped == (cmodel.ERR_NONE, "")
    tr = paper_run.trajectory
    expected = [[float(x) for x in row] for row in zip(*(tr[name][1:] for name in STATE))]
    assert differing_steps(states, expected) == []
    # and every output of every state, as the reference loop recorded them
    outputs = model.outputs([p] * 30001, [list(start), *states])
    columns = [tr[name] for name in plant.PlantOutputs._fields]
    recorded = [([float(c[k]) for c in columns], cmodel.ERR_NONE, "") for k in range(30001)]
    assert outputs.differences(recorded) == []


@pytest.mark.parametrize(
    ("params", "attitude", "count"),
    [
        (PlantParams(motor_lag=0.02), True, 30000),
        (PlantParams(motor_lag=0.004), True, 10000),
        (PlantParams(rolling_ratio=0.3), True, 10000),
        (PlantParams(rolling_ratio=1.0, motor_lag=0.05), True, 10000),
        (PlantParams(), False, 10000),
        (PlantParams(speed_limit_mode=SpeedLimitMode.SATURATE, max_joint_speed=0.3), True, 10000),
    ],
    ids=["lag 20 ms", "lag 4 ms", "rho 0.3", "rho 1 lag 50 ms", "no attitude", "saturated"],
)
def test_the_paper_cases_commands_drive_other_plants_as_they_drive_the_pythons(
    model, paper_run, params, attitude, count
):
    start = plant.initial_state(params, **NOMINAL_START)
    commands = paper_commands(paper_run)[:count]
    if params.speed_limit_mode == SpeedLimitMode.SATURATE:  # the limit is met
        assert sum(abs(c[2]) > params.max_joint_speed for c in commands) > 1000
    got, got_stop = model.run(params, start, commands, attitude)
    expected, expected_stop = python_run(params, start, commands, attitude)
    assert got_stop == expected_stop
    assert differing_steps(got, expected) == []


@pytest.mark.parametrize("h", [0.01, 0.0123, 0.05])
def test_the_paper_cases_commands_held_over_longer_steps_are_the_pythons(model, paper_run, h):
    # steps of several sub-steps each (MAX_SUBSTEP = 5 ms), until the ball leaves the board (its state then)
    params = PlantParams(motor_lag=0.02)
    start = plant.initial_state(params, **NOMINAL_START)
    commands = paper_commands(paper_run, h)[::10][:600]
    got, got_stop = model.run(params, start, commands)
    expected, expected_stop = python_run(params, start, commands)
    assert got_stop == expected_stop
    assert differing_steps(got, expected) == []
