"""Orientation manoeuvres: loops of the ball with the board angle held still (beyond the paper).

With theta_e held still the rig is the classical plate-ball system (eq. 12-13 with theta_e_dot = 0):
the ball's centre c moves at half the board's velocity, E_dot = 2 c_dot, and its offset from E at
-c_dot, so a closed path of the centre brings ball, board and theta_e back and changes only the
ball's orientation (holonomy). Rolling on the fixed floor, omega = e_z x c_dot / r (orientation.py)
and omega_z = 0, whatever the spin ratio.

Rotations in world axes, as rotation vectors (rad); r the ball radius (m):
- a straight leg by the horizontal vector d (m): (e_z x d) / r;
- n full circles of radius rho r, started with the unit tangent t and turning with sense sigma
  (+1 counter-clockwise): omega is constant in the frame that turns with the tangent, so exactly
  2 pi n (rho e_z x t - sigma e_z), an angle 2 pi n sqrt(1 + rho^2) (the same rotation as
  2 pi n (sqrt(1 + rho^2) - 1)) about an axis tilted atan(rho) from the vertical;
- a loop (approach A, leg L, circles C, back along L, back along A): A^-1 L^-1 C L A, the angle of
  C about the axis (L A)^-1 of C's.

So any rotation up to pi is one loop: rho from its angle, the leg along the horizontal part of its
axis (after the approach) by the angle between C's axis and it. `plan` lists such loops for the
variants (circle sense and side, approach, fraction of the rotation, turns), each timed with a
minimum-jerk profile per segment, and returns the fastest whose path keeps the limits of the
scheduled rule (schedule.keeps_limits). Lengths m, times s, angles rad.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from . import orientation
from .pantograph import Geometry
from .schedule import Limits, keeps_limits

STEPS_PER_TURN = 200  # a circle takes at least this many steps at its fastest (its ZOH error ~ (2 pi / n)^2)
PEAK = 1.875  # peak speed of the minimum-jerk profile over (length / duration)
APPROACHES = ((0.0, 0.0),) + tuple(
    (k * 0.015 * math.cos(a), k * 0.015 * math.sin(a))
    for k in (1, 2, 3)
    for a in (-0.5 * math.pi, -0.75 * math.pi, -0.25 * math.pi, 0.0, math.pi)
)
HEADINGS = tuple((math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)) for k in range(8))


class Loop(NamedTuple):
    """A closed path of the ball's centre relative to where it starts (world axes, m): out along the
    approach (ax, ay), then the leg (lx, ly), `turns` full circles of radius `radius` started along
    the unit tangent (tx, ty) turning with `sense` (+1 counter-clockwise), back along the leg and the
    approach. Each straight piece and the circles are flown with a minimum-jerk profile over the
    durations (s) `times`, starting and ending at rest."""

    ax: float
    ay: float
    lx: float
    ly: float
    radius: float
    sense: float
    tx: float
    ty: float
    turns: float
    times: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def duration(self) -> float:
        """The loop's duration (s), its pieces' summed left to right."""
        total = 0.0
        for t in self.times:
            total += t
        return total


def leg_rotation(dx: float, dy: float, r: float) -> tuple[float, float, float]:
    """Rotation vector (rad) of a straight roll by (dx, dy) m: (e_z x d) / r."""
    return (-dy / r, dx / r, 0.0)


def circle_rotation(radius: float, sense: float, tx: float, ty: float, turns: float, r: float) -> tuple:
    """Rotation vector (rad) of `turns` full circles of the given radius (m) started along (tx, ty)
    with sense +1 (counter-clockwise) or -1: 2 pi n (rho e_z x t - sigma e_z), rho = radius / r."""
    k = 2.0 * math.pi * turns
    rho = radius / r
    return (-k * rho * ty, k * rho * tx, -k * sense)


def loop_rotation(loop: Loop, r: float) -> orientation.Quaternion:
    """The rotation (world axes) a loop turns the ball by, exactly for a path flown as planned."""
    a = orientation.from_rotation_vector(*leg_rotation(loop.ax, loop.ay, r))
    leg = orientation.from_rotation_vector(*leg_rotation(loop.lx, loop.ly, r))
    c = orientation.from_rotation_vector(*circle_rotation(loop.radius, loop.sense, loop.tx, loop.ty, loop.turns, r))
    m = orientation.multiply(leg, a)
    return orientation.multiply(orientation.conjugate(m), orientation.multiply(c, m))


def _profile(u: float) -> float:
    """Minimum-jerk progress over a segment, 0 at u = 0 and 1 at u = 1, at rest at both ends."""
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def _segments(loop: Loop) -> list:
    """(duration, kind, data) per piece: ("line", start, displacement) or ("arc", centre, start angle, sweep)."""
    a, leg = (loop.ax, loop.ay), (loop.lx, loop.ly)
    corner = (a[0] + leg[0], a[1] + leg[1])
    nx, ny = -loop.ty * loop.sense, loop.tx * loop.sense  # from the circle start towards its centre
    centre = (corner[0] + loop.radius * nx, corner[1] + loop.radius * ny)
    start_angle = math.atan2(-ny, -nx)
    sweep = loop.sense * 2.0 * math.pi * loop.turns
    t = loop.times
    return [
        (t[0], "line", (0.0, 0.0), a),
        (t[1], "line", a, leg),
        (t[2], "arc", centre, start_angle, sweep),
        (t[3], "line", corner, (-leg[0], -leg[1])),
        (t[4], "line", a, (-a[0], -a[1])),
    ]


def position(loop: Loop, t: float) -> tuple[float, float]:
    """Where the loop puts the ball's centre (m, relative to its start) t s after the loop began."""
    for duration, kind, *data in _segments(loop):
        if t < duration:
            u = float(_profile(t / duration))
            if kind == "line":
                (sx, sy), (dx, dy) = data
                return sx + u * dx, sy + u * dy
            (cx, cy), phi, sweep = data
            ang = phi + u * sweep
            return cx + loop.radius * math.cos(ang), cy + loop.radius * math.sin(ang)
        t -= duration
    return 0.0, 0.0


def sampled(loop: Loop, h: float) -> list[tuple[float, float]]:
    """The planned ball positions (m, relative to the start) at every step k h, k = 0 .. end."""
    points = [(0.0, 0.0)]
    for duration, kind, *data in _segments(loop):
        n = int(round(duration / h))
        progress = [_profile(k / n) for k in range(1, n + 1)]
        if kind == "line":
            (sx, sy), (dx, dy) = data
            points.extend((sx + u * dx, sy + u * dy) for u in progress)
        else:
            (cx, cy), phi, sweep = data
            for u in progress:
                ang = phi + u * sweep
                points.append((cx + loop.radius * math.cos(ang), cy + loop.radius * math.sin(ang)))
    return points


def _timed(loop: Loop, speed: float, h: float) -> Loop:
    """The loop with each piece's duration: a whole number of steps h, peak speed at most `speed`
    (m/s, of the ball centre) and, on the circles, at least STEPS_PER_TURN steps per turn."""
    arc = 2.0 * math.pi * loop.radius
    lengths = (
        math.hypot(loop.ax, loop.ay),
        math.hypot(loop.lx, loop.ly),
        arc * loop.turns,
        math.hypot(loop.lx, loop.ly),
        math.hypot(loop.ax, loop.ay),
    )
    arc_speed = min(speed, arc / (STEPS_PER_TURN * h))
    times = tuple(
        math.ceil(PEAK * length / (arc_speed if i == 2 else speed) / h - 1e-9) * h if length > 0 else 0.0
        for i, length in enumerate(lengths)
    )
    return loop._replace(times=times)


def _rho(angle: float, turns: int) -> float:
    """rho of `turns` circles that turn the ball by `angle` (rad, in [0, 2 pi)):
    2 pi n sqrt(1 + rho^2) = 2 pi n + angle."""
    return math.sqrt((1.0 + angle / (2.0 * math.pi * turns)) ** 2 - 1.0)


def candidates(rotation: tuple[float, float, float], r: float, speed: float, h: float) -> list[Loop]:
    """Loops that turn the ball by `rotation` (world rotation vector, rad, |rotation| <= pi) or by a
    part of it (1/2, 1/3: the rest is for the next loop), fastest first."""
    theta = math.sqrt(rotation[0] * rotation[0] + rotation[1] * rotation[1] + rotation[2] * rotation[2])
    if theta < 1e-12:
        return []
    m = tuple(c / theta for c in rotation)
    out = []
    for fraction in (1.0, 0.5, 1.0 / 3.0):
        for angle, axis_sign in ((fraction * theta, 1.0), (2.0 * math.pi - fraction * theta, -1.0)):
            for turns in (1, 2):
                rho = _rho(angle, turns)
                for ax, ay in APPROACHES:
                    # after the approach the rest must turn about A m: L^-1 C L = A R A^-1
                    a = orientation.from_rotation_vector(*leg_rotation(ax, ay, r))
                    mx, my, mz = orientation.rotate(a, tuple(axis_sign * c for c in m))
                    horizontal = math.hypot(mx, my)
                    headings = ((mx / horizontal, my / horizontal),) if horizontal > 1e-9 else HEADINGS
                    for ux, uy in headings:
                        phi_m = math.atan2(mx * ux + my * uy, mz)  # from e_z towards u
                        for sense in (1.0, -1.0):
                            for side in (1.0, -1.0):  # e_z x t = side u
                                phi_c = math.atan2(side * rho, -sense)  # C's axis, rho e_z x t - sigma e_z
                                turn = math.remainder(phi_c - phi_m, 2.0 * math.pi)  # the leg adds turn to phi
                                lx, ly = r * turn * ux, r * turn * uy
                                tx, ty = side * uy, -side * ux  # t = -side e_z x u
                                loop = Loop(ax, ay, lx, ly, rho * r, sense, tx, ty, float(turns))
                                out.append((fraction, _timed(loop, speed, h)))
    out.sort(key=lambda c: c[1].duration / c[0])
    return [loop for _, loop in out]


class Choice(NamedTuple):
    """The loop to fly, the smallest singularity margin on its path, whether it keeps the limits."""

    loop: Loop
    min_margin: float
    safe: bool


def check(loop: Loop, geometry: Geometry, limits: Limits, e0: tuple, z0: tuple, theta_e: float, h: float) -> Choice:
    """The loop's path (board centre from e0, ball offset from z0, m) against the limits: E moves by
    twice the ball's displacement, the ball's offset from E by minus it."""
    c = sampled(loop, h)
    e = [(e0[0] + 2.0 * x, e0[1] + 2.0 * y) for x, y in c]
    z = [(z0[0] - x, z0[1] - y) for x, y in c]
    v = [((b[0] - a[0]) / h, (b[1] - a[1]) / h) for a, b in zip(e, e[1:])] + [(0.0, 0.0)]
    cs, sn = math.cos(theta_e), math.sin(theta_e)
    bx, by = [cs * x + sn * y for x, y in z], [-sn * x + cs * y for x, y in z]
    smallest, safe = keeps_limits(geometry, limits, e, v, bx, by)
    return Choice(loop, smallest, safe)


def plan(
    rotation: tuple,
    r: float,
    geometry: Geometry,
    limits: Limits,
    e0: tuple,
    z0: tuple,
    theta_e: float,
    speed: float,
    h: float,
) -> Choice | None:
    """The fastest loop (per part of the rotation it does) that keeps the limits, else the one whose
    path keeps the largest singularity margin; None for no rotation."""
    options = candidates(rotation, r, speed, h)
    best = None
    for loop in options:
        choice = check(loop, geometry, limits, e0, z0, theta_e, h)
        if choice.safe:
            return choice
        if best is None or choice.min_margin > best.min_margin:
            best = choice
    return best


__all__ = [
    "Choice",
    "Loop",
    "candidates",
    "check",
    "circle_rotation",
    "leg_rotation",
    "loop_rotation",
    "plan",
    "position",
    "sampled",
]
