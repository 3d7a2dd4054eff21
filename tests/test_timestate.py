"""Time-state controller: LQ design, phase machine, input transformation, and the paper case."""
import math

import numpy as np
import pytest
import scipy.linalg

from ballplate import plant, reference
from ballplate.pantograph import KinematicsError, forward, inverse
from ballplate.plant import PlantParams
from ballplate.timestate import (
    A, B, ControllerParams, TimeStateController, closed_loop_poles, lq_gains, lq_weights,
)
from conftest import random_starts


def test_gains_are_the_lq_solutions_for_both_directions_of_tau():
    Q, R = lq_weights()
    k_plus, k_minus = lq_gains(Q, R)
    for a, b, k in ((A, B, k_plus), (-A, -B, k_minus)):
        p = scipy.linalg.solve_continuous_are(a, b, Q, R)
        residual = a.T @ p + p @ a - p @ b @ np.linalg.solve(R, b.T) @ p + Q
        assert np.abs(residual).max() < 1e-9
        np.testing.assert_allclose(k, np.linalg.solve(R, b.T @ p), atol=1e-9)
    assert np.abs(k_plus - k_minus).max() > 0.1  # two different designs


@pytest.mark.parametrize("weights", [(1, 2, 10, 1), (1, 1, 0, 1), (0.1, 5, 3, 0.2), (20, 0.5, 100, 4)])
def test_gains_equal_python_control_lqr(weights):
    import control

    Q, R = lq_weights(*weights)
    k_plus, k_minus = lq_gains(Q, R)
    np.testing.assert_allclose(k_plus, control.lqr(A, B, Q, R)[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(k_minus, control.lqr(-A, -B, Q, R)[0], rtol=1e-9, atol=1e-12)


def test_weights_that_leave_the_rotation_unobserved_have_no_lq_solution():
    with pytest.raises(ValueError, match="no stabilising solution"):
        lq_gains(np.zeros((4, 4)), np.eye(2))


def test_both_closed_loops_are_hurwitz_per_radian_of_tau():
    poles_plus, poles_minus = closed_loop_poles(*lq_gains(*lq_weights()))
    assert poles_plus.real.max() < -0.5 and poles_minus.real.max() < -0.5


def test_default_weights_speed_up_the_slow_pair_of_q_identity():
    slow_identity = closed_loop_poles(*lq_gains(np.eye(4), np.eye(2)))[0].real.max()
    slow_default = closed_loop_poles(*lq_gains(*lq_weights()))[0].real.max()
    assert slow_identity > -0.3 and slow_default < -0.5


@pytest.mark.parametrize("Q, R", [
    (np.diag([1, 1, 1, -1.0]), np.eye(2)),
    (np.eye(4), np.zeros((2, 2))),
    (np.eye(4), np.diag([1.0, -1.0])),
    (np.eye(3), np.eye(2)),
])
def test_weights_that_are_not_positive_definite_are_rejected(Q, R):
    with pytest.raises(ValueError, match="LQ weights|must be"):
        lq_gains(Q, R)


@pytest.mark.parametrize("kwargs", [dict(mu3_max=0.0), dict(mu3_max=math.inf), dict(eps_stop=0.0), dict(tau_max=-1.0)])
def test_bad_controller_parameters_are_rejected(kwargs):
    with pytest.raises(ValueError):
        ControllerParams(**kwargs)


def test_unreachable_goal_is_rejected():
    with pytest.raises(KinematicsError):
        ControllerParams(y_g=0.6)


def test_commanded_joint_speeds_give_the_commanded_board_velocity_and_angle_step():
    ctrl = TimeStateController()
    pp = PlantParams()
    s = plant.initial_state(pp, **reference.NOMINAL_START)
    y = plant.outputs(pp, s)
    h = 1e-3
    cmd = ctrl.step(y.xb, y.yb, y.xe, y.ye, y.theta_e, y.q1, y.q2, h)
    pose = forward(pp.geometry, y.q1, y.q2)
    # eq. 22-24: J q_dot = (mu1, mu2) mu3
    assert abs(pose.j11 * cmd.q1_dot + pose.j12 * cmd.q2_dot - cmd.mu1 * cmd.mu3) < 1e-14
    assert abs(pose.j21 * cmd.q1_dot + pose.j22 * cmd.q2_dot - cmd.mu2 * cmd.mu3) < 1e-14
    # theta_e advances by exactly mu3 h over the held step
    y1 = plant.outputs(pp, plant.step(pp, s, cmd.q1_dot, cmd.q2_dot, cmd.q3_dot, h))
    assert abs(y1.theta_e - (y.theta_e + cmd.mu3 * h)) < 1e-14


def test_paper_case_converges_to_1e6_within_30_s_and_stops(paper_run):
    tr = paper_run.trajectory
    assert paper_run.converged and paper_run.t_converged < 30.0
    assert tr.time_to(1e-6) <= paper_run.t_converged
    stopped = tr["time"] >= paper_run.t_converged
    assert np.all(tr["phase"][stopped] == 0)
    assert np.all(tr["q1_dot"][stopped] == 0) and np.all(tr["q3_dot"][stopped] == 0)
    assert tr["chi_norm"][-1] <= 1e-6


def test_paper_case_stays_far_from_singularities_and_on_the_board(paper_run):
    tr = paper_run.trajectory
    assert tr["singularity_margin"].min() > 0.3
    assert np.all(tr["on_board"] == 1)


def test_phase_machine_turns_lands_on_tau_zero_and_stops(paper_run):
    tr = paper_run.trajectory
    phase, tau = tr["phase"], tr["theta_e"]
    assert phase[0] == 1
    changes = np.nonzero(np.diff(phase))[0] + 1
    assert len(changes) >= 2 and phase[-1] == 0
    for k in changes:
        if phase[k - 1] == -1:  # a landing: tau at that sample is 0 to round-off
            assert abs(tau[k]) < 1e-12
    assert tau.max() <= 2 * math.pi + 2.0 * 1e-3  # tau_max plus one step
    assert int(tr["switches"][-1]) == int(np.sum(np.abs(np.diff(phase[phase != 0])) == 2))


def test_mu3_magnitude_is_the_paper_value_except_on_landing_steps(paper_run):
    tr = paper_run.trajectory
    mu3 = np.abs(tr["mu3"][tr["phase"] != 0])
    assert mu3.max() == 2.0
    assert np.mean(mu3 == 2.0) > 0.99


def test_fifty_random_starts_converge_within_120_s():
    times = []
    for start in random_starts(50):
        r = reference.run(start=start, t_stop=120.0, stop_when_converged=True)
        assert r.converged, start
        times.append(r.t_converged)
    assert max(times) < 120.0


def test_a_stopped_controller_starts_over_when_the_plant_leaves_the_goal():
    ctrl = TimeStateController()
    goal = dict(xb=0.0, yb=0.0, xe=0.0, ye=0.35, theta_e=0.0)
    q1, q2 = inverse(ctrl.params.geometry, 0.0, 0.35)
    cmd = ctrl.step(*goal.values(), q1, q2, 1e-3)
    assert cmd.phase == 0 and cmd.converged
    cmd = ctrl.step(0.002, 0.0, 0.0, 0.35, 0.0, q1, q2, 1e-3)
    assert cmd.phase == 1 and not cmd.converged and cmd.mu3 == 2.0


def test_command_delay_predicts_the_plant_one_step_ahead():
    """With command_delay = 1 the command from the plant at t equals the undelayed one at t + h."""
    pp = PlantParams()
    delayed = TimeStateController(ControllerParams(command_delay=1))
    direct = TimeStateController()
    s = plant.initial_state(pp, **reference.NOMINAL_START)
    y = plant.outputs(pp, s)
    h = 1e-3
    first = direct.step(y.xb, y.yb, y.xe, y.ye, y.theta_e, y.q1, y.q2, h)
    delayed.state.last_q_dot = first[:3]
    delayed.state.started, delayed.state.phase = True, 1
    s1 = plant.step(pp, s, *first[:3], h)
    y1 = plant.outputs(pp, s1)
    expected = direct.step(y1.xb, y1.yb, y1.xe, y1.ye, y1.theta_e, y1.q1, y1.q2, h)
    got = delayed.step(y.xb, y.yb, y.xe, y.ye, y.theta_e, y.q1, y.q2, h)
    assert got == expected


@pytest.mark.parametrize("weights", [(1, 2, 10, 1), (5, 0.1, 0, 1), (1, 1, 0, 1)])
def test_predicted_landing_is_the_phase_minus_closed_loop_run_back_to_tau_zero(weights):
    Q, R = lq_weights(*weights)
    c = TimeStateController(ControllerParams(Q=tuple(map(tuple, Q)), R=tuple(map(tuple, R))))
    xi = np.array([0.03, -0.02, 0.1, -0.07])
    for tau in (0.0, 0.4, 1.3, 5.0):
        expected = np.linalg.norm(scipy.linalg.expm(-(A - B @ c.k_minus) * tau) @ xi)
        assert c.predicted_landing(tuple(xi), tau) == pytest.approx(expected, rel=1e-12, abs=1e-15)
