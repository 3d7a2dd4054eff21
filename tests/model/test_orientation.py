"""Ball orientation: unit quaternion, angular velocity from the contacts, exact rolls, spin assumption."""

import math

import numpy as np
import pytest

from ballplate.model import orientation, plant, reference
from ballplate.model.pantograph import forward, inverse
from ballplate.model.plant import PlantParams
from helpers.odes import tight_reference

P = PlantParams()


@pytest.fixture(scope="module")
def paper_run():
    return reference.run(t_stop=12.0).trajectory


def quaternions(tr):
    return np.column_stack([tr["ball_qw"], tr["ball_qx"], tr["ball_qy"], tr["ball_qz"]])


def test_the_orientation_starts_at_identity_and_stays_a_unit_quaternion(paper_run):
    q = quaternions(paper_run)
    assert tuple(q[0]) == orientation.IDENTITY
    assert np.abs(np.linalg.norm(q, axis=1) - 1.0).max() <= 1e-12


def test_the_ball_turns_as_its_centre_path_says(paper_run):
    # rotation vector between consecutive samples, divided by h, against (-v_y, v_x)/r and theta_e_dot/2
    tr, h, r = paper_run, 1e-3, P.ball_radius
    q = quaternions(tr)
    moving = np.nonzero(tr["phase"][:-1] != 0)[0]
    rel = [orientation.multiply(q[k + 1], (q[k][0], -q[k][1], -q[k][2], -q[k][3])) for k in moving]
    rotvec = np.array(
        [
            2.0
            * math.atan2(math.sqrt(x * x + y * y + z * z), w)
            * np.array([x, y, z])
            / max(math.sqrt(x * x + y * y + z * z), 1e-300)
            for w, x, y, z in rel
        ]
    )
    vx, vy = np.diff(tr["x_ball"])[moving] / h, np.diff(tr["y_ball"])[moving] / h
    expected = np.column_stack([-vy / r, vx / r, np.diff(tr["theta_e"])[moving] / (2 * h)])
    assert len(moving) > 5000
    # the rotation vector of a step differs from the integral of omega by the commutator term,
    # O(h^3 |omega| |omega_dot|)
    assert np.abs(rotvec / h - expected).max() <= 3e-6 * np.abs(expected).max()  # 8.8e-7 measured


def test_one_step_matches_an_independent_ode_solution_of_the_orientation():
    rng = np.random.default_rng(11)
    for _ in range(5):
        s0 = plant.initial_state(
            P,
            xe0=rng.uniform(-0.1, 0.1),
            ye0=rng.uniform(0.25, 0.45),
            theta_e0=rng.uniform(-1, 1),
            xb0=rng.uniform(-0.05, 0.05),
            yb0=rng.uniform(-0.05, 0.05),
        )
        qdot = rng.uniform(-3, 3, size=3)
        s = s0
        for _ in range(100):
            s = plant.step(P, s, *qdot, 1e-3)
        ref = tight_reference(s0, qdot, 0.1)
        np.testing.assert_allclose([s.qw, s.qx, s.qy, s.qz], ref[5:9], rtol=0, atol=1e-9)


def test_a_straight_roll_by_two_pi_r_turns_the_ball_by_exactly_one_revolution():
    r, n = 0.02, 1000
    q, angle = orientation.IDENTITY, 0.0
    for _ in range(n):  # the centre moves along x, so the ball turns about +y
        rotation = orientation.integral_of_omega(2 * math.pi * r / n, 0.0, 0.0, r)
        q = orientation.advance(q, rotation)
        angle += math.hypot(*rotation)
    assert np.allclose(q, (-1.0, 0.0, 0.0, 0.0), rtol=0, atol=1e-12)  # 2 pi: the other cover of the identity
    assert abs(angle - 2 * math.pi) <= 1e-12
    half = orientation.IDENTITY
    for _ in range(n // 2):
        half = orientation.advance(half, orientation.integral_of_omega(2 * math.pi * r / n, 0.0, 0.0, r))
    assert np.allclose(orientation.rotate(half, (0.0, 0.0, 1.0)), (0.0, 0.0, -1.0), atol=1e-12)  # top now at the bottom


def test_the_ball_at_the_board_centre_spins_at_half_the_board_rate():
    # contact assumption: equal drilling friction at floor and board, so omega_z = theta_e_dot / 2
    s = plant.initial_state(P, xe0=0.0, ye0=0.35, theta_e0=0.0, xb0=0.0, yb0=0.0)
    for _ in range(500):
        s = plant.step(P, s, 0.0, 0.0, 2.0, 1e-3)  # only Motor 3: the board turns about the ball
    turn = 2.0 * 0.5  # rad of board angle
    assert (s.xb, s.yb) == (0.0, 0.0)
    np.testing.assert_allclose([s.qw, s.qx, s.qy, s.qz], [math.cos(turn / 4), 0, 0, math.sin(turn / 4)], atol=1e-12)
    assert abs(s.ball_angle - turn / 2) <= 1e-12


def test_the_rolled_angle_grows_with_the_path_of_the_centre(paper_run):
    tr = paper_run
    path = np.sum(np.hypot(np.diff(tr["x_ball"]), np.diff(tr["y_ball"])))  # chords: a lower bound
    angle = tr["ball_angle"][-1]
    assert angle >= path / P.ball_radius * (1 - 1e-6)
    assert np.all(np.diff(tr["ball_angle"]) >= 0)


def test_a_predictor_step_without_attitude_leaves_the_orientation_alone():
    s0 = plant.initial_state(P, xe0=0.1, ye0=0.28, theta_e0=0.0, xb0=0.03, yb0=-0.02)
    a, b = plant.step(P, s0, 1.0, -0.5, 2.0, 1e-3), plant.step(P, s0, 1.0, -0.5, 2.0, 1e-3, attitude=False)
    assert a[:5] == b[:5] and (b.qw, b.ball_angle) == (1.0, 0.0) and a.qw != 1.0


def test_the_plants_written_out_magnus_step_is_the_orientation_modules_formulas():
    rng = np.random.default_rng(4)
    g = P.geometry
    for _ in range(20):
        q1, q2 = inverse(g, rng.uniform(-0.1, 0.1), rng.uniform(0.25, 0.45))
        w, v = tuple(rng.uniform(-3, 3, 3)), tuple(rng.uniform(-3, 3, 3))
        p0, p1 = forward(g, q1, q2), forward(g, q1 + 0.001 * v[0], q2 + 0.001 * v[1])
        z0, z1 = complex(*rng.uniform(-0.05, 0.05, 2)), complex(*rng.uniform(-0.05, 0.05, 2))
        th0, th1, dt = 0.3, 0.302, 1e-3
        rates = [(complex(*rng.uniform(-0.5, 0.5, 2)), rng.uniform(-3, 3)) for _ in range(3)]
        quat = orientation.normalised(rng.normal(size=4))
        got, turned = plant._turn_ball(P, quat, 0.0, (p0, w, z0, th0), (p1, v, z1, th1), rates, dt)
        # the same step from orientation.py's functions
        rho, r = P.rolling_ratio, P.ball_radius

        def dz(p, s, z):
            return dt * (
                1j * rho * (p.dphi1_dq1 * s[0] + p.dphi1_dq2 * s[1] + s[2]) * z
                - (1 - rho) * complex(p.j11 * s[0] + p.j12 * s[1], p.j21 * s[0] + p.j22 * s[1])
            )

        omegas = []
        for (h00, h10, h01, h11), (e_dot, theta_dot) in zip(plant.HERMITE_AT_NODES, rates):
            vel = rho * (e_dot + 1j * theta_dot * (h00 * z0 + h10 * dz(p0, w, z0) + h01 * z1 + h11 * dz(p1, v, z1)))
            omegas.append(orientation.angular_velocity(vel.real, vel.imag, theta_dot, r))
        first = orientation.integral_of_omega(
            p1.xe - p0.xe + (z1 - z0).real, p1.ye - p0.ye + (z1 - z0).imag, th1 - th0, r
        )
        second = orientation.commutator_term(*omegas, dt)
        rotation = tuple(a + b for a, b in zip(first, second))
        np.testing.assert_allclose(got, orientation.advance(quat, rotation), rtol=0, atol=1e-15)
        assert turned == pytest.approx(math.hypot(*rotation), rel=1e-14)
