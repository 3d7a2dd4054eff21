"""Rolling kinematics (eq. 12-14) and why the paper needs the time-state form."""

import cmath
import math

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from ballplate.model import lq, plant
from ballplate.model.plant import PlantParams
from ballplate.model.rolling import ball_velocity, chi_dot, input_matrix

A, B = np.array(lq.A), np.array(lq.B)  # the time-state form (lq.py keeps it as tuples of rows)


def rot(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def test_ball_centre_moves_at_half_the_velocity_of_the_board_point_above_it():
    rng = np.random.default_rng(1)
    for _ in range(200):
        e0, e_dot = rng.normal(size=2), rng.normal(size=2)
        theta0, theta_dot = rng.uniform(-3, 3), rng.normal()
        r = rng.uniform(-0.1, 0.1, size=2)  # ball centre minus E, world axes
        r_board = rot(-theta0) @ r  # the board point above the ball, in board axes

        def board_point(t):  # rigid-body motion of that board point
            return e0 + e_dot * t + rot(theta0 + theta_dot * t) @ r_board

        dt = 1e-6
        v_board_point = (board_point(dt) - board_point(-dt)) / (2 * dt)
        v_ball_world = e_dot + np.array(ball_velocity(r[0], r[1], e_dot[0], e_dot[1], theta_dot))
        np.testing.assert_allclose(v_ball_world, 0.5 * v_board_point, atol=1e-8)


def test_state_equation_is_eq_14():
    chi = np.array([0.03, -0.02, 0.1, -0.07, 0.4])
    u = np.array([0.2, -0.1, 1.5])
    expected = [*ball_velocity(chi[0], chi[1], *u), u[0], u[1], u[2]]
    np.testing.assert_allclose(chi_dot(chi, u), expected, rtol=0, atol=1e-15)


def controllability_rank(a, b):
    n = a.shape[0]
    blocks = [np.linalg.matrix_power(a, k) @ b for k in range(n)]
    return np.linalg.matrix_rank(np.hstack(blocks))


def test_linearisation_of_eq_14_at_the_origin_is_not_controllable():
    # f(chi, u) = P(chi) u: at (0, 0) df/dchi = 0 and df/du = P(0)
    a_lin = np.zeros((5, 5))
    b_lin = input_matrix(np.zeros(5))
    assert controllability_rank(a_lin, b_lin) == 3


def test_time_state_form_is_controllable_in_both_directions_of_tau():
    assert controllability_rank(A, B) == 4
    assert controllability_rank(-A, -B) == 4


def test_time_state_form_is_exact_not_a_linearisation():
    """eq. 14 with u = (mu1 mu3, mu2 mu3, mu3) and constant mu gives xi(tau) of eq. 20 exactly."""
    chi0 = np.array([0.03, -0.02, 0.1, -0.07, 0.0])
    mu = np.array([0.05, -0.02])
    mu3 = 2.0
    u = np.array([mu[0] * mu3, mu[1] * mu3, mu3])
    t_end = 1.7
    sol = solve_ivp(lambda t, c: chi_dot(c, u), (0, t_end), chi0, rtol=1e-12, atol=1e-14, method="DOP853")
    tau = mu3 * t_end
    # xi(tau) = e^{A tau} xi0 + int_0^tau e^{A (tau - s)} B mu ds, via the augmented exponential
    m = np.zeros((6, 6))
    m[:4, :4], m[:4, 4:] = A, B
    e = scipy.linalg.expm(m * tau)
    xi = e[:4, :4] @ chi0[:4] + e[:4, 4:] @ mu
    np.testing.assert_allclose(sol.y[:4, -1], xi, atol=1e-11)
    assert abs(sol.y[4, -1] - tau) < 1e-11


def test_the_default_plant_turns_the_ball_about_e_by_half_the_boards_angle_as_eq_12_13_say():
    # eq. 12-13 written out with their own 1/2: with E still (Motors 1, 2 at rest) and the board turned
    # by Motor 3, d(xb + i yb)/dt = i theta_e_dot (xb + i yb) / 2, so z(t) = z0 exp(i theta_e / 2)
    params = PlantParams()  # the defaults under test
    s = plant.initial_state(params, xe0=0.10, ye0=0.28, theta_e0=0.0, xb0=0.03, yb0=-0.02)
    e0 = plant.outputs(params, s)
    for _ in range(700):
        s = plant.step(params, s, 0.0, 0.0, 1.5, 1e-3)
    y = plant.outputs(params, s)
    assert (y.xe, y.ye) == (e0.xe, e0.ye) and y.theta_e == pytest.approx(1.05, abs=1e-12)
    assert abs(complex(y.xb, y.yb) - complex(0.03, -0.02) * cmath.exp(0.5j * y.theta_e)) < 1e-14
