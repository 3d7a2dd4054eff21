"""The plant: pantograph, board and rolling ball under joint speeds held over a step (ZOH).

State: motor angles q1, q2, q3 (rad), the ball centre relative to the board centre E in world
axes, xb, yb (m), the ball's orientation (orientation.py) and the joint speeds the motors deliver.
Board pose (xe, ye, theta_e) follows from the angles (pantograph.py).

With the joint speeds constant over [0, h], the angles are exact (q(s) = q0 + q_dot s; with a
motor lag T, q_dot(s) = u + (w0 - u) exp(-s/T), integrated exactly), and so are E(s) and
theta_e(s) = phi1(q(s)) + q3(s). The ball's equation (eq. 12-13), written with z = xb + i yb,
E_dot = xe_dot + i ye_dot and the rolling ratio rho (ball centre velocity = rho x board velocity
at the contact; 1/2 when neither contact slips),

    dz/ds = i rho theta_e_dot(s) z - (1 - rho) E_dot(s),

is linear in z and has the exact solution

    z(h) = exp(i rho (theta(h) - theta(0))) z0 - (1 - rho) int_0^h exp(i rho (theta(h) - theta(s))) E_dot(s) ds,

whose integral is evaluated by 3-point Gauss-Legendre quadrature (smooth integrand; steps longer
than MAX_SUBSTEP, or half the motor lag, are split; docs/model.md gives the measured error).

The board is a square of half-width board_half_width centred on E. A step that starts with the
ball off the board is refused; a step during which it leaves the board raises BallLeftBoard,
which carries the state reached.
"""

from __future__ import annotations

import cmath
import enum
import math
from dataclasses import dataclass
from typing import Annotated, NamedTuple

from . import orientation
from .declared import POSITIVE, UNIT, Array, Interval, OneOf, Signal, check, group, internal, signal_docs, var
from .pantograph import Geometry, KinematicsError, Pose, SingularityError, forward, inverse

# Gauss-Legendre nodes and weights on [0, 1], 3 points (exact for polynomials of degree 5): on
# [-1, 1] the nodes -sqrt(3/5), 0, sqrt(3/5) with weights 5/9, 8/9, 5/9. (numpy's leggauss(3) has
# the same nodes to the bit, and weights 5/9 one unit in the last place high.)
_GL_X, _GL_W = (-math.sqrt(0.6), 0.0, math.sqrt(0.6)), (5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0)
GL_NODES = tuple(0.5 * (x + 1.0) for x in _GL_X)
GL_WEIGHTS = tuple(0.5 * w for w in _GL_W)
MAX_SUBSTEP = 0.005  # s: longer steps are split so the quadrature error stays below 1e-12 m
# cubic Hermite basis (h00, h10, h01, h11) at the nodes: z(c dt) from z, dt dz/ds at both ends
HERMITE_AT_NODES = tuple(
    (2 * c**3 - 3 * c**2 + 1, c**3 - 2 * c**2 + c, -2 * c**3 + 3 * c**2, c**3 - c**2) for c in GL_NODES
)


class SpeedLimitMode(enum.IntEnum):
    """What happens to a joint speed beyond max_joint_speed (the Integer parameter speed_limit_mode)."""

    REFUSE = 0  # the step is refused
    SATURATE = 1  # the speed is clamped to the limit


@dataclass(frozen=True)
class PlantParams:
    """Plant parameters: pantograph geometry, board half-width (m, square board centred on E),
    the singularity margin (1) at or below which a step is refused, the largest joint speed a motor
    accepts (rad/s) and what happens to a faster command (`speed_limit_mode`: REFUSE the step or
    SATURATE the speed), the ball radius (m, for its orientation only), and
    two imperfections, ideal by default: `rolling_ratio` (1; ball centre velocity over the board
    velocity at the contact, 1/2 without slip, eq. 12-13) and `motor_lag` (s; time constant of a
    first-order lag from each commanded joint speed to the speed the motor delivers, 0: none)."""

    geometry: Geometry = group(Geometry)
    board_half_width: float = var(0.15, "m", "half-width of the square board centred on E", POSITIVE)
    margin_limit: float = internal(1e-3, "the controller keeps its own, larger margin", UNIT)
    max_joint_speed: float = var(
        50.0, "rad/s", "largest |q_dot| a motor accepts; a faster command is refused", POSITIVE
    )
    speed_limit_mode: SpeedLimitMode = var(
        SpeedLimitMode.REFUSE,
        None,
        "a joint speed beyond max_joint_speed: 0 refuses the step, 1 saturates the speed",
        OneOf.of(SpeedLimitMode),
    )
    ball_radius: float = var(0.02, "m", "ball radius (its orientation only)", POSITIVE)
    rolling_ratio: float = var(
        0.5,
        "1",
        "ball centre velocity over the board velocity at the contact (0.5: no slip)",
        Interval(0.0, 1.0, low_open=True),
    )
    motor_lag: float = var(
        0.0, "s", "time constant of each motor's first-order lag behind its commanded speed (0: none)", Interval(0, 10)
    )

    def __post_init__(self) -> None:
        check(self)


@dataclass(frozen=True)
class InitialPose:
    """Where the plant starts: board centre E (m), board angle (rad), ball centre relative to E in
    world axes (m). The defaults are the nominal start of the paper case."""

    xe0: float = var(0.10, "m", "initial board centre E, x")
    ye0: float = var(0.28, "m", "initial board centre E, y")
    theta_e0: float = var(0.0, "rad", "initial board angle")
    xb0: float = var(0.03, "m", "initial ball centre relative to E, world x")
    yb0: float = var(-0.02, "m", "initial ball centre relative to E, world y")


class BallLeftBoard(KinematicsError):
    """The ball is not on the board (any more); `state` is the plant state reached."""

    def __init__(self, message: str, state: PlantState) -> None:
        super().__init__(message)
        self.state = state


class PlantState(NamedTuple):
    """Plant state: motor angles (rad), ball offset from E in world axes (m), the ball's orientation
    (unit quaternion, body to world, scalar first) and the angle it has rolled through (rad), and the
    joint speeds the motors deliver (rad/s; the commanded ones unless motor_lag > 0)."""

    q1: float
    q2: float
    q3: float
    xb: float
    yb: float
    qw: float = 1.0
    qx: float = 0.0
    qy: float = 0.0
    qz: float = 0.0
    ball_angle: float = 0.0
    w1: float = 0.0
    w2: float = 0.0
    w3: float = 0.0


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


def _where(params: PlantParams, state: PlantState) -> str:
    return f"ball at ({state.xb:.4g}, {state.yb:.4g}) m from E, board half-width {params.board_half_width} m"


def _check_margin(params: PlantParams, pose: Pose) -> None:
    if pose.margin <= params.margin_limit:
        raise SingularityError(
            f"pantograph singularity at E = ({pose.xe:.6g}, {pose.ye:.6g}) m: serial_1 = {pose.serial_1:.3g}, "
            f"serial_2 = {pose.serial_2:.3g}, parallel = {pose.parallel:.3g}, allowed > {params.margin_limit:g}"
        )


def _applied(params: PlantParams, q1_dot: float, q2_dot: float, q3_dot: float) -> tuple[float, float, float]:
    """The joint speeds the motors are asked for (rad/s): refused beyond max_joint_speed, or clamped to it
    (speed_limit_mode SATURATE); a speed that is not a number is always refused."""
    v_max = params.max_joint_speed
    if -v_max <= q1_dot <= v_max and -v_max <= q2_dot <= v_max and -v_max <= q3_dot <= v_max:
        return q1_dot, q2_dot, q3_dot
    commanded = (("q1_dot", q1_dot), ("q2_dot", q2_dot), ("q3_dot", q3_dot))
    name, value = next((n, v) for n, v in commanded if not -v_max <= v <= v_max)
    if params.speed_limit_mode == SpeedLimitMode.REFUSE or any(math.isnan(v) for _, v in commanded):
        raise ValueError(
            f"{name} = {value!r} rad/s: must be within +/-{v_max:g} rad/s (max_joint_speed, "
            f"speed_limit_mode {params.speed_limit_mode.name.lower()!r})"
        )
    return tuple(min(max(v, -v_max), v_max) for _, v in commanded)


def _joint(w: float, u: float, lag: float, s: float) -> tuple[float, float]:
    """How far a joint turns (rad) in s seconds from speed w (rad/s) under the command u (rad/s), and its
    speed then: w -> u with time constant lag (s), exact; lag 0: the speed is u at once."""
    if lag == 0.0:
        return u * s, u
    decay = math.expm1(-s / lag)  # e^(-s/lag) - 1
    return u * s - (w - u) * lag * decay, u + (w - u) * (1.0 + decay)


def _motion(w: tuple, u: tuple, lag: float, dt: float) -> tuple[list, tuple]:
    """The joints over a sub-step of dt s from speeds w under the command u (rad/s): per Gauss node
    (weight, turned by a1, a2, a3 rad, speeds r1, r2, r3 rad/s), and (turned, speeds) at its end."""
    if lag == 0.0:  # written out: this is once per step of the paper case
        u1, u2, u3 = u
        s1, s2, s3 = GL_NODES[0] * dt, GL_NODES[1] * dt, GL_NODES[2] * dt
        return (
            [
                (GL_WEIGHTS[0], u1 * s1, u2 * s1, u3 * s1, u1, u2, u3),
                (GL_WEIGHTS[1], u1 * s2, u2 * s2, u3 * s2, u1, u2, u3),
                (GL_WEIGHTS[2], u1 * s3, u2 * s3, u3 * s3, u1, u2, u3),
            ],
            (u1 * dt, u2 * dt, u3 * dt, u1, u2, u3),
        )
    nodes = []
    for x, weight in zip(GL_NODES, GL_WEIGHTS):
        s = x * dt
        (a1, r1), (a2, r2), (a3, r3) = (
            _joint(w[0], u[0], lag, s),
            _joint(w[1], u[1], lag, s),
            _joint(w[2], u[2], lag, s),
        )
        nodes.append((weight, a1, a2, a3, r1, r2, r3))
    (a1, r1), (a2, r2), (a3, r3) = _joint(w[0], u[0], lag, dt), _joint(w[1], u[1], lag, dt), _joint(w[2], u[2], lag, dt)
    return nodes, (a1, a2, a3, r1, r2, r3)


def step(
    params: PlantParams, state: PlantState, q1_dot: float, q2_dot: float, q3_dot: float, h: float, attitude: bool = True
) -> PlantState:
    """State after h seconds with the joint speeds (rad/s) commanded constant.

    attitude=False leaves the ball's orientation as it is (for a predictor that needs only the position).
    Raises KinematicsError / SingularityError (state not advanced) when the motion leaves the
    workspace or comes within the singularity margin, or the ball is off the board at the start;
    BallLeftBoard (with the state reached) when the ball leaves the board during the step;
    ValueError for a refused speed (see speed_limit_mode) or a step that is not finite and > 0.
    """
    u = _applied(params, q1_dot, q2_dot, q3_dot)
    if not 0.0 < h < math.inf:
        raise ValueError(f"h = {h!r} s: must be finite and > 0")
    g, lag, rho, margin_limit = params.geometry, params.motor_lag, params.rolling_ratio, params.margin_limit
    pose0 = forward(g, state.q1, state.q2)
    if not _on_board(params, pose0.phi1 + state.q3, state.xb, state.yb):
        raise KinematicsError(f"the ball has left the board ({_where(params, state)})")
    w = u if lag == 0.0 else (state.w1, state.w2, state.w3)
    if u == (0.0, 0.0, 0.0) and w == (0.0, 0.0, 0.0):
        return state._replace(w1=0.0, w2=0.0, w3=0.0)  # nothing moves: board at rest, so the ball is too (eq. 12-13)
    substep = MAX_SUBSTEP if lag == 0.0 else min(MAX_SUBSTEP, 0.5 * lag)  # the lag's exponential is smooth on it
    n_sub = max(1, math.ceil(h / substep - 1e-9))
    dt = h / n_sub
    q1, q2, q3 = state.q1, state.q2, state.q3
    z = complex(state.xb, state.yb)
    quat, turned = (state.qw, state.qx, state.qy, state.qz), state.ball_angle
    motion = _motion(w, u, lag, dt) if lag == 0.0 else None  # the same on every sub-step without lag
    for _ in range(n_sub):
        nodes, (a1, a2, a3, w1n, w2n, w3n) = motion if motion is not None else _motion(w, u, lag, dt)
        theta0 = pose0.phi1 + q3
        integral = 0j
        rates = []
        for weight, b1, b2, b3, r1, r2, r3 in nodes:
            p = forward(g, q1 + b1, q2 + b2)
            if p.margin <= margin_limit:
                _check_margin(params, p)
            e_dot = complex(p.j11 * r1 + p.j12 * r2, p.j21 * r1 + p.j22 * r2)
            integral += weight * cmath.exp(complex(0.0, -rho * (p.phi1 + q3 + b3 - theta0))) * e_dot  # eq. 12-13
            if attitude:
                rates.append((e_dot, p.dphi1_dq1 * r1 + p.dphi1_dq2 * r2 + r3))
        q1n, q2n, q3n = q1 + a1, q2 + a2, q3 + a3
        pose1 = forward(g, q1n, q2n)
        if pose1.margin <= margin_limit:
            _check_margin(params, pose1)
        rot = cmath.exp(complex(0.0, rho * (pose1.phi1 + q3n - theta0)))
        z1 = rot * (z - (1.0 - rho) * dt * integral)
        w1 = (w1n, w2n, w3n)
        if attitude:
            quat, turned = _turn_ball(
                params, quat, turned, (pose0, w, z, theta0), (pose1, w1, z1, pose1.phi1 + q3n), rates, dt
            )
        q1, q2, q3, w, z, pose0 = q1n, q2n, q3n, w1, z1, pose1
    reached = PlantState(q1, q2, q3, z.real, z.imag, *quat, turned, *w)
    if not _on_board(params, pose0.phi1 + q3, reached.xb, reached.yb):
        raise BallLeftBoard(f"the ball left the board during this step ({_where(params, reached)})", reached)
    return reached


def _turn_ball(
    params: PlantParams, quat: tuple, turned: float, start: tuple, end: tuple, rates: list, dt: float
) -> tuple[tuple, float]:
    """The ball's orientation and rolled angle after a sub-step (orientation.py, written out in floats
    for speed): the integral of omega exactly (orientation.integral_of_omega), the commutator term
    (orientation.commutator_term) from omega (orientation.angular_velocity) at the nodes (rates:
    E_dot, theta_e_dot there), the ball offset there from the cubic Hermite interpolant of z (its
    error, O(dt^4), enters only the commutator)."""
    rho, r = params.rolling_ratio, params.ball_radius
    (pose0, (w1, w2, w3), z0, theta0), (pose1, (v1, v2, v3), z1, theta1) = start, end
    spin, slip = 1j * rho, 1.0 - rho
    dz0 = dt * (
        spin * (pose0.dphi1_dq1 * w1 + pose0.dphi1_dq2 * w2 + w3) * z0  # dt dz/ds at the ends (eq. 12-13)
        - slip * complex(pose0.j11 * w1 + pose0.j12 * w2, pose0.j21 * w1 + pose0.j22 * w2)
    )
    dz1 = dt * (
        spin * (pose1.dphi1_dq1 * v1 + pose1.dphi1_dq2 * v2 + v3) * z1
        - slip * complex(pose1.j11 * v1 + pose1.j12 * v2, pose1.j21 * v1 + pose1.j22 * v2)
    )
    (c1, c2, c3), ((e1, t1), (e2, t2), (e3, t3)) = HERMITE_AT_NODES, rates
    # ball centre velocity at the nodes (world axes, m/s); omega = (-v_y, v_x, theta_e_dot r / 2) / r
    u1 = rho * (e1 + 1j * t1 * (c1[0] * z0 + c1[1] * dz0 + c1[2] * z1 + c1[3] * dz1))
    u2 = rho * (e2 + 1j * t2 * (c2[0] * z0 + c2[1] * dz0 + c2[2] * z1 + c2[3] * dz1))
    u3 = rho * (e3 + 1j * t3 * (c3[0] * z0 + c3[1] * dz0 + c3[2] * z1 + c3[3] * dz1))
    ax, ay, az = (u1.imag - u3.imag) / r, (u3.real - u1.real) / r, 0.5 * (t3 - t1)  # omega_3 - omega_1
    bx, by, bz = -u2.imag / r, u2.real / r, 0.5 * t2  # omega_2
    k = dt * dt * orientation.COMMUTATOR_WEIGHT
    rx = (z0.imag - z1.imag + pose0.ye - pose1.ye) / r + k * (ay * bz - az * by)
    ry = (z1.real - z0.real + pose1.xe - pose0.xe) / r + k * (az * bx - ax * bz)
    rz = 0.5 * (theta1 - theta0) + k * (ax * by - ay * bx)
    return orientation.advance(quat, (rx, ry, rz)), turned + math.sqrt(rx * rx + ry * ry + rz * rz)


# -- Model Exchange: the state's time derivative and the events a solver must stop at -------------
# The continuous states, in this order, are the 13 fields of PlantState (rad, m, 1, rad, rad/s); the
# native FMU's Model Exchange interface names them by the outputs that show them (STATE_OUTPUTS).
STATE_OUTPUTS = (
    *("q1", "q2", "q3", "xb", "yb", "ball_qw", "ball_qx", "ball_qy", "ball_qz", "ball_angle"),
    *("q1_dot_motor", "q2_dot_motor", "q3_dot_motor"),
)
EVENT_INDICATORS = ("the ball within the board's edge", "the singularity margin above margin_limit")
QUATERNION_DRIFT = 1e-9  # |q|^2 - 1 beyond which a step event renormalises the orientation (1)


def derivatives(params: PlantParams, state: PlantState, q1_dot: float, q2_dot: float, q3_dot: float) -> PlantState:
    """d state / dt under the joint speeds (rad/s) held: each field's rate (rad/s, m/s, 1/s, rad/s, rad/s^2).

    The motor angles turn at the speed the motors deliver: the applied command (saturated or refused as
    a step would, speed_limit_mode) without a lag; with motor_lag T > 0 the motor speeds w are states,
    dw/dt = (u - w) / T, and the angles turn at w. With no lag w is not used and dw/dt = 0 (the FMU sets
    w to the applied command at each event). The ball: eq. 12-13 with the rolling ratio rho,
    d(xb, yb)/dt = rho theta_e_dot ez x (xb, yb) - (1 - rho) (xe_dot, ye_dot), the board's rates from
    the pantograph's Jacobian (eq. 23-24) and theta_e = phi1 + q3; its angular velocity
    (orientation.angular_velocity, world axes) from the centre's velocity (xe_dot + xb_dot, ...), and
    dq/dt = 1/2 omega (x) q (orientation.py: world axes, so omega multiplies from the left, as
    orientation.advance turns q); the rolled angle at |omega|. Raises ValueError for a refused speed,
    KinematicsError where the pose is out of reach; neither the board's edge nor the singularity margin
    is checked here (event_indicators says where they are crossed).
    """
    u1, u2, u3 = _applied(params, q1_dot, q2_dot, q3_dot)
    lag = params.motor_lag
    r1, r2, r3 = (u1, u2, u3) if lag == 0.0 else (state.w1, state.w2, state.w3)
    p = forward(params.geometry, state.q1, state.q2)
    xe_dot, ye_dot = p.j11 * r1 + p.j12 * r2, p.j21 * r1 + p.j22 * r2  # eq. 23-24
    theta_dot = p.dphi1_dq1 * r1 + p.dphi1_dq2 * r2 + r3
    rho = params.rolling_ratio
    xb_dot = -rho * state.yb * theta_dot - (1.0 - rho) * xe_dot  # eq. 12
    yb_dot = rho * state.xb * theta_dot - (1.0 - rho) * ye_dot  # eq. 13
    wx, wy, wz = orientation.angular_velocity(xe_dot + xb_dot, ye_dot + yb_dot, theta_dot, params.ball_radius)
    dq = orientation.multiply((0.0, wx, wy, wz), (state.qw, state.qx, state.qy, state.qz))
    if lag == 0.0:
        dw = (0.0, 0.0, 0.0)
    else:
        dw = ((u1 - state.w1) / lag, (u2 - state.w2) / lag, (u3 - state.w3) / lag)
    spin = math.sqrt(wx * wx + wy * wy + wz * wz)
    return PlantState(r1, r2, r3, xb_dot, yb_dot, 0.5 * dq.w, 0.5 * dq.x, 0.5 * dq.y, 0.5 * dq.z, spin, *dw)


def nominals(params: PlantParams) -> PlantState:
    """The states' typical magnitudes, for a solver's absolute tolerances: 1 rad, the board's half-width
    (m) for the ball's offset, 1 for the quaternion, 1 rad, 1 rad/s."""
    w = params.board_half_width
    return PlantState(1.0, 1.0, 1.0, w, w, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)


def event_indicators(params: PlantParams, state: PlantState) -> tuple[float, float]:
    """Two functions of the state (m, 1) that are >= 0 where a step may go on and change sign where it
    may not: the board's half-width less the ball's larger offset in board axes (what _on_board
    compares: < 0 off the board) and the singularity margin less margin_limit (<= 0 is refused).
    Raises KinematicsError where the pose is out of reach, ValueError for an infinite board angle."""
    pose = forward(params.geometry, state.q1, state.q2)
    theta_e = pose.phi1 + state.q3
    c, s = math.cos(theta_e), math.sin(theta_e)
    along, across = abs(c * state.xb + s * state.yb), abs(-s * state.xb + c * state.yb)
    return params.board_half_width - max(along, across), pose.margin - params.margin_limit


def check_state(params: PlantParams, state: PlantState) -> None:
    """Raises what a step from this state would refuse it for: KinematicsError with the ball off the
    board, SingularityError at or within the singularity margin (at an event, where an indicator
    changed sign)."""
    pose = forward(params.geometry, state.q1, state.q2)
    if not _on_board(params, pose.phi1 + state.q3, state.xb, state.yb):
        raise KinematicsError(f"the ball has left the board ({_where(params, state)})")
    _check_margin(params, pose)


def at_event(params: PlantParams, state: PlantState, q1_dot: float, q2_dot: float, q3_dot: float) -> PlantState:
    """The state after an event (a new held command, a step event): the orientation renormalised
    (orientation.normalised) and, with no motor lag, the motor speeds the applied command (rad/s), as
    a step leaves them. Raises ValueError for a refused speed."""
    u = _applied(params, q1_dot, q2_dot, q3_dot)
    q = orientation.normalised((state.qw, state.qx, state.qy, state.qz))
    w = u if params.motor_lag == 0.0 else (state.w1, state.w2, state.w3)
    return state._replace(qw=q.w, qx=q.x, qy=q.y, qz=q.z, w1=w[0], w2=w[1], w3=w[2])


class JointSpeeds(NamedTuple):
    """The plant's inputs: the joint speeds (rad/s) held over a step."""

    q1_dot: Annotated[float, Signal("rad/s", "Motor 1 speed (link 1 of Arm 1)")] = 0.0
    q2_dot: Annotated[float, Signal("rad/s", "Motor 2 speed (link 1 of Arm 2)")] = 0.0
    q3_dot: Annotated[float, Signal("rad/s", "Motor 3 speed (board relative to Arm 1's distal link)")] = 0.0


BALL_Q = Array("ball_q", "ball orientation quaternion (body to world axes, identity at the start)")
# the parameters an output's initial value is calculated from (the pose's, from the initial pose)
_POSE = ("l", "d", "xe0", "ye0")


class PlantOutputs(NamedTuple):
    """What the plant shows: angles (rad), board pose (m, rad), ball (m) and flags."""

    q1: Annotated[float, Signal("rad", "absolute angle of link 1 of Arm 1", initial=_POSE)]
    q2: Annotated[float, Signal("rad", "absolute angle of link 1 of Arm 2", initial=_POSE)]
    q3: Annotated[float, Signal("rad", "board angle relative to Arm 1's distal link", initial=(*_POSE, "theta_e0"))]
    xe: Annotated[float, Signal("m", "board centre E, x", initial=_POSE)]
    ye: Annotated[float, Signal("m", "board centre E, y", initial=_POSE)]
    theta_e: Annotated[float, Signal("rad", "board angle, phi1 + q3", initial=(*_POSE, "theta_e0"))]
    xb: Annotated[float, Signal("m", "ball centre relative to E, world x", initial=("xb0",))]
    yb: Annotated[float, Signal("m", "ball centre relative to E, world y", initial=("yb0",))]
    x_ball: Annotated[float, Signal("m", "ball centre, world x", initial=(*_POSE, "xb0"))]
    y_ball: Annotated[float, Signal("m", "ball centre, world y", initial=(*_POSE, "yb0"))]
    on_board: Annotated[
        bool,
        Signal(None, "ball centre within the board", initial=(*_POSE, "theta_e0", "xb0", "yb0", "board_half_width")),
    ]
    singularity_margin: Annotated[
        float, Signal("1", "smallest pantograph singularity measure (0 = singular)", initial=_POSE)
    ]
    ball_qw: Annotated[float, Signal("1", f"{BALL_Q.description}, w", BALL_Q)]
    ball_qx: Annotated[float, Signal("1", "ball orientation quaternion, x", BALL_Q)]
    ball_qy: Annotated[float, Signal("1", "ball orientation quaternion, y", BALL_Q)]
    ball_qz: Annotated[float, Signal("1", "ball orientation quaternion, z", BALL_Q)]
    ball_angle: Annotated[
        float, Signal("rad", "angle the ball has rolled through since the start (integral of |omega|)")
    ]
    q1_dot_motor: Annotated[
        float, Signal("rad/s", "speed Motor 1 delivers (the command after saturation and motor lag)")
    ]
    q2_dot_motor: Annotated[float, Signal("rad/s", "speed Motor 2 delivers")]
    q3_dot_motor: Annotated[float, Signal("rad/s", "speed Motor 3 delivers")]


def outputs(params: PlantParams, state: PlantState) -> PlantOutputs:
    """Outputs of the plant in a given state."""
    pose = forward(params.geometry, state.q1, state.q2)
    theta_e = pose.phi1 + state.q3
    return PlantOutputs(
        state.q1,
        state.q2,
        state.q3,
        pose.xe,
        pose.ye,
        theta_e,
        state.xb,
        state.yb,
        pose.xe + state.xb,
        pose.ye + state.yb,
        _on_board(params, theta_e, state.xb, state.yb),
        pose.margin,
        state.qw,
        state.qx,
        state.qy,
        state.qz,
        state.ball_angle,
        state.w1,
        state.w2,
        state.w3,
    )


OUTPUT_DOC = signal_docs(PlantOutputs)  # unit and description of each field

__all__ = [
    "BallLeftBoard",
    "InitialPose",
    "KinematicsError",
    "BALL_Q",
    "JointSpeeds",
    "OUTPUT_DOC",
    "PlantOutputs",
    "PlantParams",
    "PlantState",
    "SingularityError",
    "EVENT_INDICATORS",
    "QUATERNION_DRIFT",
    "STATE_OUTPUTS",
    "SpeedLimitMode",
    "at_event",
    "check_state",
    "derivatives",
    "event_indicators",
    "initial_state",
    "nominals",
    "outputs",
    "step",
]
