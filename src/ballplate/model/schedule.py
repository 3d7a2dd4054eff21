"""Safe predictive scheduling of the time-state phases (beyond the paper).

The time-state form is linear in tau (eq. 20), so the closed-loop path of a candidate excursion
is known in closed form before it is flown: with design d (gains K+_d, K-_d) the outbound phase
follows xi(tau) = expm(F_d (tau - tau0)) xi0, it turns at the first tau where the return phase,
started there, is predicted to land with |xi| <= threshold (or at tau_max), and the return phase
follows expm(F'_d (tau - tau_turn)) xi_turn back to tau = 0. `plan` predicts that path for every
design of a small family (and, for tau0 != 0, for both outbound directions), checks it on a grid
of tau against the limits (pantograph singularity margin, ball within the board, joint and board
speeds), and picks the fastest candidate that keeps them; when none does, the gentlest (the one
with the largest smallest margin). Outbound direction +1 is the paper's (tau increasing first);
-1 is its mirror (tau decreasing first, design on (-A, -B), return with K+).

Lengths m, angles rad, speeds m/s and rad/s.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

from . import linalg
from .declared import NOT_NEGATIVE, POSITIVE, UNIT, check, internal, var
from .lq import LqWeights, closed_loop
from .pantograph import Geometry

# the default family, gentlest first (by the smallest singularity margin they reach from the box)
FAMILY = (
    LqWeights(1.0, 2.0, 8.0, 1.0),
    LqWeights(1.0, 2.0, 10.0, 1.0),
    LqWeights(1.0, 1.5, 8.0, 1.0),
    LqWeights(1.0, 1.25, 8.0, 1.0),
    LqWeights(1.0, 1.5, 10.0, 1.0),
    LqWeights(1.0, 1.25, 10.0, 1.0),
    LqWeights(1.0, 1.0, 10.0, 1.0),
    LqWeights(1.0, 1.5, 14.0, 1.0),
    LqWeights(1.0, 1.0, 14.0, 1.0),
)
Rows = list[tuple[float, ...]]  # a path: one tuple per sample


def ball_edge_within_board(limits: Limits) -> str | None:
    """The edge distance a path keeps must leave some board."""
    if limits.ball_edge < limits.board_half_width:
        return None
    return f"ball_edge = {limits.ball_edge!r} m: must be in [0, board_half_width)"


@dataclass(frozen=True)
class Limits:
    """What a predicted path must keep: the smallest singularity margin (1), the ball's distance
    from the board edge (m, board of half-width board_half_width), the largest joint speed (rad/s)
    and board speed (m/s); grid: the tau step at which the path is checked (rad)."""

    safe_margin: float = var(0.2, "1", "smallest singularity margin a scheduled path may reach", UNIT)
    board_half_width: float = var(0.15, "m", "half-width of the plant's board (as the plant)", POSITIVE)
    ball_edge: float = var(0.02, "m", "closest a scheduled path may bring the ball to the board edge", NOT_NEGATIVE)
    max_joint_speed: float = var(50.0, "rad/s", "largest joint speed a scheduled path may need", POSITIVE)
    max_board_speed: float = var(1.5, "m/s", "largest board speed a scheduled path may need", POSITIVE)
    grid: float = internal(
        0.02, "the tau step at which a path is checked, rad", POSITIVE._replace(text="finite and > 0 rad")
    )

    RULES = (ball_edge_within_board,)  # rules across fields (declared.py)

    def __post_init__(self) -> None:
        check(self)


def _frobenius(m: linalg.Matrix) -> float:
    """The Frobenius norm of a real or complex matrix (an upper bound of its 2-norm)."""
    total = 0.0
    for row in m:
        for x in row:
            total += x.real * x.real + x.imag * x.imag
    return math.sqrt(total)


class Modes:
    """expm(F s) x for a 4 x 4 closed-loop matrix F (per radian of tau), from its eigen-decomposition
    F = V diag(lam) V^-1: expm(F s) x = Re sum_k V[:, k] exp(lam_k s) (V^-1 x)_k."""

    def __init__(self, F: linalg.Matrix) -> None:
        self.lam, self.v = linalg.eig(F)
        self.vinv = linalg.inv(self.v)
        # |expm(F s) x| <= gain max_k |exp(lam_k s)| |x| (Frobenius norms bound the 2-norms), for `reach`
        self.v_norm, self.vinv_norm = _frobenius(self.v), _frobenius(self.vinv)
        self.gain = self.v_norm * self.vinv_norm

    def coordinates(self, x: Sequence[float]) -> list[complex]:
        """The modal coordinates V^-1 x of x."""
        x0, x1, x2, x3 = x
        return [r[0] * x0 + r[1] * x1 + r[2] * x2 + r[3] * x3 for r in self.vinv]

    def at(self, x: Sequence[float], s: float) -> tuple[float, float, float, float]:
        """expm(F s) x."""
        return self._modal(self.coordinates(x), s)

    def _modal(self, c: list[complex], s: float) -> tuple[float, float, float, float]:
        """Re V diag(exp(lam s)) c: expm(F s) x for the modal coordinates c = V^-1 x."""
        (c0, c1, c2, c3), (l0, l1, l2, l3) = c, self.lam
        w0, w1, w2, w3 = c0 * cmath.exp(l0 * s), c1 * cmath.exp(l1 * s), c2 * cmath.exp(l2 * s), c3 * cmath.exp(l3 * s)
        r0, r1, r2, r3 = self.v
        return (
            (r0[0] * w0 + r0[1] * w1 + r0[2] * w2 + r0[3] * w3).real,
            (r1[0] * w0 + r1[1] * w1 + r1[2] * w2 + r1[3] * w3).real,
            (r2[0] * w0 + r2[1] * w1 + r2[2] * w2 + r2[3] * w3).real,
            (r3[0] * w0 + r3[1] * w1 + r3[2] * w2 + r3[3] * w3).real,
        )

    def path(self, x0: Sequence[float], s: Iterable[float]) -> Rows:
        """expm(F s_i) x0 for every s_i: one 4-tuple per s_i."""
        c = self.coordinates(x0)
        return [self._modal(c, si) for si in s]

    def apply(self, x: Iterable[Sequence[float]], s: Iterable[float]) -> Rows:
        """expm(F s_i) x_i, row by row: one 4-tuple per row."""
        return [self.at(xi, si) for xi, si in zip(x, s)]


@dataclass
class Design:
    """One LQ design of the family: gains for both phases (2 x 4, tuples of rows) and their closed loops as Modes."""

    weights: LqWeights
    k_plus: tuple = field(init=False)
    k_minus: tuple = field(init=False)

    def __post_init__(self) -> None:
        self.k_plus, self.k_minus = self.weights.gains()
        self.up = Modes(closed_loop(self.k_plus))  # d xi / d tau with tau increasing
        self.down = Modes(closed_loop(self.k_minus))  # d xi / d tau with tau decreasing (stable as tau falls)

    def gains(self, direction: int) -> tuple[tuple, tuple]:
        """(outbound gain, return gain) for outbound direction +1 (tau up first) or -1."""
        return (self.k_plus, self.k_minus) if direction > 0 else (self.k_minus, self.k_plus)

    def loops(self, direction: int) -> tuple[Modes, Modes]:
        return (self.up, self.down) if direction > 0 else (self.down, self.up)


class Plan(NamedTuple):
    """A chosen excursion: design index, outbound direction, predicted turn point (rad), predicted
    time to land (s), the smallest singularity margin on the path, and whether it keeps the limits."""

    design: int
    direction: int
    tau_turn: float
    duration: float
    min_margin: float
    safe: bool


def _point(l: float, d: float, xe: float, ye: float, vx: float, vy: float) -> tuple[float, float]:
    """With the board centre E at (xe, ye) m moving at (vx, vy) m/s, elbows out as in
    pantograph.inverse: the smallest singularity measure (serial_1, serial_2, parallel; see
    pantograph.py; 0 where the pantograph cannot reach) and the largest |q1_dot|, |q2_dot| (rad/s)
    that move E so (inf where no joint speed does, or an arm's root is at E)."""
    rx1, ry1, rx2, ry2 = xe - 0.0, ye, xe - d, ye  # E from the roots of Arm 1 (origin) and Arm 2 (d, 0)
    r1_sq, r2_sq = rx1 * rx1 + ry1 * ry1, rx2 * rx2 + ry2 * ry2
    if r1_sq == 0.0 or r2_sq == 0.0:  # no elbow
        return 0.0, math.inf
    l_sq = l * l
    h1_sq, h2_sq = l_sq - 0.25 * r1_sq, l_sq - 0.25 * r2_sq  # > 0 where reachable
    k1, k2 = 1.0 * math.sqrt(max(h1_sq, 0.0) / r1_sq), -1.0 * math.sqrt(max(h2_sq, 0.0) / r2_sq)
    ax1, ay1, ax2, ay2 = (
        0.5 * rx1 - k1 * ry1,
        0.5 * ry1 + k1 * rx1,
        0.5 * rx2 - k2 * ry2,
        0.5 * ry2 + k2 * rx2,
    )  # elbows
    # sin of each elbow angle: r / l * sqrt(1 - r^2 / 4 l^2)
    serial1 = math.hypot(rx1, ry1) / l * math.sqrt(h1_sq) / l if h1_sq > 0 else 0.0
    serial2 = math.hypot(rx2, ry2) / l * math.sqrt(h2_sq) / l if h2_sq > 0 else 0.0
    ux1, uy1, ux2, uy2 = rx1 - ax1, ry1 - ay1, rx2 - ax2, ry2 - ay2  # distal links (length l)
    margin = min(min(serial1, serial2), abs(ux1 / l * (uy2 / l) - uy1 / l * (ux2 / l)))
    # E_dot . u = A_dot . u with A_dot = q_dot (-ay, ax): q_dot = (v . u) / (ax uy - ay ux)
    den1, den2 = ax1 * uy1 - ay1 * ux1, ax2 * uy2 - ay2 * ux2
    if den1 == 0.0 or den2 == 0.0:
        return margin, math.inf
    return margin, max(max(0.0, abs((vx * ux1 + vy * uy1) / den1)), abs((vx * ux2 + vy * uy2) / den2))


def margins(geometry: Geometry, xe: Iterable[float], ye: Iterable[float]) -> list[float]:
    """Smallest singularity measure (serial_1, serial_2, parallel; see pantograph.py) with the board
    centre at each (xe_i, ye_i) m, elbows out; 0 where the pantograph cannot reach."""
    l, d = geometry.l, geometry.d
    return [_point(l, d, x, y, 0.0, 0.0)[0] for x, y in zip(xe, ye)]


def _check(
    geometry: Geometry, goal: tuple[float, float], limits: Limits, xi: Rows, tau: list[float], gain: tuple, mu3: float
) -> tuple[float, bool]:
    """Smallest margin on a path (rows xi at angles tau, flown with mu = -K xi at |mu3|) and
    whether it keeps every limit."""
    (k00, k01, k02, k03), (k10, k11, k12, k13) = gain
    e, v, bx, by = [], [], [], []
    for (x0, x1, x2, x3), t in zip(xi, tau):
        e.append((x2 + goal[0], x3 + goal[1]))
        c, s = math.cos(t), math.sin(t)
        bx.append(c * x0 + s * x1)  # ball in board axes
        by.append(-s * x0 + c * x1)
        mu1, mu2 = -(k00 * x0 + k01 * x1 + k02 * x2 + k03 * x3), -(k10 * x0 + k11 * x1 + k12 * x2 + k13 * x3)
        v.append((mu1 * mu3, mu2 * mu3))  # board velocity (mu1, mu2) mu3
    return keeps_limits(geometry, limits, e, v, bx, by)


def keeps_limits(
    geometry: Geometry,
    limits: Limits,
    e: Iterable[Sequence[float]],
    v: Iterable[Sequence[float]],
    bx: Iterable[float],
    by: Iterable[float],
) -> tuple[float, bool]:
    """Smallest singularity margin on a path of the board centre (rows e, m) moving at the rows v
    (m/s), with the ball at (bx, by) m in board axes, and whether the path keeps every limit
    (1.0 and True for an empty path)."""
    edge = limits.board_half_width - limits.ball_edge
    l, d, max_q, max_v = geometry.l, geometry.d, limits.max_joint_speed, limits.max_board_speed
    smallest, safe = math.inf, True
    for (xe, ye), (vx, vy), x, y in zip(e, v, bx, by):
        margin, q_dot = _point(l, d, xe, ye, vx, vy)
        smallest = min(smallest, margin)
        safe = safe and abs(x) <= edge and abs(y) <= edge and q_dot <= max_q and math.hypot(vx, vy) <= max_v
    if smallest == math.inf:
        smallest = 1.0
    return smallest, safe and smallest >= limits.safe_margin


def _linspace(start: float, stop: float, num: int) -> list[float]:
    """num points from start to stop, both included, as numpy.linspace computes them."""
    step = (stop - start) / (num - 1)
    if step == 0.0:
        points = [i / (num - 1) * (stop - start) + start for i in range(num)]
    else:
        points = [i * step + start for i in range(num)]
    points[-1] = stop
    return points


class Path(NamedTuple):
    """A predicted excursion: the xi rows and their tau, outbound up to and with the turn, then the
    return from the turn back to tau = 0; `turn`: the index of the turn, the last outbound row."""

    xi: Rows
    tau: list[float]
    turn: int

    @property
    def tau_turn(self) -> float:
        """Where the outbound phase turns, rad."""
        return self.tau[self.turn]


HORIZON = 8.0 * math.pi  # rad of outbound progress predicted when tau_max is inf


def reach(out: Modes, back: Modes, direction: int, c: Sequence[complex], tau0: float, threshold: float) -> float:
    """Outbound progress s (rad) from tau0 by which the landing predicted from the outbound path is
    certainly at most threshold: with xi(s) = Re V diag(exp(lam direction s)) c (out) decaying at
    a = -max Re(lam) direction and the return from tau at b = min Re(lam') direction (back), the
    landing is at most M exp(-a s - b (direction tau0 + s)), M = 2 |V'| |V'^-1| |V| |c| (Frobenius
    norms, V of out and V' of back; the 2 for round-off). inf for modes that do not decay."""
    a = -max(lam.real * direction for lam in out.lam)
    b = min(lam.real * direction for lam in back.lam)
    if not (a > 0.0 and b > 0.0):
        return math.inf
    m = 2.0 * back.gain * out.v_norm * _frobenius([c])
    start = max(0.0, -direction * tau0)  # no turn before tau has passed 0
    if m == 0.0:
        return start
    return max(start, (math.log(m / threshold) - b * direction * tau0) / (a + b))


def predict(
    design: Design, direction: int, xi0: Sequence[float], tau0: float, threshold: float, tau_max: float, grid: float
) -> Path | None:
    """The predicted path of one excursion (a Path); None when the outbound phase cannot start in that
    direction (tau0 at or beyond the turn at tau_max). The outbound phase turns at the first grid
    point where the return, started there, lands with |xi| <= threshold, else at the last one: at
    tau_max (the grid's end), or once past the progress by which the landing is certainly small
    (`reach`; only round-off could keep it above the threshold there). The grid is made as it goes:
    its cost is bounded by `reach`, whatever tau_max is."""
    out, back = design.loops(direction)
    span = tau_max - direction * tau0 if math.isfinite(tau_max) else HORIZON
    if span <= 0:
        return None
    n = max(2, int(math.ceil(span / grid)) + 1)
    step = span / (n - 1)  # the grid of _linspace(0.0, span, n), point by point
    c = out.coordinates(xi0)
    limit = reach(out, back, direction, c, tau0, threshold) + grid
    xi, taus = [], []  # the outbound path, up to the turn
    for i in range(n):
        si = span if i == n - 1 else i * step + 0.0  # outbound progress, rad
        tau = tau0 + direction * si
        xi.append(out._modal(c, direction * si))
        taus.append(tau)
        if direction * tau > 0:  # turn here if the return, started here, lands with |xi| <= threshold
            y0, y1, y2, y3 = back.at(xi[-1], -tau)  # xi at tau = 0
            if math.sqrt(y0 * y0 + y1 * y1 + y2 * y2 + y3 * y3) <= threshold:
                break
        if si > limit:
            break
    turn = len(xi) - 1
    tau_turn = taus[turn]
    m = max(2, int(math.ceil(abs(tau_turn) / grid)) + 1)
    tau_back = _linspace(tau_turn, 0.0, m)
    xi_back = back.path(xi[turn], [t - tau_turn for t in tau_back])
    return Path(xi + xi_back, taus + tau_back, turn)


def plan(
    designs: list[Design],
    geometry: Geometry,
    goal: tuple[float, float],
    limits: Limits,
    xi0,
    tau0: float,
    threshold: float,
    tau_max: float,
    mu3: float,
    directions=(1, -1),
) -> Plan | None:
    """The fastest excursion from (xi0, tau0) that keeps the limits, else the gentlest one; None when
    no excursion can start in the directions asked (tau0 at or beyond tau_max in each)."""
    xi0 = tuple(float(x) for x in xi0)
    candidates = []
    for i, design in enumerate(designs):
        for direction in directions:
            path = predict(design, direction, xi0, tau0, threshold, tau_max, limits.grid)
            if path is None:
                continue
            n_out = path.turn + 1  # the outbound rows, flown with the outbound gain; then the return's
            k_out, k_back = design.gains(direction)
            m_out, ok_out = _check(geometry, goal, limits, path.xi[:n_out], path.tau[:n_out], k_out, mu3)
            m_back, ok_back = _check(geometry, goal, limits, path.xi[n_out:], path.tau[n_out:], k_back, mu3)
            duration = (abs(path.tau_turn - tau0) + abs(path.tau_turn)) / mu3
            candidates.append(Plan(i, direction, path.tau_turn, duration, min(m_out, m_back), ok_out and ok_back))
    if not candidates:
        return None
    safe = [c for c in candidates if c.safe]
    if safe:
        return min(safe, key=lambda c: (c.duration, -c.min_margin))
    return max(candidates, key=lambda c: c.min_margin)
