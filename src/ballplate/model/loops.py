"""The time-state controller's orientation loops (orientation_mode tilt, attitude; beyond the paper).

Once stopped at the goal, the controller measures the ball's orientation (the mean of
orientation_samples readings at rest), and while it is farther than orientation_tol (deg) from
q_goal flies a loop of the ball with theta_e held still (attitude.py plans it), then measures
again. The functions here read and change the controller's state (contract.ControllerState);
timestate.py calls them. Lengths m, angles rad (errors in deg), times s.
"""

from __future__ import annotations

import math

from . import attitude, linalg, orientation
from .contract import (
    LOOP,
    ControllerParams,
    ControllerState,
    InputWatch,
    LoopFlight,
    LoopStart,
    Measurement,
    OrientationMode,
)
from .pantograph import Pose, forward, inverse, joint_speeds

TRACK_GAIN = 0.25  # of the ball's measured distance from its planned path, per step, in a loop
STALE_ROLL = 1.0  # rad: the ball rolled this far with orientation inputs that never changed: not its measurement


def measured(y: Measurement) -> tuple[tuple[float, float, float, float], float]:
    """The orientation on the inputs ball_qw..ball_qz (body to world, scalar first) and its norm."""
    q = (y.ball_qw, y.ball_qx, y.ball_qy, y.ball_qz)
    return q, math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def is_rotation(norm: float) -> bool:
    """Whether orientation inputs of this norm are taken as a rotation (within 0.5 to 1.5): an
    importer's zeros, or inputs not connected, are not."""
    return 0.5 <= norm <= 1.5


def errors(p: ControllerParams, y: Measurement) -> tuple[float, float]:
    """Orientation and tilt error (deg) of the measured orientation from q_goal; NaN when the
    inputs are no rotation (|q| not within 0.5 to 1.5: an importer's zeros, not connected)."""
    q, n = measured(y)
    if not is_rotation(n):
        return math.nan, math.nan
    q = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
    goal = p.q_goal
    return math.degrees(orientation.angle_between(q, goal)), math.degrees(orientation.tilt_between(q, goal))


def watch(p: ControllerParams, w: InputWatch, y: Measurement) -> None:
    """Until the orientation inputs first change: how far the ball has rolled (rad) since the
    first sample. Rolling without slipping on the floor turns the ball by |centre path| / r."""
    q, centre = (y.ball_qw, y.ball_qx, y.ball_qy, y.ball_qz), (y.xe + y.xb, y.ye + y.yb)
    if w.q_first is None:
        w.q_first, w.centre_prev = q, centre
        return
    w.q_moved = q != w.q_first
    w.rolled += math.hypot(centre[0] - w.centre_prev[0], centre[1] - w.centre_prev[1]) / p.ball_radius
    w.centre_prev = centre


def check_live(p: ControllerParams, w: InputWatch) -> None:
    """Refuse orientation inputs that cannot be a measurement of this ball: unchanged since the
    first sample (not connected: still at their start values) while it rolled over STALE_ROLL."""
    if not w.q_moved and w.rolled > STALE_ROLL:
        raise ValueError(
            f"inputs ball_qw..ball_qz = {w.q_first!r} have not changed since the first step, though the ball "
            f"has rolled {w.rolled:.3g} rad since (its centre {w.rolled * p.ball_radius:.3g} m): "
            "not a measurement of this ball (not connected, or delayed longer than the run so far); connect "
            "them to the plant's ball_q*_sensed (or ball_q*), or use orientation_mode 0"
        )


def averaged(p: ControllerParams, st: LoopFlight, y: Measurement) -> tuple | None:
    """The mean (normalised, signs aligned) of the last orientation_samples readings at rest once
    that many are in, else None. A reading that is no rotation is refused."""
    n = p.orientation_samples
    q, norm = measured(y)
    if not is_rotation(norm):
        raise ValueError(
            f"inputs ball_qw..ball_qz = {q!r}: not a rotation (|q| = {norm:.3g}, must be within "
            "0.5 to 1.5); connect them to the plant's ball_q*_sensed (or ball_q*)"
        )
    if n == 1:
        return q
    sign = 1.0 if st.q_count == 0 or linalg.dot(st.q_sum, q) >= 0.0 else -1.0
    st.q_sum, st.q_count = tuple(a + sign * b for a, b in zip(st.q_sum, q)), st.q_count + 1
    if st.q_count < n:
        return None
    mean = orientation.normalised(st.q_sum)
    st.q_sum, st.q_count = (0.0, 0.0, 0.0, 0.0), 0
    return mean


def error(p: ControllerParams, q: tuple) -> float:
    """The error (deg) that orientation_mode controls: of the whole orientation, or of the tilt."""
    q, goal = orientation.normalised(q), p.q_goal
    if p.orientation_mode == OrientationMode.TILT:
        return math.degrees(orientation.tilt_between(q, goal))
    return math.degrees(orientation.angle_between(q, goal))


def start(p: ControllerParams, st: ControllerState, y: Measurement, q: tuple, h: float) -> bool:
    """Plan the loop that turns the ball from the orientation q towards the goal from here and
    start it (phase LOOP); past max_restarts, hold still instead. False when there is nothing to fly."""
    if st.budget.exhausted(p):
        st.budget.holding = True
        return False
    choice = attitude.plan(
        orientation.rotation_to(q, p.q_goal, tilt_only=p.orientation_mode != OrientationMode.ATTITUDE),
        p.ball_radius,
        p.geometry,
        p.limits,
        (y.xe, y.ye),
        (y.xb, y.yb),
        y.theta_e,
        p.loop_speed,
        h,
    )
    if choice is None:
        return False
    st.budget.excursions, st.phase = st.budget.excursions + 1, LOOP
    flight = st.loop
    flight.loops, flight.time, flight.loop = flight.loops + 1, 0.0, choice.loop
    flight.start = LoopStart(y.q1, y.q2, y.theta_e, y.xe + y.xb, y.ye + y.yb, y.xe, y.ye)
    return True


def fly(p: ControllerParams, st: ControllerState, y: Measurement, h: float, pose: Pose) -> tuple[float, float, float]:
    """The joint speeds (rad/s) of the loop's step from y (pose: its pantograph pose): the board
    centre to where the planned path puts the ball at the step's end (E moves by twice the ball,
    eq. 12-13 with theta_e still), corrected by TRACK_GAIN of the ball's measured distance from the
    path now; theta_e held; the last step returns the motors to where the loop started."""
    g, flight = p.geometry, st.loop
    loop = flight.loop
    q1_0, q2_0, theta_0, cx0, cy0, ex0, ey0 = flight.start
    t_next = flight.time + h
    last = t_next >= loop.duration - 0.5 * h
    if last:
        q1, q2 = q1_0, q2_0
    else:
        nx, ny = attitude.position(loop, flight.time)
        cx, cy = attitude.position(loop, t_next)
        off_x, off_y = cx0 + nx - (y.xe + y.xb), cy0 + ny - (y.ye + y.yb)
        q1, q2 = inverse(g, ex0 + 2.0 * (cx + TRACK_GAIN * off_x), ey0 + 2.0 * (cy + TRACK_GAIN * off_y))
        q1 = y.q1 + math.remainder(q1 - y.q1, 2.0 * math.pi)
        q2 = y.q2 + math.remainder(q2 - y.q2, 2.0 * math.pi)
    target = forward(g, q1, q2)
    for at in (pose, target):
        if at.margin <= p.margin_limit:
            joint_speeds(at, 0.0, 0.0, p.margin_limit)  # raises SingularityError, naming the pose
    q3_dot = (theta_0 - y.theta_e - (target.phi1 - pose.phi1)) / h  # theta_e = phi1 + q3 held
    flight.time = t_next
    if last:
        st.phase, flight.loop, flight.start = 0, None, None
    return (q1 - y.q1) / h, (q2 - y.q2) / h, q3_dot
