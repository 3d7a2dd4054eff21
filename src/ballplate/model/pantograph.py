"""Five-bar pantograph kinematics (Sec. 4.1, eq. 22-27). Lengths in m, angles in rad.

Geometry: Arm 1 is rooted at the origin O1 = (0, 0), Arm 2 at O2 = (d, 0). Every link has
length l. Motors 1 and 2 set the absolute angles q1, q2 of the proximal links; the elbows are

    A1 = l (cos q1, sin q1),    A2 = O2 + l (cos q2, sin q2).

The distal links meet at the board centre E. Motor 3 sits on Arm 1's distal link at E and turns
the board by q3 relative to that link, so the board angle is

    theta_e = phi1 + q3                                            (exact form of eq. 25)

with phi1 the absolute angle of Arm 1's distal link. The paper's eq. 25, theta_e = q2 + q3,
holds only when phi1 == q2, which is the case for d = 0 (the linkage is then a rhombus).

Working mode used throughout: elbows out (A1 left of the line O1->E, A2 right of O2->E) and, in
the forward kinematics, E above the elbows (left of the line A1->A2). At the paper's goal
(0, 0.35) this gives q1 = 132.67 deg, q2 = 56.10 deg, phi1 = 47.33 deg.

Singularity measures (dimensionless, 1 = best, 0 = singular):
    serial_1   = |sin(phi1 - q1)|   Arm 1 stretched or folded
    serial_2   = |sin(phi2 - q2)|   Arm 2 stretched or folded
    parallel   = |sin(phi2 - phi1)| distal links collinear
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

from .declared import NOT_NEGATIVE, POSITIVE, check, var


class KinematicsError(ValueError):
    """A pose the pantograph cannot reach or assemble."""


class SingularityError(KinematicsError):
    """A pose at (or within the guard margin of) a pantograph singularity."""


def d_below_two_l(g: Geometry) -> str | None:
    """The arms' roots closer than two links: else the linkage cannot close."""
    if g.d < 2.0 * g.l:
        return None
    return f"d = {g.d!r} m: must be finite, 0 <= d < 2 l = {2 * g.l} m"


@dataclass(frozen=True)
class Geometry:
    """Pantograph geometry: link length l (m) and distance between the arm roots d (m)."""

    l: float = var(0.238, "m", "length of every pantograph link", POSITIVE)
    d: float = var(0.05, "m", "distance between the roots of Arm 1 (at the origin) and Arm 2", NOT_NEGATIVE)

    RULES = (d_below_two_l,)  # rules across fields (declared.py)

    def __post_init__(self) -> None:
        check(self)


class Pose(NamedTuple):
    """Pantograph configuration for given motor angles q1, q2 (rad)."""

    xe: float  # board centre E, m
    ye: float
    phi1: float  # absolute angle of Arm 1's distal link, rad
    phi2: float  # absolute angle of Arm 2's distal link, rad
    # Jacobian J of eq. 23-24, (xe_dot, ye_dot) = J (q1_dot, q2_dot), row-major, m/rad
    j11: float
    j12: float
    j21: float
    j22: float
    # gradient of phi1 with respect to (q1, q2), 1
    dphi1_dq1: float
    dphi1_dq2: float
    serial_1: float
    serial_2: float
    parallel: float
    margin: float  # smallest of the three singularity measures, 1


def forward(geometry: Geometry, q1: float, q2: float) -> Pose:
    """Forward kinematics, Jacobian and singularity measures at motor angles q1, q2 (rad).

    Raises KinematicsError when the distal links cannot meet (elbows more than 2 l apart).
    The last few poses are cached: in a step the plant and the controller meet the same angles.
    """
    return _forward(geometry.l, geometry.d, q1, q2)


@lru_cache(maxsize=8)
def _forward(l: float, d: float, q1: float, q2: float) -> Pose:
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    a1x, a1y = l * c1, l * s1
    a2x, a2y = d + l * c2, l * s2
    dx, dy = a2x - a1x, a2y - a1y
    c_sq = dx * dx + dy * dy
    h_sq = l * l - 0.25 * c_sq
    if not h_sq > 0.0 or c_sq == 0.0:
        raise KinematicsError(
            f"q1 = {q1!r} rad, q2 = {q2!r} rad: the distal links cannot meet "
            f"(elbows {math.sqrt(c_sq) if math.isfinite(c_sq) else c_sq!r} m apart, allowed < 2 l = {2 * l} m and > 0)"
        )
    k = math.sqrt(h_sq / c_sq)
    # E = midpoint of the elbows + h * (A1->A2 turned by +90 deg) / |A1A2|
    xe = 0.5 * (a1x + a2x) - k * dy
    ye = 0.5 * (a1y + a2y) + k * dx
    u1x, u1y = (xe - a1x) / l, (ye - a1y) / l  # unit vector of distal link 1
    u2x, u2y = (xe - a2x) / l, (ye - a2y) / l  # unit vector of distal link 2
    # Closure: u_i . E_dot = u_i . A_i_dot = l sin(phi_i - q_i) q_i_dot
    g1 = u1y * c1 - u1x * s1  # sin(phi1 - q1)
    g2 = u2y * c2 - u2x * s2  # sin(phi2 - q2)
    det = u1x * u2y - u1y * u2x  # sin(phi2 - phi1)
    if det == 0.0:
        raise SingularityError(f"q1 = {q1!r} rad, q2 = {q2!r} rad: parallel singularity (distal links collinear)")
    # J = [u1; u2]^-1 diag(l g1, l g2)
    j11 = l * g1 * u2y / det
    j12 = -l * g2 * u1y / det
    j21 = -l * g1 * u2x / det
    j22 = l * g2 * u1x / det
    # phi1_dot = u1_perp . (E_dot - A1_dot) / l, u1_perp = (-u1y, u1x), A1_dot = l q1_dot (-s1, c1)
    dphi1_dq1 = (-u1y * j11 + u1x * j21) / l - (u1y * s1 + u1x * c1)
    dphi1_dq2 = (-u1y * j12 + u1x * j22) / l
    return Pose(
        xe,
        ye,
        math.atan2(u1y, u1x),
        math.atan2(u2y, u2x),
        j11,
        j12,
        j21,
        j22,
        dphi1_dq1,
        dphi1_dq2,
        abs(g1),
        abs(g2),
        abs(det),
        min(abs(g1), abs(g2), abs(det)),
    )


def forward_or_none(geometry: Geometry, q1: float, q2: float) -> Pose | None:
    """`forward`, or None where the linkage cannot be assembled (or the angles are not finite)."""
    try:
        return forward(geometry, q1, q2)
    except (KinematicsError, TypeError):
        return None


def inverse(geometry: Geometry, xe: float, ye: float) -> tuple[float, float]:
    """Motor angles (q1, q2) in rad that put the board centre at (xe, ye) m, elbows out.

    Raises KinematicsError when (xe, ye) is out of reach of either arm.
    """
    l, d = geometry.l, geometry.d
    q = []
    for root_x, side in ((0.0, 1.0), (d, -1.0)):  # Arm 1 elbow left of O->E, Arm 2 right
        rx, ry = xe - root_x, ye
        r_sq = rx * rx + ry * ry
        h_sq = l * l - 0.25 * r_sq
        if not (h_sq > 0.0 and r_sq > 0.0):
            raise KinematicsError(
                f"board centre ({xe!r}, {ye!r}) m is out of reach of the arm rooted at ({root_x}, 0) m: "
                f"distance {math.sqrt(r_sq) if math.isfinite(r_sq) else r_sq!r} m, allowed 0 < r < 2 l = {2 * l} m"
            )
        k = side * math.sqrt(h_sq / r_sq)
        ax, ay = 0.5 * rx - k * ry, 0.5 * ry + k * rx
        q.append(math.atan2(ay, ax))
    return q[0], q[1]


def joint_speeds(pose: Pose, xe_dot: float, ye_dot: float, limit: float = 0.0) -> tuple[float, float]:
    """Motor speeds (q1_dot, q2_dot) in rad/s that move E at (xe_dot, ye_dot) m/s (eq. 24).

    Raises SingularityError when the pose's smallest singularity measure is at or below `limit`
    (or is exactly 0), instead of returning a blown-up speed.
    """
    if pose.margin <= limit or pose.serial_1 == 0.0 or pose.serial_2 == 0.0:
        raise SingularityError(
            f"pantograph at E = ({pose.xe:.6g}, {pose.ye:.6g}) m is too close to a singularity: "
            f"serial_1 = {pose.serial_1:.3g}, serial_2 = {pose.serial_2:.3g}, parallel = {pose.parallel:.3g}, "
            f"allowed > {limit:g}"
        )
    det = pose.j11 * pose.j22 - pose.j12 * pose.j21
    return (
        (pose.j22 * xe_dot - pose.j12 * ye_dot) / det,
        (-pose.j21 * xe_dot + pose.j11 * ye_dot) / det,
    )
