"""Orientation control (orientation_mode tilt, attitude): the whole pose of the ball to a goal,
in the in-process loop. The same through the FMUs is in tests/fmu/test_orientation_fmu.py."""

import math

import numpy as np
import pytest

from ballplate.model import orientation, plant, reference
from ballplate.model.contract import OrientationMode, goal_fields
from ballplate.model.plant import PlantParams
from ballplate.model.sensor import SensorParams
from ballplate.model.timestate import LOOP, ControllerParams, Measurement, TimeStateController
from helpers.starts import random_starts

QUATERNION = ("ball_qw", "ball_qx", "ball_qy", "ball_qz")


def goals(n, seed):
    """Seeded goal orientations uniform on SO(3) (normalised Gaussian 4-vectors)."""
    rng = np.random.default_rng(seed)
    return [tuple(orientation.normalised(tuple(rng.normal(size=4)))) for _ in range(n)]


def run(goal, mode=OrientationMode.ATTITUDE, start=None, t_stop=30.0, sensor=None, **kwargs):
    return reference.run(
        controller_params=ControllerParams(orientation_mode=mode, **goal_fields(goal), **kwargs),
        start=start,
        t_stop=t_stop,
        stop_when_converged=True,
        sensor_params=sensor,
    )


def final_quaternion(tr):
    return tuple(float(tr[c][-1]) for c in QUATERNION)


def chi(tr, k=-1):
    return math.sqrt(
        tr["xb"][k] ** 2 + tr["yb"][k] ** 2 + tr["xe"][k] ** 2 + (tr["ye"][k] - 0.35) ** 2 + tr["theta_e"][k] ** 2
    )


@pytest.fixture(scope="module")
def attitude_runs():
    return [(g, run(g)) for g in goals(12, seed=31)]


def test_in_position_mode_the_goal_orientation_changes_nothing_but_the_error_outputs():
    paper = reference.run(t_stop=12.0).trajectory
    other = reference.run(
        controller_params=ControllerParams(**goal_fields(goals(1, 2)[0]), orientation_tol=5.0, orientation_samples=7),
        t_stop=12.0,
    ).trajectory
    keep = [i for i, c in enumerate(paper.columns) if c not in ("orientation_error", "tilt_error")]
    assert paper.data[:, keep].tobytes() == other.data[:, keep].tobytes()
    assert not np.array_equal(paper["orientation_error"], other["orientation_error"])


def test_attitude_mode_brings_ball_and_board_to_the_goal_and_the_ball_to_the_goal_orientation(attitude_runs):
    for goal, r in attitude_runs:
        tr = r.trajectory
        assert r.converged and r.stopped is None
        assert math.degrees(orientation.angle_between(final_quaternion(tr), goal)) <= 0.1
        assert chi(tr) <= 1e-6


def test_attitude_mode_converges_within_the_time_targets_from_the_nominal_start(attitude_runs):
    times = [r.t_converged for _, r in attitude_runs]
    assert np.median(times) <= 15.0 and max(times) <= 22.0  # 10.5 s and 10.8 s measured


def test_the_orientation_error_output_is_the_geodesic_angle_to_the_goal(attitude_runs):
    goal, r = attitude_runs[0]
    tr = r.trajectory
    for k in (0, len(tr["time"]) // 2, -1):
        q = tuple(float(tr[c][k]) for c in QUATERNION)
        assert tr["orientation_error"][k] == pytest.approx(math.degrees(orientation.angle_between(q, goal)), abs=1e-9)


def test_converged_is_reported_only_once_the_orientation_is_within_tolerance_too(attitude_runs):
    for _goal, r in attitude_runs:
        tr = r.trajectory
        assert np.all(tr["orientation_error"][tr["converged"] > 0] <= 0.1)
        assert np.all(tr["converged"][tr["phase"] == LOOP] == 0)
        assert tr["orientation_error"][np.argmax(tr["phase"] == LOOP)] > 0.1  # the position converged before that
        assert tr["chi_norm"][np.argmax(tr["phase"] == LOOP)] <= 1e-6


def test_a_loop_holds_theta_e_still_and_commands_no_time_axis(attitude_runs):
    for _, r in attitude_runs[:4]:
        tr = r.trajectory
        looping = tr["phase"] == LOOP
        assert looping.sum() > 300
        assert np.abs(tr["theta_e"][looping]).max() <= 1e-12  # theta_e is 0 when the loop starts at the goal
        assert np.all(tr["mu3"][looping] == 0.0)


def test_the_loops_keep_the_singularity_margin_and_the_ball_on_the_board(attitude_runs):
    for _, r in attitude_runs:
        tr = r.trajectory
        looping = tr["phase"] == LOOP
        assert tr["singularity_margin"][looping].min() >= 0.2
        assert np.all(tr["on_board"] == 1)


def test_tilt_mode_brings_the_body_z_axis_to_the_goals():
    for goal in goals(6, seed=32):
        r = run(goal, mode=OrientationMode.TILT)
        q = final_quaternion(r.trajectory)
        assert r.converged and math.degrees(orientation.tilt_between(q, goal)) <= 0.1
        assert chi(r.trajectory) <= 1e-6


def test_tilt_mode_turns_no_more_than_the_body_z_axis_needs():
    goal = goals(1, seed=33)[0]
    q0 = final_quaternion(reference.run(t_stop=12.0).trajectory)  # where the paper's controller leaves it
    r = run(goal, mode=OrientationMode.TILT)
    q1 = final_quaternion(r.trajectory)
    needed = orientation.tilt_between(q0, goal)
    assert orientation.angle_between(q0, q1) == pytest.approx(needed, abs=math.radians(0.01))


def test_from_starts_of_the_robustness_box_every_goal_orientation_is_reached():
    for start, goal in zip(random_starts(8, seed=34), goals(8, seed=35)):
        r = run(goal, start=start)
        assert r.converged and math.degrees(orientation.angle_between(final_quaternion(r.trajectory), goal)) <= 0.1


def test_a_goal_orientation_already_held_needs_no_loop():
    q = final_quaternion(reference.run(t_stop=12.0).trajectory)
    r = run(q)
    assert r.converged and not np.any(r.trajectory["phase"] == LOOP)


def test_an_unreachable_orientation_tolerance_holds_still_with_holding():
    r = reference.run(
        controller_params=ControllerParams(
            orientation_mode=OrientationMode.ATTITUDE,
            **goal_fields(goals(1, 36)[0]),
            orientation_tol=1e-13,
            max_restarts=3,
        ),
        t_stop=30.0,
    )
    tr = r.trajectory
    assert not r.converged and tr["holding"][-1] == 1 and tr["phase"][-1] == 0
    assert tr["restarts"][-1] == 3  # the position excursion, then three loops
    assert np.all(tr["q1_dot"][-100:] == 0.0)


def test_a_time_budget_that_runs_out_in_a_loop_holds_still_there():
    r = reference.run(
        controller_params=ControllerParams(
            orientation_mode=OrientationMode.ATTITUDE, **goal_fields(goals(1, 37)[0]), time_budget=10.0
        ),
        t_stop=12.0,
    )
    tr = r.trajectory
    assert not r.converged and tr["holding"][-1] == 1
    after = tr["time"] > 10.002
    assert np.all(tr["q1_dot"][after] == 0.0) and np.all(tr["q2_dot"][after] == 0.0)


def test_an_orientation_disturbed_after_convergence_starts_a_new_loop():
    goal = goals(1, seed=38)[0]
    ctrl = TimeStateController(ControllerParams(orientation_mode=OrientationMode.ATTITUDE, **goal_fields(goal)))
    s = plant.initial_state(PlantParams(), 0.0, 0.35, 0.0, 0.0, 0.0)._replace(
        qw=goal[0], qx=goal[1], qy=goal[2], qz=goal[3]
    )
    y = plant.outputs(PlantParams(), s)
    assert ctrl.step(Measurement.of(y), 1e-3).converged
    turned = orientation.multiply(orientation.from_rotation_vector(0.0, 0.01, 0.0), goal)
    cmd = ctrl.step(Measurement.of(y)._replace(**dict(zip(QUATERNION, turned))), 1e-3)
    assert cmd.phase == LOOP and not cmd.converged and cmd.restarts == 0 and ctrl.state.loop.loops == 1


def test_averaged_readings_of_a_noisy_orientation_sensor_reach_the_goal_to_its_tolerance():
    """0.1 mm ball noise, 0.1 deg orientation noise: the mean of 100 readings at rest decides; the
    position band follows the noise as in the imperfections sweep."""
    for i, goal in enumerate(goals(3, seed=39)):
        r = run(
            goal,
            sensor=SensorParams(sensor_noise=1e-4, sensor_seed=i + 1, orientation_noise=0.1),
            eps_stop=5e-4,
            eps_restart=2e-3,
            orientation_samples=100,
        )
        assert r.converged and math.degrees(orientation.angle_between(final_quaternion(r.trajectory), goal)) <= 0.1


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(orientation_mode=3),
        dict(orientation_mode="full"),
        goal_fields((0.0, 0.0, 0.0, 0.0)),
        goal_fields((1.0, math.nan, 0.0, 0.0)),
        dict(q_goal_x=math.inf),
        dict(orientation_tol=0.0),
        dict(orientation_tol=180.0),
        dict(ball_radius=0.0),
        dict(loop_speed=-1.0),
        dict(loop_speed=math.inf),
        dict(orientation_samples=0),
    ],
)
def test_orientation_settings_out_of_range_are_refused_with_a_clear_error(kwargs):
    with pytest.raises(ValueError, match="must"):
        ControllerParams(**kwargs)


def test_the_goal_orientation_is_normalised():
    assert ControllerParams(q_goal_w=2.0).q_goal == (1.0, 0.0, 0.0, 0.0)


def test_an_orientation_input_that_is_no_rotation_is_refused_in_orientation_mode():
    ctrl = TimeStateController(ControllerParams(orientation_mode=OrientationMode.ATTITUDE))
    y = plant.outputs(PlantParams(), plant.initial_state(PlantParams(), 0.0, 0.35, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="not a rotation"):
        ctrl.step(Measurement.of(y)._replace(ball_qw=0.1), 1e-3)
    with pytest.raises(ValueError, match="ball_qx"):
        ctrl.step(Measurement.of(y)._replace(ball_qx=math.nan), 1e-3)


def closed_loop_with_stale_orientation(mode, t_stop=30.0, h=1e-3, **kwargs):
    """The paper case with the controller's orientation inputs left at their start values (1, 0, 0, 0),
    as in a system that does not connect them: the first error the controller raises, with its time."""
    pp = PlantParams()
    ctrl = TimeStateController(ControllerParams(orientation_mode=mode, **goal_fields(GOAL_OFF_START), **kwargs))
    state = plant.initial_state(pp, **reference.NOMINAL_START)
    for k in range(int(round(t_stop / h))):
        y = Measurement.of(plant.outputs(pp, state))._replace(ball_qw=1.0, ball_qx=0.0, ball_qy=0.0, ball_qz=0.0)
        try:
            cmd = ctrl.step(y, h)
        except ValueError as exc:
            return k * h, str(exc), ctrl
        state = plant.step(pp, state, cmd.q1_dot, cmd.q2_dot, cmd.q3_dot, h)
    return None, None, ctrl


GOAL_OFF_START = (1.0, 0.0, 0.0, 0.0)  # the start values themselves: a stale reading says "at the goal"


@pytest.mark.parametrize("mode", [OrientationMode.TILT, OrientationMode.ATTITUDE])
def test_orientation_inputs_that_never_change_while_the_ball_rolls_are_refused_at_the_goal(mode):
    t, message, ctrl = closed_loop_with_stale_orientation(mode)
    assert t is not None, "the controller took unchanging orientation inputs for a measurement"
    assert ctrl.state.converged and "have not changed since the first step" in message and "ball_qw" in message
    assert ctrl.state.watch.rolled > 1.0  # rad: the ball rolled (the paper case rolls it about 20 rad)


def test_position_mode_does_not_look_at_orientation_inputs_that_never_change():
    t, message, ctrl = closed_loop_with_stale_orientation(OrientationMode.POSITION)
    assert message is None and ctrl.state.converged and ctrl.state.watch.rolled == 0.0


def test_a_ball_that_has_not_rolled_keeps_its_unchanged_reading_valid():
    """At rest at the goal from the start, an unchanged reading is the truth: no refusal."""
    ctrl = TimeStateController(ControllerParams(orientation_mode=OrientationMode.ATTITUDE))
    y = plant.outputs(PlantParams(), plant.initial_state(PlantParams(), 0.0, 0.35, 0.0, 0.0, 0.0))
    for _ in range(5):
        cmd = ctrl.step(Measurement.of(y), 1e-3)
    assert cmd.converged and ctrl.state.watch.rolled == 0.0


def test_orientation_readings_a_second_late_are_not_taken_for_stale(attitude_runs):
    """Readings that lag the ball by 1000 steps (1 s) start to change long before the goal: the
    controller takes them (and flies its loops on them) instead of refusing them."""
    from collections import deque

    goal, pp = attitude_runs[0][0], PlantParams()
    ctrl = TimeStateController(
        ControllerParams(orientation_mode=OrientationMode.ATTITUDE, **goal_fields(goal), orientation_samples=1000)
    )
    state = plant.initial_state(pp, **reference.NOMINAL_START)
    late = deque([(state.qw, state.qx, state.qy, state.qz)] * 1000)
    for _ in range(20_000):  # 20 s: at the goal from 9.5 s, then loops on the late readings
        y = Measurement.of(plant.outputs(pp, state))
        late.append((y.ball_qw, y.ball_qx, y.ball_qy, y.ball_qz))
        cmd = ctrl.step(y._replace(**dict(zip(QUATERNION, late.popleft()))), 1e-3)  # raises if refused
        state = plant.step(pp, state, cmd.q1_dot, cmd.q2_dot, cmd.q3_dot, 1e-3)
    assert ctrl.state.watch.q_moved and ctrl.state.loop.loops >= 1
