"""The time-state form (eq. 20) and its LQ design for tau running forward and backward.

Coordinates (eq. 15-16): xi = (xb, yb, xe - xg, ye - yg) in m, tau = theta_e in rad.
Time-state control form (eq. 20-21), exact for this system:

    d xi / d tau = A xi + B (mu1, mu2),     d tau / dt = mu3.

Two LQ gains, mu = -K xi:
- tau increasing (phase +1): design on (A, B); closed loop d xi/d tau = (A - B K+) xi.
- tau decreasing (phase -1): with s = -tau the model reads d xi/ds = -A xi - B mu, so the gain is
  designed on (-A, -B); closed loop d xi/ds = -(A - B K-) xi, stable as s grows (tau falls).
Using one gain for both phases would make the return retrace the outbound path.

The Riccati solver is apart from the design (as python-control's `lqr` calls `mateqn.care`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


@dataclass(frozen=True)
class LqWeights:
    """Scalar LQ weights (dimensionless): Q = diag(q_ball I, q_board I) + q_psi C_psi' C_psi, R = r I.

    Weighting psi speeds up the slow closed-loop pair that only rotation can move; docs/model.md
    gives the poles and the trade-off against the pantograph's singularity margin.
    """

    q_ball: float = 1.0
    q_board: float = 2.0
    q_psi: float = 10.0
    r: float = 1.0

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Q (4 x 4) and R (2 x 2)."""
        Q = np.diag([self.q_ball, self.q_ball, self.q_board, self.q_board]) + self.q_psi * C_PSI.T @ C_PSI
        return Q, self.r * np.eye(2)


def lq_weights(q_ball: float = LqWeights.q_ball, q_board: float = LqWeights.q_board,
               q_psi: float = LqWeights.q_psi, r: float = LqWeights.r) -> tuple[np.ndarray, np.ndarray]:
    """Q (4 x 4) and R (2 x 2) of `LqWeights(q_ball, q_board, q_psi, r)`."""
    return LqWeights(q_ball, q_board, q_psi, r).matrices()


def care(a: np.ndarray, b: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Stabilising solution P of the continuous algebraic Riccati equation
    a' P + P a - P b R^-1 b' P + Q = 0, from the stable invariant subspace of the Hamiltonian.

    numpy only, so that python-control and scipy.linalg are not imported at run time (the tests
    check this against control.lqr). Falls back to scipy.linalg.solve_continuous_are when the
    residual is not small. Raises ValueError when there is no stabilising solution.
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
