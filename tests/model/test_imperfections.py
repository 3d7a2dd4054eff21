"""Plant imperfections: slip (rolling_ratio), motor lag, speed saturation; each against its own reference."""

import math

import numpy as np
import pytest

from ballplate.model import plant
from ballplate.model.plant import PlantParams, SpeedLimitMode
from helpers.odes import tight_reference

START = dict(xe0=0.05, ye0=0.30, theta_e0=0.2, xb0=0.02, yb0=-0.01)
QDOT = (1.2, -0.7, 1.5)


def run(params, qdot=QDOT, n=100, h=1e-3, state=None):
    s = state or plant.initial_state(params, **START)
    for _ in range(n):
        s = plant.step(params, s, *qdot, h)
    return s


@pytest.mark.parametrize("ratio", [0.45, 0.49, 0.55])
def test_slip_follows_the_rolling_equation_with_that_ratio(ratio):
    params = PlantParams(rolling_ratio=ratio)
    s0 = plant.initial_state(params, **START)
    s = run(params)
    ref = tight_reference(s0, QDOT, 0.1, params)
    assert abs(s.xb - ref[3]) < 1e-10 and abs(s.yb - ref[4]) < 1e-10
    np.testing.assert_allclose([s.qw, s.qx, s.qy, s.qz], ref[5:9], atol=1e-9)


def test_slip_changes_the_ball_and_nothing_else():
    ideal, slipping = run(PlantParams()), run(PlantParams(rolling_ratio=0.51))
    assert ideal[:3] == slipping[:3]
    assert abs(ideal.xb - slipping.xb) + abs(ideal.yb - slipping.yb) > 1e-5


@pytest.mark.parametrize("lag", [0.001, 0.01, 0.05])
def test_motor_lag_is_exact_against_the_lagged_ode(lag):
    params = PlantParams(motor_lag=lag)
    s0 = plant.initial_state(params, **START)
    s = run(params)
    ref = tight_reference(s0, QDOT, 0.1, params)
    np.testing.assert_allclose(s[:3], ref[:3], rtol=0, atol=1e-11)
    assert abs(s.xb - ref[3]) < 1e-10 and abs(s.yb - ref[4]) < 1e-10
    np.testing.assert_allclose([s.w1, s.w2, s.w3], ref[9:12], rtol=0, atol=1e-9)


def test_a_lagging_motor_reaches_63_percent_of_its_command_in_one_time_constant():
    params = PlantParams(motor_lag=0.02)
    s = run(params, n=20)  # 20 ms from rest
    np.testing.assert_allclose([s.w1, s.w2, s.w3], np.array(QDOT) * (1 - math.exp(-1)), rtol=1e-12)


def test_a_lagging_motor_coasts_after_the_command_stops():
    params = PlantParams(motor_lag=0.02)
    moving = run(params, n=50)
    coasted = run(params, qdot=(0.0, 0.0, 0.0), n=400, state=moving)  # 20 time constants
    np.testing.assert_allclose(coasted[:3], np.array(moving[:3]) + 0.02 * np.array(moving[10:13]), atol=1e-9)


def test_without_lag_the_motors_deliver_the_command_at_once():
    s = run(PlantParams(), n=1)
    assert (s.w1, s.w2, s.w3) == QDOT


def test_a_speed_beyond_the_limit_is_refused_by_default():
    params = PlantParams(max_joint_speed=5.0)
    with pytest.raises(ValueError, match="max_joint_speed, speed_limit_mode 'refuse'"):
        run(params, qdot=(6.0, 0.0, 0.0), n=1)


def test_a_speed_beyond_the_limit_is_clamped_when_saturating():
    saturating = PlantParams(max_joint_speed=1.0, speed_limit_mode=SpeedLimitMode.SATURATE)
    s = run(saturating, qdot=(6.0, -0.5, -9.0), n=10)
    assert (s.w1, s.w2, s.w3) == (1.0, -0.5, -1.0)
    assert s == run(PlantParams(max_joint_speed=1.0), qdot=(1.0, -0.5, -1.0), n=10)


def test_a_speed_that_is_not_a_number_is_refused_even_when_saturating():
    saturating = PlantParams(max_joint_speed=1.0, speed_limit_mode=SpeedLimitMode.SATURATE)
    for qdot in ((math.nan, 0.0, 0.0), (9.0, math.nan, 0.0)):
        with pytest.raises(ValueError, match="must be within"):
            run(saturating, qdot=qdot, n=1)


@pytest.mark.parametrize(
    "field, value",
    [
        ("rolling_ratio", 0.0),
        ("rolling_ratio", 1.5),
        ("motor_lag", -0.01),
        ("motor_lag", math.nan),
        ("ball_radius", 0.0),
        ("speed_limit_mode", "clip"),
    ],
)
def test_an_imperfection_out_of_range_is_a_clear_error(field, value):
    with pytest.raises(ValueError, match=field):
        PlantParams(**{field: value})
