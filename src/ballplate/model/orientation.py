"""Orientation of the rolling ball: unit quaternions and their exact advance over a step.

Contacts: the floor contact (below the centre, at -r e_z) is at rest, so the centre velocity is
v_c = r omega x e_z, which fixes the horizontal angular velocity (world axes, rad/s):

    omega_x = -v_cy / r,   omega_y = v_cx / r.

The board contact only fixes v_c (eq. 12-13); neither contact fixes the spin omega_z about the
vertical. Assumption (stated, tested): each contact resists spin with the same torsional
(drilling) friction coefficient, proportional to the relative spin, and the ball's spin inertia
is negligible on the time scale of a step. The torques k (0 - omega_z) from the floor and
k (theta_e_dot - omega_z) from the board then balance, so

    omega_z = theta_e_dot / 2.

Quaternions are scalar first, (w, x, y, z), the rotation from the ball's body axes to world axes
(x_world = q x_body q*), with dq/dt = 1/2 omega_world (x) q. Over a step the rotation vector is
the Magnus expansion to fourth order: its first term, the integral of omega, is exact from the
displacement of the centre and the change of the board angle; the second term (the commutator)
is evaluated at the 3 Gauss-Legendre nodes the plant already uses for the position.
"""

from __future__ import annotations

import math
from typing import NamedTuple

IDENTITY = (1.0, 0.0, 0.0, 0.0)
COMMUTATOR_WEIGHT = math.sqrt(15.0) / 36.0  # of the second Magnus term, nodes 1/2 -+ sqrt(15)/10 and 1/2


class Quaternion(NamedTuple):
    w: float
    x: float
    y: float
    z: float


def angular_velocity(vx: float, vy: float, theta_e_dot: float, radius: float) -> tuple[float, float, float]:
    """Ball angular velocity (world axes, rad/s) from its centre velocity (m/s) and the board's turn rate."""
    return (-vy / radius, vx / radius, 0.5 * theta_e_dot)


def integral_of_omega(dx: float, dy: float, dtheta_e: float, radius: float) -> tuple[float, float, float]:
    """The exact integral of the angular velocity (rad) over an interval in which the centre moved
    by (dx, dy) m in world axes and the board turned by dtheta_e rad."""
    return (-dy / radius, dx / radius, 0.5 * dtheta_e)


def commutator_term(omega_1: tuple, omega_2: tuple, omega_3: tuple, dt: float) -> tuple[float, float, float]:
    """Second Magnus term (rad) from omega at the Gauss-Legendre nodes 1/2 - sqrt(15)/10, 1/2, 1/2 + sqrt(15)/10
    of a step of dt s: dt^2 sqrt(15)/36 (omega_3 - omega_1) x omega_2 (fourth order with the exact first term)."""
    ax, ay, az = omega_3[0] - omega_1[0], omega_3[1] - omega_1[1], omega_3[2] - omega_1[2]
    bx, by, bz = omega_2
    c = dt * dt * COMMUTATOR_WEIGHT
    return (c * (ay * bz - az * by), c * (az * bx - ax * bz), c * (ax * by - ay * bx))


def from_rotation_vector(rx: float, ry: float, rz: float) -> Quaternion:
    """The rotation by |r| rad about r/|r| (world axes)."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-8:  # sin(a/2)/a = 1/2 - a^2/48 + ...: the series is exact to rounding here
        k = 0.5 - angle * angle / 48.0
        return Quaternion(1.0 - angle * angle / 8.0, k * rx, k * ry, k * rz)
    k = math.sin(0.5 * angle) / angle
    return Quaternion(math.cos(0.5 * angle), k * rx, k * ry, k * rz)


def multiply(a: tuple, b: tuple) -> Quaternion:
    """Hamilton product a (x) b: the rotation b followed by a."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return Quaternion(
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def normalised(q: tuple) -> Quaternion:
    """q / |q|."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return Quaternion(q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def advance(q: tuple, rotation: tuple) -> tuple[float, float, float, float]:
    """q after the world-axes rotation vector `rotation` (rad), normalised:
    normalised(multiply(from_rotation_vector(*rotation), q)), written out (the plant's hot path)."""
    rx, ry, rz = rotation
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-8:
        aw, k = 1.0 - angle * angle / 8.0, 0.5 - angle * angle / 48.0
    else:
        aw, k = math.cos(0.5 * angle), math.sin(0.5 * angle) / angle
    ax, ay, az = k * rx, k * ry, k * rz
    bw, bx, by, bz = q
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return (w / n, x / n, y / n, z / n)


def rotate(q: tuple, v: tuple) -> tuple[float, float, float]:
    """The body-axes vector v in world axes: q v q*."""
    w, x, y, z = q
    p = multiply(multiply(q, (0.0, *v)), (w, -x, -y, -z))
    return (p.x, p.y, p.z)


def conjugate(q: tuple) -> Quaternion:
    """The inverse rotation of the unit quaternion q."""
    return Quaternion(q[0], -q[1], -q[2], -q[3])


def rotation_vector(q: tuple) -> tuple[float, float, float]:
    """The rotation vector (rad, |r| <= pi) of the unit quaternion q: the inverse of from_rotation_vector."""
    w, x, y, z = q if q[0] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:  # 2 atan2(s, w) / s = 2 / w (1 - s^2 / (3 w^2) + ...): exact to rounding here
        k = 2.0 / w
    else:
        k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def angle_between(a: tuple, b: tuple) -> float:
    """The geodesic angle (rad, in [0, pi]) between the rotations a and b: of a (x) b*."""
    w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]  # scalar part of a (x) b*
    d = multiply(a, conjugate(b))
    return 2.0 * math.atan2(math.sqrt(d.x * d.x + d.y * d.y + d.z * d.z), abs(w))


def body_z(q: tuple) -> tuple[float, float, float]:
    """The ball's body z axis in world axes: q e_z q*."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def tilt_between(a: tuple, b: tuple) -> float:
    """The angle (rad, in [0, pi]) between the body z axes of the rotations a and b (world axes)."""
    (ax, ay, az), (bx, by, bz) = body_z(a), body_z(b)
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)


__all__ = [
    "IDENTITY",
    "Quaternion",
    "advance",
    "angle_between",
    "angular_velocity",
    "body_z",
    "commutator_term",
    "conjugate",
    "from_rotation_vector",
    "integral_of_omega",
    "multiply",
    "normalised",
    "rotate",
    "rotation_vector",
    "tilt_between",
]


def rotation_to(q: tuple, goal: tuple, tilt_only: bool = False) -> tuple[float, float, float]:
    """The world rotation vector (rad) that takes the orientation q (normalised here) to the unit
    quaternion `goal`: all of it, or with `tilt_only` the smallest one that takes the body z axis to
    the goal's."""
    q = normalised(q)
    if not tilt_only:
        return rotation_vector(multiply(goal, conjugate(q)))
    (ax, ay, az), (bx, by, bz) = body_z(q), body_z(goal)
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    angle = math.atan2(s, ax * bx + ay * by + az * bz)
    if s < 1e-12:  # parallel (nothing to do) or opposite (any axis at right angles to a)
        cx, cy, cz = (ay, -ax, 0.0) if math.hypot(ax, ay) > 1e-6 else (1.0, 0.0, 0.0)
        s = math.sqrt(cx * cx + cy * cy + cz * cz)
    return (angle * cx / s, angle * cy / s, angle * cz / s)
