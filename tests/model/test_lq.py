"""LQ design of the time-state form (eq. 20) for tau increasing and decreasing."""
import numpy as np
import pytest
import scipy.linalg

from ballplate.model.lq import A, B, LqWeights, closed_loop_poles, lq_gains, lq_weights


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


def test_scalar_weights_build_q_with_the_psi_term_and_r():
    Q, R = LqWeights(q_ball=1.0, q_board=2.0, q_psi=10.0, r=3.0).matrices()
    # psi = (xb, yb) + (xe - xg, ye - yg)/2: the cross terms ball-board are q_psi / 2
    assert Q[0, 0] == 11.0 and Q[2, 2] == 2.0 + 10.0 / 4 and Q[0, 2] == 5.0 and Q[0, 1] == 0.0
    assert np.array_equal(R, 3.0 * np.eye(2))
