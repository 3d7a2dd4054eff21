"""Rolling kinematics of a ball held between a fixed floor and a moving board (eq. 12-14).

(xb, yb) is the ball centre relative to the board's rotation centre E, in world axes, m.
The board moves in its plane with velocity (xe_dot, ye_dot) m/s of E and angular velocity
theta_e_dot rad/s.

Derivation: the ball rolls without slipping on the fixed floor (contact point at rest) and on
the board (contact point moves with the board). The ball's centre is midway between the two
contacts, so it moves at half the velocity of the board point above it,

    v_ball = 1/2 v_board(r),  v_board(r) = (xe_dot, ye_dot) + theta_e_dot * ez x (xb, yb),

and relative to E:  d(xb, yb)/dt = v_ball - (xe_dot, ye_dot), which is eq. 12-13.
The ball radius drops out; the ball's spin about the vertical is not fixed by the constraints.
"""

from __future__ import annotations

import numpy as np


def ball_velocity(
    xb: float, yb: float, xe_dot: float, ye_dot: float, theta_e_dot: float, ratio: float = 0.5
) -> tuple[float, float]:
    """Ball-centre velocity relative to E in world axes, m/s (eq. 12-13); `ratio` is the ball centre's
    velocity over the board's at the contact (1/2 without slip; other values model slip)."""
    return (
        -ratio * yb * theta_e_dot - (1.0 - ratio) * xe_dot,  # eq. 12
        ratio * xb * theta_e_dot - (1.0 - ratio) * ye_dot,  # eq. 13
    )


def input_matrix(chi: np.ndarray) -> np.ndarray:
    """P(chi) of eq. 14 (5 x 3): d chi/dt = P(chi) u, u = (xe_dot, ye_dot, theta_e_dot)."""
    return np.array(
        [
            [-0.5, 0.0, -0.5 * chi[1]],
            [0.0, -0.5, 0.5 * chi[0]],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ]
    )


def chi_dot(chi: np.ndarray, u: np.ndarray) -> np.ndarray:
    """State equation eq. 14: d chi/dt for chi = (xb, yb, xe - xg, ye - yg, theta_e) and input u."""
    return input_matrix(chi) @ u
