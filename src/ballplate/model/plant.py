"""The plant: pantograph, board and rolling ball under joint speeds held over a step (ZOH).

State: motor angles q1, q2, q3 (rad) and the ball centre relative to the board centre E in
world axes, xb, yb (m). Board pose (xe, ye, theta_e) follows from the angles (pantograph.py).

With the joint speeds constant over [0, h], the angles are exact (q(s) = q0 + q_dot s), and so
are E(s) and theta_e(s) = phi1(q(s)) + q3(s). The ball's equation (eq. 12-13), written with
z = xb + i yb and E_dot = xe_dot + i ye_dot,

    dz/ds = (i/2) theta_e_dot(s) z - E_dot(s)/2,

is linear in z and has the exact solution

    z(h) = exp(i (theta(h) - theta(0))/2) z0 - 1/2 int_0^h exp(i (theta(h) - theta(s))/2) E_dot(s) ds,

whose integral is evaluated by 3-point Gauss-Legendre quadrature (smooth integrand; steps longer
than MAX_SUBSTEP are split; the README gives the measured error).

The board is a square of half-width board_half_width centred on E. A step that starts with the
ball off the board is refused; a step during which it leaves the board raises BallLeftBoard,
which carries the state reached.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .pantograph import Geometry, KinematicsError, Pose, SingularityError, forward, inverse

# Gauss-Legendre nodes and weights on [0, 1], 3 points (exact for polynomials of degree 5)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(3)
GL_NODES = tuple(float(0.5 * (x + 1.0)) for x in _GL_X)
GL_WEIGHTS = tuple(float(0.5 * w) for w in _GL_W)
MAX_SUBSTEP = 0.005  # s: longer steps are split so the quadrature error stays below 1e-12 m


@dataclass(frozen=True)
class PlantParams:
    """Plant parameters: pantograph geometry, board half-width (m, square board centred on E),
    the singularity margin (1) below which a step is refused, and the largest joint speed a motor
    accepts (rad/s)."""

    geometry: Geometry = field(default_factory=Geometry)
    board_half_width: float = 0.15
    min_margin: float = 1e-3
    max_joint_speed: float = 50.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.board_half_width) and self.board_half_width > 0.0):
            raise ValueError(f"board_half_width = {self.board_half_width!r} m: must be finite and > 0")
        if not (math.isfinite(self.min_margin) and 0.0 <= self.min_margin < 1.0):
            raise ValueError(f"min_margin = {self.min_margin!r}: must be in [0, 1)")
        if not (math.isfinite(self.max_joint_speed) and self.max_joint_speed > 0.0):
            raise ValueError(f"max_joint_speed = {self.max_joint_speed!r} rad/s: must be finite and > 0")


@dataclass(frozen=True)
class InitialPose:
    """Where the plant starts: board centre E (m), board angle (rad), ball centre relative to E in
    world axes (m). The defaults are the nominal start of the paper case."""

    xe0: float = 0.10
    ye0: float = 0.28
    theta_e0: float = 0.0
    xb0: float = 0.03
    yb0: float = -0.02


class BallLeftBoard(KinematicsError):
    """The ball is not on the board (any more); `state` is the plant state reached."""

    def __init__(self, message: str, state: "PlantState") -> None:
        super().__init__(message)
        self.state = state


class PlantState(NamedTuple):
    """Plant state: motor angles (rad) and ball offset from E in world axes (m)."""

    q1: float
    q2: float
    q3: float
    xb: float
    yb: float


def initial_state(params: PlantParams, xe0: float, ye0: float, theta_e0: float, xb0: float, yb0: float) -> PlantState:
    """State with the board centre at (xe0, ye0) m, board angle theta_e0 rad, ball at (xb0, yb0) m from E.

    Raises KinematicsError for an unreachable pose and SingularityError for one within the margin.
    """
    for name, value in (("xe0", xe0), ("ye0", ye0), ("theta_e0", theta_e0), ("xb0", xb0), ("yb0", yb0)):
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value!r}: must be finite")
    q1, q2 = inverse(params.geometry, xe0, ye0)
    pose = forward(params.geometry, q1, q2)
    _check_margin(params, pose)
    return PlantState(q1, q2, theta_e0 - pose.phi1, xb0, yb0)  # theta_e = phi1 + q3


def _on_board(params: PlantParams, theta_e: float, xb: float, yb: float) -> bool:
    """Ball centre within the square board (its offset from E turned into board axes)."""
    c, s = math.cos(theta_e), math.sin(theta_e)
    w = params.board_half_width
    return abs(c * xb + s * yb) <= w and abs(-s * xb + c * yb) <= w


def _where(params: PlantParams, state: "PlantState") -> str:
    return (f"ball at ({state.xb:.4g}, {state.yb:.4g}) m from E, board half-width {params.board_half_width} m")


def _check_margin(params: PlantParams, pose: Pose) -> None:
    if pose.margin <= params.min_margin:
        raise SingularityError(
            f"pantograph singularity at E = ({pose.xe:.6g}, {pose.ye:.6g}) m: serial_1 = {pose.serial_1:.3g}, "
            f"serial_2 = {pose.serial_2:.3g}, parallel = {pose.parallel:.3g}, allowed > {params.min_margin:g}"
        )


def step(params: PlantParams, state: PlantState, q1_dot: float, q2_dot: float, q3_dot: float, h: float) -> PlantState:
    """State after h seconds with the joint speeds (rad/s) held constant.

    Raises KinematicsError / SingularityError (state not advanced) when the motion leaves the
    workspace or comes within the singularity margin, or the ball is off the board at the start;
    BallLeftBoard (with the state reached) when the ball leaves the board during the step;
    ValueError for a speed beyond max_joint_speed or a step that is not finite and > 0.
    """
    v_max = params.max_joint_speed
    if not (-v_max <= q1_dot <= v_max and -v_max <= q2_dot <= v_max and -v_max <= q3_dot <= v_max):
        name, value = next((n, v) for n, v in (("q1_dot", q1_dot), ("q2_dot", q2_dot), ("q3_dot", q3_dot))
                           if not -v_max <= v <= v_max)
        raise ValueError(f"{name} = {value!r} rad/s: must be within +/-{v_max:g} rad/s (max_joint_speed)")
    if not 0.0 < h < math.inf:
        raise ValueError(f"h = {h!r} s: must be finite and > 0")
    g = params.geometry
    pose0 = forward(g, state.q1, state.q2)
    if not _on_board(params, pose0.phi1 + state.q3, state.xb, state.yb):
        raise KinematicsError(f"the ball has left the board ({_where(params, state)})")
    if q1_dot == 0.0 and q2_dot == 0.0 and q3_dot == 0.0:
        return state  # nothing moves: board at rest, so the ball is too (eq. 12-13)
    n_sub = max(1, math.ceil(h / MAX_SUBSTEP - 1e-9))
    dt = h / n_sub
    q1, q2, q3 = state.q1, state.q2, state.q3
    z = complex(state.xb, state.yb)
    for _ in range(n_sub):
        theta0 = pose0.phi1 + q3
        integral = 0j
        for x, w in zip(GL_NODES, GL_WEIGHTS):
            s = x * dt
            p = forward(g, q1 + q1_dot * s, q2 + q2_dot * s)
            if p.margin <= params.min_margin:
                _check_margin(params, p)
            e_dot = complex(p.j11 * q1_dot + p.j12 * q2_dot, p.j21 * q1_dot + p.j22 * q2_dot)
            integral += w * cmath.exp(-0.5j * (p.phi1 + q3 + q3_dot * s - theta0)) * e_dot
        q1, q2, q3 = q1 + q1_dot * dt, q2 + q2_dot * dt, q3 + q3_dot * dt
        pose1 = forward(g, q1, q2)
        if pose1.margin <= params.min_margin:
            _check_margin(params, pose1)
        rot = cmath.exp(0.5j * (pose1.phi1 + q3 - theta0))
        z = rot * (z - 0.5 * dt * integral)
        pose0 = pose1
    reached = PlantState(q1, q2, q3, z.real, z.imag)
    if not _on_board(params, pose0.phi1 + q3, reached.xb, reached.yb):
        raise BallLeftBoard(f"the ball left the board during this step ({_where(params, reached)})", reached)
    return reached


class PlantOutputs(NamedTuple):
    """What the plant shows: angles (rad), board pose (m, rad), ball (m) and flags."""

    q1: float
    q2: float
    q3: float
    xe: float
    ye: float
    theta_e: float
    xb: float
    yb: float
    x_ball: float  # ball centre in world axes, m
    y_ball: float
    on_board: bool
    singularity_margin: float  # smallest singularity measure, 1


def outputs(params: PlantParams, state: PlantState) -> PlantOutputs:
    """Outputs of the plant in a given state."""
    pose = forward(params.geometry, state.q1, state.q2)
    theta_e = pose.phi1 + state.q3
    return PlantOutputs(
        state.q1, state.q2, state.q3,
        pose.xe, pose.ye, theta_e,
        state.xb, state.yb,
        pose.xe + state.xb, pose.ye + state.yb,
        _on_board(params, theta_e, state.xb, state.yb),
        pose.margin,
    )


# unit (None: not a Real) and meaning of each output (the plant FMU's outputs)
OUTPUT_DOC = {
    "q1": ("rad", "absolute angle of link 1 of Arm 1"),
    "q2": ("rad", "absolute angle of link 1 of Arm 2"),
    "q3": ("rad", "board angle relative to Arm 1's distal link"),
    "xe": ("m", "board centre E, x"),
    "ye": ("m", "board centre E, y"),
    "theta_e": ("rad", "board angle, phi1 + q3"),
    "xb": ("m", "ball centre relative to E, world x"),
    "yb": ("m", "ball centre relative to E, world y"),
    "x_ball": ("m", "ball centre, world x"),
    "y_ball": ("m", "ball centre, world y"),
    "on_board": (None, "ball centre within the board"),
    "singularity_margin": ("1", "smallest pantograph singularity measure (0 = singular)"),
}

__all__ = [
    "BallLeftBoard", "InitialPose", "KinematicsError", "OUTPUT_DOC", "PlantOutputs", "PlantParams", "PlantState",
    "SingularityError", "initial_state", "outputs", "step",
]
