"""Tight-tolerance continuous-time references for the plant (independent of its ZOH solution)."""
from scipy.integrate import solve_ivp

from ballplate.model.pantograph import forward
from ballplate.model.plant import PlantParams
from ballplate.model.rolling import ball_velocity


def continuous_rhs(qdot, params: PlantParams = PlantParams()):
    """Five-bar + rolling equations, state (q1, q2, q3, xb, yb), joint speeds held."""

    def rhs(t, s):
        p = forward(params.geometry, s[0], s[1])
        xe_dot = p.j11 * qdot[0] + p.j12 * qdot[1]
        ye_dot = p.j21 * qdot[0] + p.j22 * qdot[1]
        theta_dot = p.dphi1_dq1 * qdot[0] + p.dphi1_dq2 * qdot[1] + qdot[2]
        return [*qdot, *ball_velocity(s[3], s[4], xe_dot, ye_dot, theta_dot)]

    return rhs


def tight_reference(state, qdot, t_end, params: PlantParams = PlantParams()):
    """(q1, q2, q3, xb, yb) after t_end s with the joint speeds held, rtol 1e-13."""
    sol = solve_ivp(continuous_rhs(qdot, params), (0, t_end), list(state), rtol=1e-13, atol=1e-15, method="DOP853")
    return sol.y[:, -1]
