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

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .lq import A, B, LqWeights, lq_gains
from .pantograph import Geometry

# the default family, gentlest first (by the smallest singularity margin they reach from the box)
FAMILY = (
    LqWeights(1.0, 2.0, 8.0, 1.0), LqWeights(1.0, 2.0, 10.0, 1.0), LqWeights(1.0, 1.5, 8.0, 1.0),
    LqWeights(1.0, 1.25, 8.0, 1.0), LqWeights(1.0, 1.5, 10.0, 1.0), LqWeights(1.0, 1.25, 10.0, 1.0),
    LqWeights(1.0, 1.0, 10.0, 1.0), LqWeights(1.0, 1.5, 14.0, 1.0), LqWeights(1.0, 1.0, 14.0, 1.0),
)


@dataclass(frozen=True)
class Limits:
    """What a predicted path must keep: the smallest singularity margin (1), the ball's distance
    from the board edge (m, board of half-width board_half_width), the largest joint speed (rad/s)
    and board speed (m/s); grid: the tau step at which the path is checked (rad)."""

    min_margin: float = 0.2
    board_half_width: float = 0.15
    ball_edge: float = 0.02
    max_joint_speed: float = 50.0
    max_board_speed: float = 1.5
    grid: float = 0.02

    def __post_init__(self) -> None:
        for name in ("board_half_width", "max_joint_speed", "max_board_speed", "grid"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: must be finite and > 0")
        if not 0 <= self.min_margin < 1:
            raise ValueError(f"safe margin = {self.min_margin!r}: must be in [0, 1)")
        if not 0 <= self.ball_edge < self.board_half_width:
            raise ValueError(f"ball_edge = {self.ball_edge!r} m: must be in [0, board_half_width)")


class Modes:
    """expm(F s) x for a 4 x 4 closed-loop matrix F, from its eigen-decomposition (vectorised in s)."""

    def __init__(self, F: np.ndarray):
        self.lam, self.v = np.linalg.eig(F)
        self.vinv = np.linalg.inv(self.v)

    def path(self, x0: np.ndarray, s: np.ndarray) -> np.ndarray:
        """expm(F s_i) x0 for every s_i: len(s) x 4."""
        c = self.vinv @ x0
        return np.real((np.exp(np.outer(s, self.lam)) * c) @ self.v.T)

    def apply(self, x: np.ndarray, s: np.ndarray) -> np.ndarray:
        """expm(F s_i) x_i, row by row: len(s) x 4."""
        c = x @ self.vinv.T
        return np.real((np.exp(np.outer(s, self.lam)) * c) @ self.v.T)


@dataclass
class Design:
    """One LQ design of the family: gains for both phases and their closed loops as Modes."""

    weights: LqWeights
    k_plus: np.ndarray = field(init=False)
    k_minus: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.k_plus, self.k_minus = lq_gains(*self.weights.matrices())
        self.up = Modes(A - B @ self.k_plus)  # d xi / d tau with tau increasing
        self.down = Modes(A - B @ self.k_minus)  # d xi / d tau with tau decreasing (stable as tau falls)

    def gains(self, direction: int) -> tuple[np.ndarray, np.ndarray]:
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


def _arms(geometry: Geometry, xe: np.ndarray, ye: np.ndarray):
    """Per arm (root at (0, 0), then (d, 0)): E relative to the root (rx, ry), the elbow relative to
    the root (ax, ay), elbows out as in pantograph.inverse, and l^2 - r^2/4 (> 0 where reachable)."""
    l = geometry.l
    for root, side in ((0.0, 1.0), (geometry.d, -1.0)):
        rx, ry = xe - root, ye
        h_sq = l * l - 0.25 * (rx * rx + ry * ry)
        with np.errstate(invalid="ignore", divide="ignore"):  # E at the root: no elbow (NaN), margin 0
            k = side * np.sqrt(np.maximum(h_sq, 0.0) / (rx * rx + ry * ry))
            arm = rx, ry, 0.5 * rx - k * ry, 0.5 * ry + k * rx, h_sq
        yield arm


def margins(geometry: Geometry, xe: np.ndarray, ye: np.ndarray) -> np.ndarray:
    """Smallest singularity measure (serial_1, serial_2, parallel; see pantograph.py) with the board
    centre at (xe, ye), elbows out; 0 where the pantograph cannot reach."""
    l = geometry.l
    serials, units = [], []
    for rx, ry, ax, ay, h_sq in _arms(geometry, xe, ye):
        # sin of the elbow angle: r / l * sqrt(1 - r^2 / 4 l^2)
        serials.append(np.where(h_sq > 0, np.hypot(rx, ry) / l * np.sqrt(np.maximum(h_sq, 0.0)) / l, 0.0))
        units.append(((rx - ax) / l, (ry - ay) / l))  # distal link direction
    (u1x, u1y), (u2x, u2y) = units
    parallel = np.abs(u1x * u2y - u1y * u2x)
    return np.nan_to_num(np.minimum(np.minimum(serials[0], serials[1]), parallel), nan=0.0)


def _joint_and_board_speeds(geometry: Geometry, e: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest |q1_dot|, |q2_dot| (rad/s) that move E (rows of e) at v (m/s), and |v| (m/s)."""
    q_dots = []
    for rx, ry, ax, ay, _ in _arms(geometry, e[:, 0], e[:, 1]):
        ux, uy = rx - ax, ry - ay  # distal link (length l)
        # E_dot . u = A_dot . u with A_dot = q_dot (-ay, ax): q_dot = (v . u) / (ax uy - ay ux)
        with np.errstate(divide="ignore", invalid="ignore"):
            q_dots.append(np.abs((v[:, 0] * ux + v[:, 1] * uy) / (ax * uy - ay * ux)))
    return np.nan_to_num(np.maximum(q_dots[0], q_dots[1]), nan=np.inf), np.hypot(v[:, 0], v[:, 1])


def _check(geometry: Geometry, goal: tuple[float, float], limits: Limits, xi: np.ndarray, tau: np.ndarray,
           gain: np.ndarray, mu3: float) -> tuple[float, bool]:
    """Smallest margin on a path (rows xi at angles tau, flown with mu = -K xi at |mu3|) and
    whether it keeps every limit."""
    e = xi[:, 2:4] + goal
    c, s = np.cos(tau), np.sin(tau)
    bx, by = c * xi[:, 0] + s * xi[:, 1], -s * xi[:, 0] + c * xi[:, 1]  # ball in board axes
    v = -(xi @ gain.T) * mu3  # board velocity (mu1, mu2) mu3
    return keeps_limits(geometry, limits, e, v, bx, by)


def keeps_limits(geometry: Geometry, limits: Limits, e: np.ndarray, v: np.ndarray, bx: np.ndarray,
                 by: np.ndarray) -> tuple[float, bool]:
    """Smallest singularity margin on a path of the board centre (rows e, m) moving at the rows v
    (m/s), with the ball at (bx, by) m in board axes, and whether the path keeps every limit."""
    margin = margins(geometry, e[:, 0], e[:, 1])
    edge = limits.board_half_width - limits.ball_edge
    q_dot, board_speed = _joint_and_board_speeds(geometry, e, v)
    smallest = float(margin.min()) if len(margin) else 1.0
    safe = bool(smallest >= limits.min_margin and np.all(np.abs(bx) <= edge) and np.all(np.abs(by) <= edge)
                and np.all(q_dot <= limits.max_joint_speed) and np.all(board_speed <= limits.max_board_speed))
    return smallest, safe


def predict(design: Design, direction: int, xi0: np.ndarray, tau0: float, threshold: float, tau_max: float,
            grid: float) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The predicted path of one excursion: xi rows and their tau (outbound then return), and the
    turn point; None when the outbound phase cannot start in that direction (tau0 beyond the turn)."""
    out, back = design.loops(direction)
    span = tau_max - direction * tau0 if math.isfinite(tau_max) else 8.0 * math.pi
    if span <= 0:
        return None
    n = max(2, int(math.ceil(span / grid)) + 1)
    s = np.linspace(0.0, span, n)  # outbound progress, rad
    taus = tau0 + direction * s
    xi_out = out.path(xi0, direction * s)
    landing = np.linalg.norm(back.apply(xi_out, -taus), axis=1)  # xi at tau = 0 if the return started there
    turn = np.nonzero((landing <= threshold) & (direction * taus > 0))[0]
    i_turn = int(turn[0]) if len(turn) else n - 1
    tau_turn = float(taus[i_turn])
    m = max(2, int(math.ceil(abs(tau_turn) / grid)) + 1)
    tau_back = np.linspace(tau_turn, 0.0, m)
    xi_back = back.path(xi_out[i_turn], tau_back - tau_turn)
    return np.vstack([xi_out[:i_turn + 1], xi_back]), np.r_[taus[:i_turn + 1], tau_back], tau_turn


def plan(designs: list[Design], geometry: Geometry, goal: tuple[float, float], limits: Limits, xi0, tau0: float,
         threshold: float, tau_max: float, mu3: float, directions=(1, -1)) -> Plan:
    """The fastest excursion from (xi0, tau0) that keeps the limits, else the gentlest one."""
    xi0 = np.asarray(xi0, dtype=float)
    candidates = []
    for i, design in enumerate(designs):
        for direction in directions:
            predicted = predict(design, direction, xi0, tau0, threshold, tau_max, limits.grid)
            if predicted is None:
                continue
            xi, tau, tau_turn = predicted
            n_out = int(np.searchsorted(direction * tau, direction * tau_turn)) + 1
            k_out, k_back = design.gains(direction)
            m_out, ok_out = _check(geometry, goal, limits, xi[:n_out], tau[:n_out], k_out, mu3)
            m_back, ok_back = _check(geometry, goal, limits, xi[n_out:], tau[n_out:], k_back, mu3)
            duration = (abs(tau_turn - tau0) + abs(tau_turn)) / mu3
            candidates.append(Plan(i, direction, tau_turn, duration, min(m_out, m_back), ok_out and ok_back))
    safe = [c for c in candidates if c.safe]
    if safe:
        return min(safe, key=lambda c: (c.duration, -c.min_margin))
    return max(candidates, key=lambda c: c.min_margin)
