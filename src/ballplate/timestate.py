"""Time-state control of the ball between floor and board (Sec. 3, Sec. 4.3, eq. 15-27).

Coordinates (eq. 15-16): xi = (xb, yb, xe - xg, ye - yg) in m, tau = theta_e in rad.
Inputs (eq. 17-19): mu1 = u1/u3, mu2 = u2/u3 (m/rad), mu3 = u3 = theta_e_dot (rad/s).
Time-state control form (eq. 20-21), exact for this system:

    d xi / d tau = A xi + B (mu1, mu2),     d tau / dt = mu3.

Two LQ gains, mu = -K xi:
- tau increasing (phase +1): design on (A, B); closed loop d xi/d tau = (A - B K+) xi.
- tau decreasing (phase -1): with s = -tau the model reads d xi/ds = -A xi - B mu, so the gain is
  designed on (-A, -B); closed loop d xi/ds = -(A - B K-) xi, stable as s grows (tau falls).
Using one gain for both phases would make the return retrace the outbound path.

Switching rule (Sec. 3 steps 1-2, made explicit):
- phase +1 runs until the decreasing phase, started now, is predicted to bring |xi| to at most
  turn_margin * eps_stop on its arrival at tau = 0 (the prediction is the matrix exponential of the
  phase -1 closed loop over the remaining tau), or until tau reaches tau_max; then phase -1.
- phase -1 runs until tau = 0, landing on it exactly: the last step's mu3 is scaled to -tau/h.
- at tau = 0: stop (phase 0, all speeds 0) if |chi| <= eps_stop, else phase +1 again.
- stopped: if |chi| is found above eps_stop again (a disturbance, or a command that acted late),
  start over with phase +1, so `converged` never claims a goal the plant has left.

Joint speeds (eq. 22-27) with the exact board angle theta_e = phi1 + q3 (see pantograph.py): the
controller's q3_dot is chosen so that theta_e advances by exactly mu3 h over a step with the joint
speeds held, q3_dot = mu3 - (phi1(q + q_dot h) - phi1(q)) / h, the sampled form of
q3_dot = mu3 - grad(phi1) . nu mu3 (the paper's eq. 26 has nu2 for grad(phi1) . nu, true for d = 0).
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import plant
from .pantograph import Geometry, KinematicsError, forward, forward_or_none, inverse, joint_speeds

# Time-state form, eq. 20
A = np.array([
    [0.0, -0.5, 0.0, 0.0],
    [0.5, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
])
B = np.array([
    [-0.5, 0.0],
    [0.0, -0.5],
    [1.0, 0.0],
    [0.0, 1.0],
])
# psi = (xb, yb) + (xe - xg, ye - yg)/2 is moved only by rotating the board (translation leaves it)
C_PSI = np.hstack([np.eye(2), 0.5 * np.eye(2)])

LAND_TOL = 1e-10  # rad: |tau| below this after the landing step counts as tau = 0
MISMATCH_TOL = 1e-6  # m: measured E farther than this from FK(q1, q2) means l or d differ from the plant's
ANGLE_LIMIT = 1e3  # rad: inputs theta_e, q1, q2 beyond this are refused (not a state of the plant)


def lq_weights(q_ball: float = 1.0, q_board: float = 2.0, q_psi: float = 10.0, r: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Q (4 x 4) and R (2 x 2) for the LQ design: Q = diag(q_ball I, q_board I) + q_psi C_psi' C_psi, R = r I.

    Closed-loop poles per radian of tau (the same in both phases, by a reflection symmetry):
    - Q = I, R = I: -0.20 +/- 0.42j (slow: psi can only be moved by rotating the board), -1.07 +/- 0.08j;
    - (1, 1, 10, 1): -0.69 +/- 0.64j, -0.98 +/- 0.15j, but the board overshoots toward the edge of the
      workspace from starts near ye = 0.45 m (1 of 50 seeded starts reaches a singularity);
    - (1, 2, 10, 1), the default: -0.56 +/- 0.52j, -1.40 +/- 0.02j, all 50 seeded starts converge.
    """
    Q = np.diag([q_ball, q_ball, q_board, q_board]) + q_psi * C_PSI.T @ C_PSI
    R = r * np.eye(2)
    return Q, R


def care(a: np.ndarray, b: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Stabilising solution P of the continuous algebraic Riccati equation
    a' P + P a - P b R^-1 b' P + Q = 0, from the stable invariant subspace of the Hamiltonian.

    numpy only (python-control and scipy.linalg cost 0.5-2.5 s to import; the tests check this
    against control.lqr). Falls back to scipy.linalg.solve_continuous_are when the residual is not
    small. Raises ValueError when there is no stabilising solution.
    """
    n = a.shape[0]
    g = b @ np.linalg.solve(R, b.T)
    hamiltonian = np.block([[a, -g], [-Q, -a.T]])
    lam, vec = np.linalg.eig(hamiltonian)
    scale = max(1.0, np.abs(hamiltonian).max())
    stable = lam.real < -1e-9 * scale
    if stable.sum() != n or np.any(np.abs(lam.real) <= 1e-9 * scale):
        raise ValueError("LQ design has no stabilising solution: the Hamiltonian has eigenvalues on the "
                         "imaginary axis (Q leaves a mode of A unobserved, or (A, B) is not stabilisable)")
    u1, u2 = vec[:n, stable], vec[n:, stable]
    P = np.real(np.linalg.solve(u1.T, u2.T).T)  # u2 u1^-1
    P = 0.5 * (P + P.T)
    residual = a.T @ P + P @ a - P @ g @ P + Q
    if np.abs(residual).max() > 1e-10 * max(1.0, np.abs(P).max()):
        import scipy.linalg  # ill-conditioned case: the Schur method

        P = scipy.linalg.solve_continuous_are(a, b, Q, R)
    return P


def lq_gains(Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LQ gains (K+, K-), each 2 x 4, for tau increasing and tau decreasing; mu = -K xi.

    K = R^-1 B' P with P from `care` on (A, B) and on (-A, -B) (the same as control.lqr).
    Raises ValueError when Q is not symmetric positive semidefinite or R not positive definite.
    """
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    if Q.shape != (4, 4) or R.shape != (2, 2):
        raise ValueError(f"Q must be 4 x 4 and R 2 x 2, got {Q.shape} and {R.shape}")
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(R))):
        raise ValueError("LQ weights must be finite")
    if not (np.allclose(Q, Q.T) and np.allclose(R, R.T)):
        raise ValueError("LQ weights Q and R must be symmetric")
    if np.linalg.eigvalsh(Q).min() < 0.0 or np.linalg.eigvalsh(R).min() <= 0.0:
        raise ValueError(
            f"LQ weights: Q must be positive semidefinite (smallest eigenvalue {np.linalg.eigvalsh(Q).min():.3g}) "
            f"and R positive definite (smallest eigenvalue {np.linalg.eigvalsh(R).min():.3g})"
        )
    k_plus = np.linalg.solve(R, B.T @ care(A, B, Q, R))
    k_minus = np.linalg.solve(R, -B.T @ care(-A, -B, Q, R))
    return k_plus, k_minus


def closed_loop_poles(k_plus: np.ndarray, k_minus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop poles per radian of the phase's own time axis (tau for +1, s = -tau for -1)."""
    return np.linalg.eigvals(A - B @ k_plus), np.linalg.eigvals(-(A - B @ k_minus))


@dataclass(frozen=True)
class ControllerParams:
    """Time-state controller parameters. Lengths m, angles rad, speeds rad/s.

    eps_stop: stop when |chi| <= eps_stop at tau = 0. tau_max: largest excursion of tau in one
    phase +1 (rad). turn_margin: turn when the predicted |xi| at tau = 0 is <= turn_margin * eps_stop.
    min_margin: singularity measure below which a commanded motion is refused.
    command_delay: 0 when the command computed from the plant at t acts over [t, t + h]
    (Gauss-Seidel, controller first); 1 when it acts one step late, over [t + h, t + 2h] (Jacobi
    masters): the controller then predicts the plant at t + h from its previous command with the
    plant model (exact when the plant has the same l and d) and controls that state.
    """

    geometry: Geometry = field(default_factory=Geometry)
    x_g: float = 0.0
    y_g: float = 0.35
    mu3_max: float = 2.0
    Q: tuple = field(default_factory=lambda: tuple(map(tuple, lq_weights()[0])))
    R: tuple = field(default_factory=lambda: tuple(map(tuple, lq_weights()[1])))
    eps_stop: float = 1e-6
    tau_max: float = 2.0 * math.pi
    turn_margin: float = 0.5
    min_margin: float = 0.02
    command_delay: int = 0

    def __post_init__(self) -> None:
        checks = (
            ("x_g", self.x_g, math.isfinite(self.x_g), "finite"),
            ("y_g", self.y_g, math.isfinite(self.y_g), "finite"),
            ("mu3_max", self.mu3_max, math.isfinite(self.mu3_max) and self.mu3_max > 0, "finite and > 0 rad/s"),
            ("eps_stop", self.eps_stop, math.isfinite(self.eps_stop) and self.eps_stop > 0, "finite and > 0"),
            ("tau_max", self.tau_max, self.tau_max > 0 and not math.isnan(self.tau_max), "> 0 rad (inf allowed)"),
            ("turn_margin", self.turn_margin, 0 < self.turn_margin <= 1, "in (0, 1]"),
            ("min_margin", self.min_margin, 0 <= self.min_margin < 1, "in [0, 1)"),
            ("command_delay", self.command_delay, self.command_delay in (0, 1), "0 or 1 (steps)"),
        )
        for name, value, ok, allowed in checks:
            if not ok:
                raise ValueError(f"{name} = {value!r}: must be {allowed}")
        inverse(self.geometry, self.x_g, self.y_g)  # goal must be reachable (KinematicsError if not)


class Command(NamedTuple):
    """What the controller commands for the next step, and its diagnostics."""

    q1_dot: float  # rad/s
    q2_dot: float
    q3_dot: float
    mu1: float  # m/rad
    mu2: float
    mu3: float  # rad/s
    phase: int  # +1 tau increasing, -1 tau decreasing, 0 stopped
    switches: int  # reversals of the direction of tau so far
    chi_norm: float  # |chi| at the sample, chi of eq. 10
    converged: bool


@dataclass
class ControllerState:
    """Everything that decides the controller's future besides its parameters."""

    phase: int = 0
    switches: int = 0
    started: bool = False
    converged: bool = False
    last_q_dot: tuple[float, float, float] = (0.0, 0.0, 0.0)  # command acting now, if command_delay = 1
    held_start: bool = False  # the first sample was not a plant state (importer without initial values)


class TimeStateController:
    """Sampled time-state controller: reads the plant at t_k and commands joint speeds for [t_k, t_k + h]."""

    def __init__(self, params: ControllerParams | None = None) -> None:
        self.params = params or ControllerParams()
        self.k_plus, self.k_minus = lq_gains(np.array(self.params.Q), np.array(self.params.R))
        self._kp = tuple(map(tuple, self.k_plus.tolist()))
        self._km = tuple(map(tuple, self.k_minus.tolist()))
        # Prediction xi(0) = expm(-F- tau) xi(tau), F- = A - B K-, from its modes F- = V diag(lam) V^-1:
        # one of each complex-conjugate pair, counted twice (real part), real eigenvalues once.
        lam, v = np.linalg.eig(A - B @ self.k_minus)
        vinv = np.linalg.inv(v)
        self._modes = tuple(
            (2.0 if lam[i].imag > 0 else 1.0, complex(lam[i]), tuple(complex(x) for x in vinv[i]),
             tuple(complex(x) for x in v[:, i]))
            for i in range(len(lam)) if lam[i].imag >= 0
        )
        self._plant_model = plant.PlantParams(self.params.geometry, min_margin=0.0)  # for command_delay = 1
        self.state = ControllerState()

    def reset(self) -> None:
        """Back to the start: not started, no switches."""
        self.state = ControllerState()

    def predicted_landing(self, xi: tuple[float, float, float, float], tau: float) -> float:
        """|xi| on arrival at tau = 0 if phase -1 started now at tau (m), continuous-time closed loop."""
        x0, x1, x2, x3 = xi
        y0 = y1 = y2 = y3 = 0.0
        for weight, lam, (a, b, c, d), (v0, v1, v2, v3) in self._modes:  # xi(0) = sum of modes of expm(-F- tau) xi
            w = weight * (a * x0 + b * x1 + c * x2 + d * x3) * cmath.exp(-lam * tau)
            y0, y1, y2, y3 = y0 + (v0 * w).real, y1 + (v1 * w).real, y2 + (v2 * w).real, y3 + (v3 * w).real
        return math.sqrt(y0 * y0 + y1 * y1 + y2 * y2 + y3 * y3)

    def step(self, xb: float, yb: float, xe: float, ye: float, theta_e: float, q1: float, q2: float, h: float) -> Command:
        """Command for the step [t, t + h] from the plant outputs at t (m, rad; h in s).

        Raises SingularityError when the commanded motion starts too close to a singularity and
        KinematicsError when it would leave the workspace within the step.
        """
        p, st = self.params, self.state
        _check_plant_inputs(p.geometry, xb, yb, xe, ye, theta_e, q1, q2, h)
        if not st.started and not st.held_start and not self._consistent(forward_or_none(p.geometry, q1, q2), xe, ye):
            # Importers that do not pass the initial outputs on (fmpy.ssp) give zeros on the first
            # step: hold still once; the next sample is the plant at rest, and a real mismatch of l
            # or d is reported then.
            st.held_start, st.last_q_dot = True, (0.0, 0.0, 0.0)
            chi_norm = math.sqrt(xb * xb + yb * yb + (xe - p.x_g) ** 2 + (ye - p.y_g) ** 2 + theta_e * theta_e)
            return Command(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, st.switches, chi_norm, False)
        if p.command_delay:
            xb, yb, xe, ye, theta_e, q1, q2 = self._predict(xb, yb, xe, ye, theta_e, q1, q2, h)
        cmd = self._command(xb, yb, xe, ye, theta_e, q1, q2, h)
        st.last_q_dot = cmd[:3]
        return cmd

    @staticmethod
    def _consistent(pose, xe: float, ye: float) -> bool:
        return pose is not None and abs(pose.xe - xe) + abs(pose.ye - ye) <= MISMATCH_TOL

    def _check_consistent(self, pose, xe: float, ye: float) -> None:
        """The measured board centre must be where q1, q2 put it with this controller's l and d."""
        if not self._consistent(pose, xe, ye):
            g = self.params.geometry
            raise KinematicsError(
                f"inputs inconsistent with l = {g.l} m, d = {g.d} m: q1, q2 put E at ({pose.xe:.9g}, {pose.ye:.9g}) m "
                f"but the inputs say ({xe:.9g}, {ye:.9g}) m; plant and controller must have the same l and d"
            )

    def _predict(self, xb, yb, xe, ye, theta_e, q1, q2, h):
        """Plant outputs at t + h from those at t under the command acting over [t, t + h]."""
        pp = self._plant_model
        pose = forward(pp.geometry, q1, q2)
        self._check_consistent(pose, xe, ye)
        q3 = theta_e - pose.phi1  # theta_e = phi1 + q3
        s = plant.step(pp, plant.PlantState(q1, q2, q3, xb, yb), *self.state.last_q_dot, h)
        y = plant.outputs(pp, s)
        return y.xb, y.yb, y.xe, y.ye, y.theta_e, y.q1, y.q2

    def _command(self, xb, yb, xe, ye, theta_e, q1, q2, h) -> Command:
        p, st = self.params, self.state
        xi = (xb, yb, xe - p.x_g, ye - p.y_g)  # eq. 15
        tau = theta_e  # eq. 16
        chi_norm = math.sqrt(xi[0] ** 2 + xi[1] ** 2 + xi[2] ** 2 + xi[3] ** 2 + tau * tau)  # |chi|, eq. 10

        if st.converged and chi_norm > p.eps_stop:  # moved off the goal since the stop: start over
            st.started = st.converged = False
        if not st.started:
            st.started = True
            if chi_norm <= p.eps_stop:
                st.converged = True
            else:
                st.phase = 1
        if st.phase == 1 and tau > 0.0 and (
            tau >= p.tau_max or self.predicted_landing(xi, tau) <= p.turn_margin * p.eps_stop
        ):
            st.phase, st.switches = -1, st.switches + 1
        elif st.phase == -1 and tau <= LAND_TOL:
            if chi_norm <= p.eps_stop:
                st.phase, st.converged = 0, True
            else:
                st.phase, st.switches = 1, st.switches + 1

        if st.phase == 0:
            return Command(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, st.switches, chi_norm, st.converged)
        if st.phase == 1:
            k, mu3 = self._kp, p.mu3_max
        else:
            k, mu3 = self._km, -min(p.mu3_max, tau / h)  # land on tau = 0 exactly
        mu1 = -(k[0][0] * xi[0] + k[0][1] * xi[1] + k[0][2] * xi[2] + k[0][3] * xi[3])
        mu2 = -(k[1][0] * xi[0] + k[1][1] * xi[1] + k[1][2] * xi[2] + k[1][3] * xi[3])
        pose = forward(p.geometry, q1, q2)
        if not p.command_delay:  # (predicted inputs are consistent by construction)
            self._check_consistent(pose, xe, ye)
        q1_dot, q2_dot = joint_speeds(pose, mu1 * mu3, mu2 * mu3, p.min_margin)  # eq. 22-24
        phi1_next = forward(p.geometry, q1 + q1_dot * h, q2 + q2_dot * h).phi1
        q3_dot = mu3 - (phi1_next - pose.phi1) / h  # eq. 26-27 with theta_e = phi1 + q3
        return Command(q1_dot, q2_dot, q3_dot, mu1, mu2, mu3, st.phase, st.switches, chi_norm, st.converged)


def _check_plant_inputs(g: Geometry, xb, yb, xe, ye, theta_e, q1, q2, h) -> None:
    """Refuse inputs that cannot be a state of the plant: not finite, beyond its reach, absurd angles."""
    reach = 2.0 * g.l + g.d  # m: no point of the plant (or a ball on its board) is this far out
    for name, value, limit, unit in (("xb", xb, reach, "m"), ("yb", yb, reach, "m"), ("xe", xe, reach, "m"),
                                     ("ye", ye, reach, "m"), ("theta_e", theta_e, ANGLE_LIMIT, "rad"),
                                     ("q1", q1, ANGLE_LIMIT, "rad"), ("q2", q2, ANGLE_LIMIT, "rad")):
        if not -limit <= value <= limit:
            raise ValueError(f"input {name} = {value!r} {unit}: must be finite and within +/-{limit:g} {unit}")
    if not 0.0 < h < math.inf:
        raise ValueError(f"h = {h!r} s: must be finite and > 0")
