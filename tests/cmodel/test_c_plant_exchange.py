"""cmodel/plant.c's Model Exchange functions are model/plant.py's, bit for bit, with the same
refusals: the state's derivative (plant_derivatives), the event indicators and the state after an
event, on seeded random states of every parameter set test_c_plant.py uses, commands within and
beyond the speed limit, the ball on and off the board. And the derivative is the one the step
integrates: a fine Runge-Kutta integration of it lands where plant.step does."""

import math

from test_c_plant import PARAMS, random_states, rng

from ballplate.model import plant
from ballplate.model.plant import PlantParams, PlantState
from helpers import cmodel


def commands(r, count: int) -> list[tuple[float, float, float]]:
    """Joint speeds (rad/s): mostly within every PARAMS' limit, some beyond the saturating set's 2 rad/s,
    and a NaN."""
    rows = [tuple(r.uniform(-3.0, 3.0) for _ in range(3)) for _ in range(count - 1)]
    return [*rows, (math.nan, 0.0, 0.0)]


def cases(salt: str, per_params: int = 300):
    r = rng(salt)
    params = [p for p in PARAMS for _ in range(per_params)]
    states = [s for p in PARAMS for s in random_states(r, p, per_params)]
    states = [s._replace(xb=s.xb * r.choice([1.0, 3.0])) for s in states]  # on the board or off it
    return params, states, commands(r, len(states))


def test_the_derivatives_are_pythons(model):
    params, states, cmds = cases("derivatives")
    params += [PARAMS[0], PARAMS[0]]
    states += [PlantState(math.nan, 1.0, 0.0, 0.0, 0.0), PlantState(9.0, 9.0, 0.0, 0.0, 0.0)]
    cmds += [(0.1, 0.2, 0.3), (0.1, 0.2, 0.3)]
    expected = [cmodel.outcome(plant.derivatives, p, s, *c) for p, s, c in zip(params, states, cmds)]
    kinds = {kind for _, kind, _ in expected}
    assert kinds == {cmodel.ERR_NONE, cmodel.ERR_VALUE, cmodel.ERR_KINEMATICS}  # refused speeds, out of reach
    assert model.derivatives(params, states, cmds).differences(expected) == []


def test_the_event_indicators_are_pythons_and_change_sign_where_the_ball_leaves_the_board(model):
    params, states, _ = cases("indicators")
    expected = [cmodel.outcome(plant.event_indicators, p, s) for p, s in zip(params, states)]
    edge = [v[0] for v, _, _ in expected]
    on = [plant.outputs(p, s).on_board for p, s in zip(params, states)]
    assert [e >= 0.0 for e in edge] == on and set(on) == {True, False}
    assert model.event_indicators(params, states).differences(expected) == []


def test_the_check_of_a_state_at_an_event_refuses_what_python_refuses(model):
    params, states, _ = cases("check_state")
    params += [PlantParams(margin_limit=0.95)]
    states += [plant.initial_state(PlantParams(), 0.1, 0.28, 0.0, 0.0, 0.0)]  # margin 0.91
    expected = [cmodel.outcome(plant.check_state, p, s) for p, s in zip(params, states)]
    kinds = {kind for _, kind, _ in expected}
    assert kinds == {cmodel.ERR_NONE, cmodel.ERR_KINEMATICS, cmodel.ERR_SINGULARITY}
    assert model.check_state(params, states).differences(expected) == []


def test_the_state_after_an_event_is_pythons(model):
    params, states, cmds = cases("at_event")
    states = [s._replace(qw=s.qw * 1.001) for s in states]  # a drifted orientation, renormalised
    expected = [cmodel.outcome(plant.at_event, p, s, *c) for p, s, c in zip(params, states, cmds)]
    assert {kind for _, kind, _ in expected} == {cmodel.ERR_NONE, cmodel.ERR_VALUE}
    assert model.at_event(params, states, cmds).differences(expected) == []


def rk4(params: PlantParams, state: PlantState, u: tuple, h: float, n: int) -> list[float]:
    x, dt = list(state), h / n
    f = lambda y: list(plant.derivatives(params, PlantState(*y), *u))  # noqa: E731
    for _ in range(n):
        k1 = f(x)
        k2 = f([a + 0.5 * dt * b for a, b in zip(x, k1)])
        k3 = f([a + 0.5 * dt * b for a, b in zip(x, k2)])
        k4 = f([a + dt * b for a, b in zip(x, k3)])
        x = [a + dt / 6.0 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
    return x


def test_integrating_the_derivatives_lands_where_a_step_does():
    # 0.2 s of a turning, moving board: the angles and the ball's offset to 1e-11 (the step's own
    # quadrature error is below 1e-12 m), the orientation to 1e-7 (the step's Magnus expansion is of
    # fourth order in its 5 ms sub-steps); with a lag, the motor speeds too
    for params, w in ((PlantParams(), (0.0, 0.0, 0.0)), (PlantParams(motor_lag=0.02, rolling_ratio=0.4), (0.5, -1, 2))):
        start = plant.initial_state(params, 0.1, 0.28, 0.0, 0.03, -0.02)._replace(w1=w[0], w2=w[1], w3=w[2])
        u = (-2.0, 1.4, -3.9)
        stepped = plant.step(params, start, *u, 0.2)
        integrated = plant.at_event(params, PlantState(*rk4(params, start, u, 0.2, 2000)), *u)
        for name, a, b in zip(PlantState._fields, integrated, stepped):
            if name != "ball_angle":  # the step sums |the rotation| of each sub-step, not |omega|
                tolerance = 1e-7 if name in ("qw", "qx", "qy", "qz") else 1e-11
                assert abs(a - b) <= tolerance, (name, a, b)
