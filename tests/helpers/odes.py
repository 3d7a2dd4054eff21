"""Tight-tolerance continuous-time references for the plant (independent of its ZOH solution).

State (q1, q2, q3, xb, yb, qw, qx, qy, qz, w1, w2, w3): the plant state's fields but the rolled
angle; the orientation by dq/dt = 1/2 omega (x) q with omega from orientation.py's contact
assumptions, the motor speeds by w_dot = (u - w) / motor_lag.

The default reference is the paper's rig with its constants written here (PAPER), not the plant's
defaults: a wrong default of the plant (the rolling ratio 1/2 of eq. 12-13, a link length) then
shows in every comparison with it.
"""

import numpy as np
from scipy.integrate import solve_ivp

from ballplate.model.pantograph import Geometry, forward
from ballplate.model.plant import PlantParams
from ballplate.model.rolling import ball_velocity

# the paper's rig, Sec. 5: l = 0.238 m, d = 0.05 m; no slip (the ball centre at half the board's
# velocity at the contact, eq. 12-13); a 2 cm ball; ideal motors
PAPER = PlantParams(geometry=Geometry(l=0.238, d=0.05), rolling_ratio=0.5, ball_radius=0.02, motor_lag=0.0)


def continuous_rhs(qdot, params: PlantParams = PAPER):
    """Five-bar, rolling, orientation and motor equations with the commanded joint speeds held."""
    lag, rho, r = params.motor_lag, params.rolling_ratio, params.ball_radius

    def rhs(t, s):
        w = s[9:12] if lag > 0 else qdot
        p = forward(params.geometry, s[0], s[1])
        xe_dot = p.j11 * w[0] + p.j12 * w[1]
        ye_dot = p.j21 * w[0] + p.j22 * w[1]
        theta_dot = p.dphi1_dq1 * w[0] + p.dphi1_dq2 * w[1] + w[2]
        dxb, dyb = ball_velocity(s[3], s[4], xe_dot, ye_dot, theta_dot, rho)
        ox, oy, oz = -(ye_dot + dyb) / r, (xe_dot + dxb) / r, theta_dot / 2  # world omega
        qw, qx, qy, qz = s[5:9]
        dq = 0.5 * np.array(
            [
                -ox * qx - oy * qy - oz * qz,
                ox * qw + oy * qz - oz * qy,
                oy * qw + oz * qx - ox * qz,
                oz * qw + ox * qy - oy * qx,
            ]
        )
        dw = (np.asarray(qdot) - w) / lag if lag > 0 else np.zeros(3)
        return [*w, dxb, dyb, *dq, *dw]

    return rhs


def tight_reference(state, qdot, t_end, params: PlantParams = PAPER):
    """(q1, q2, q3, xb, yb, qw, qx, qy, qz, w1, w2, w3) after t_end s with the joint speeds held, rtol 1e-13."""
    s0 = [*state[:9], *state[10:13]]
    sol = solve_ivp(continuous_rhs(qdot, params), (0, t_end), s0, rtol=1e-13, atol=1e-15, method="DOP853")
    return sol.y[:, -1]
