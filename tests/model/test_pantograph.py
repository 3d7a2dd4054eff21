"""Five-bar pantograph kinematics (Sec. 4.1, eq. 22-27)."""

import math

import numpy as np
import pytest

from ballplate.model.pantograph import Geometry, KinematicsError, SingularityError, forward, inverse, joint_speeds

G = Geometry()


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def workspace_points(n, seed=3):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-0.12, 0.12), rng.uniform(0.22, 0.45)) for _ in range(n)]


def test_inverse_then_forward_returns_the_board_centre():
    for xe, ye in workspace_points(100):
        p = forward(G, *inverse(G, xe, ye))
        assert abs(p.xe - xe) < 1e-13 and abs(p.ye - ye) < 1e-13


def test_every_link_has_length_l_and_elbows_point_out():
    for xe, ye in workspace_points(50):
        q1, q2 = inverse(G, xe, ye)
        a1 = G.l * np.array([math.cos(q1), math.sin(q1)])
        a2 = np.array([G.d, 0.0]) + G.l * np.array([math.cos(q2), math.sin(q2)])
        e = np.array([xe, ye])
        assert abs(np.linalg.norm(e - a1) - G.l) < 1e-13
        assert abs(np.linalg.norm(e - a2) - G.l) < 1e-13
        assert cross(e, a1) > 0  # Arm 1's elbow left of O1 -> E
        assert cross(e - [G.d, 0], a2 - [G.d, 0]) < 0  # Arm 2's elbow right of O2 -> E


def test_jacobian_and_phi1_gradient_match_finite_differences():
    dq = 1e-7
    for xe, ye in workspace_points(30):
        q1, q2 = inverse(G, xe, ye)
        p = forward(G, q1, q2)
        for col, (d1, d2) in enumerate(((dq, 0.0), (0.0, dq))):
            hi, lo = forward(G, q1 + d1, q2 + d2), forward(G, q1 - d1, q2 - d2)
            jx, jy = (hi.xe - lo.xe) / (2 * dq), (hi.ye - lo.ye) / (2 * dq)
            dphi = (hi.phi1 - lo.phi1) / (2 * dq)
            assert abs(jx - (p.j11, p.j12)[col]) < 1e-7
            assert abs(jy - (p.j21, p.j22)[col]) < 1e-7
            assert abs(dphi - (p.dphi1_dq1, p.dphi1_dq2)[col]) < 1e-7


def test_joint_speeds_invert_the_jacobian():
    p = forward(G, *inverse(G, 0.05, 0.3))
    q1_dot, q2_dot = joint_speeds(p, 0.3, -0.2)
    assert abs(p.j11 * q1_dot + p.j12 * q2_dot - 0.3) < 1e-14
    assert abs(p.j21 * q1_dot + p.j22 * q2_dot + 0.2) < 1e-14


def test_paper_eq_25_holds_for_d_zero_only():
    """theta_e = phi1 + q3 is exact; eq. 25 (theta_e = q2 + q3) needs phi1 == q2, true for d = 0."""
    g0 = Geometry(d=0.0)
    for xe, ye in workspace_points(20):
        p = forward(g0, *inverse(g0, xe, ye))
        q2 = inverse(g0, xe, ye)[1]
        assert abs(p.phi1 - q2) < 1e-12
    q1, q2 = inverse(G, 0.0, 0.35)
    assert abs(forward(G, q1, q2).phi1 - q2) > math.radians(5)


def test_unreachable_board_centre_is_a_clear_error():
    with pytest.raises(KinematicsError, match="out of reach"):
        inverse(G, 0.0, 0.6)


def test_distal_links_that_cannot_meet_are_a_clear_error():
    with pytest.raises(KinematicsError, match="cannot meet"):
        forward(G, math.pi, 0.0)


def test_stretched_arm_has_zero_serial_measure_and_refuses_motion():
    # E straight above O1 at distance 2 l * 0.99999: Arm 1 almost stretched
    xe, ye = 0.0, 2 * G.l * 0.99999
    with pytest.raises(KinematicsError):
        inverse(G, xe, ye)  # out of reach of Arm 2 (rooted at d)
    g0 = Geometry(d=0.0)
    p = forward(g0, *inverse(g0, xe, ye))
    assert p.serial_1 < 0.01 and p.serial_2 < 0.01
    with pytest.raises(SingularityError, match="singularity"):
        joint_speeds(p, 0.1, 0.0, 0.02)


def test_margins_are_near_one_at_the_goal():
    p = forward(G, *inverse(G, 0.0, 0.35))
    assert p.margin > 0.99


@pytest.mark.parametrize("kwargs", [dict(l=0.0), dict(l=-1.0), dict(d=-0.01), dict(d=0.476), dict(l=math.nan)])
def test_bad_geometry_is_rejected(kwargs):
    with pytest.raises(ValueError):
        Geometry(**kwargs)
