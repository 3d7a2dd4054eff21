"""The controller on an imperfect plant (each imperfection alone, the paper case in-process): it settles
in a band no worse than about 10x the disturbance, stays on the board and away from singularities."""

import math

import numpy as np
import pytest

from ballplate.model import reference
from ballplate.model.plant import PlantParams
from ballplate.model.sensor import SensorParams
from ballplate.model.timestate import ControllerParams

GOAL = (0.0, 0.35)


def true_chi(tr):
    return np.sqrt(
        tr["xb"] ** 2 + tr["yb"] ** 2 + (tr["xe"] - GOAL[0]) ** 2 + (tr["ye"] - GOAL[1]) ** 2 + tr["theta_e"] ** 2
    )


def run(plant=None, sensor=None, t_stop=20.0, **controller):
    result = reference.run(plant, ControllerParams(**controller), h=1e-3, t_stop=t_stop, sensor_params=sensor)
    assert result.stopped is None  # the ball stayed on the board
    tr = result.trajectory
    assert tr["singularity_margin"].min() > 0.5
    return result, tr


def test_with_0_1_mm_of_sensor_noise_the_practical_stop_ends_stopped_inside_the_band_without_restarting():
    result, tr = run(sensor=SensorParams(sensor_noise=1e-4, sensor_seed=3), eps_stop=5e-4, eps_restart=2e-3)
    assert result.converged and tr["phase"][-1] == 0 and tr["restarts"][-1] == 0
    t_stop = np.nonzero(tr["converged"])[0][0]
    assert np.all(tr["converged"][t_stop:])  # stopped for good: noise alone never starts it again
    assert true_chi(tr)[-1] <= 1e-3  # 10 x the noise


def test_without_hysteresis_the_same_noise_makes_it_start_over_again_and_again():
    _, tr = run(sensor=SensorParams(sensor_noise=1e-4, sensor_seed=3), eps_stop=5e-4)
    assert tr["restarts"][-1] >= 3


@pytest.mark.parametrize("ratio", [0.49, 0.51])
def test_with_2_percent_slip_the_feedback_still_reaches_the_papers_tolerance(ratio):
    result, tr = run(PlantParams(rolling_ratio=ratio))
    assert result.converged and tr["switches"][-1] == 1
    assert true_chi(tr)[-1] <= 1e-6


def test_with_one_step_of_sensor_latency_it_reaches_the_papers_tolerance():
    result, tr = run(sensor=SensorParams(sensor_delay=1))
    assert result.converged and true_chi(tr)[-1] <= 2e-6


@pytest.mark.parametrize("lag", [0.01, 0.05])
def test_a_controller_told_the_motor_lag_reaches_the_papers_tolerance_once_the_motors_have_coasted(lag):
    result, tr = run(PlantParams(motor_lag=lag), motor_lag=lag)
    assert result.converged and tr["switches"][-1] == 1 and tr["restarts"][-1] == 0
    assert true_chi(tr)[-1] <= 1e-6 * 1.1


def test_an_unaware_controller_on_lagging_motors_uses_up_its_restarts_and_holds_still_saying_so():
    _, tr = run(PlantParams(motor_lag=0.01), max_restarts=3)
    assert tr["holding"][-1] and tr["restarts"][-1] == 3
    assert np.all(tr["q3_dot"][-100:] == 0.0)


def test_the_lag_model_is_part_of_the_controller_state():
    from ballplate.model.timestate import ControllerState, Measurement, TimeStateController

    c = TimeStateController(ControllerParams(motor_lag=0.01))
    y = Measurement(
        0.03, -0.02, 0.10, 0.28, 0.0, *reference.plant.initial_state(PlantParams(), **reference.NOMINAL_START)[:2]
    )
    for _ in range(3):
        c.step(y, 1e-3)
    saved = c.state.to_dict()
    assert saved["motor_speeds"] != [0.0, 0.0, 0.0] and ControllerState.from_dict(saved) == c.state
    assert math.isfinite(sum(saved["motor_speeds"]))


def test_past_its_time_budget_the_controller_holds_still_mid_excursion_and_says_so():
    _, tr = run(PlantParams(motor_lag=0.01), t_stop=8.0, time_budget=5.0)
    k = int(np.argmax(tr["holding"]))
    assert tr["time"][k] == pytest.approx(5.0, abs=1e-9)
    assert tr["holding"][-1] and not tr["converged"].any() and np.all(tr["q3_dot"][k:] == 0.0)
    assert np.all(tr["phase"][k:] == 0) and abs(tr["theta_e"][k]) > 0.1  # it stopped where it was


def test_a_time_budget_that_is_negative_or_not_a_number_is_a_clear_error():
    for bad in (-1.0, math.nan):
        with pytest.raises(ValueError, match="time_budget"):
            ControllerParams(time_budget=bad)
