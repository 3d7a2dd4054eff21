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
Plain Python (linalg.py): matrices are tuples of rows, and the FMUs need no numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import linalg
from .declared import Interval, check, var

Rows = tuple[tuple[float, ...], ...]  # a matrix as a tuple of rows (what lq returns)

# Time-state form, eq. 20
A: Rows = (
    (0.0, -0.5, 0.0, 0.0),
    (0.5, 0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0),
)
B: Rows = (
    (-0.5, 0.0),
    (0.0, -0.5),
    (1.0, 0.0),
    (0.0, 1.0),
)
# psi = (xb, yb) + (xe - xg, ye - yg)/2 is moved only by rotating the board (translation leaves it)
C_PSI: Rows = (
    (1.0, 0.0, 0.5, 0.0),
    (0.0, 1.0, 0.0, 0.5),
)
RESIDUAL_TOL = 1e-10  # largest |Riccati residual| accepted, relative to the size of its terms Q and P g P
BALANCE_BAND = 2.0**8  # |Q| and |g| within this factor of each other: the Hamiltonian is not rescaled
SLOWEST_POLE = 1e-3  # per rad of tau: a Hamiltonian eigenvalue with |Re| at or below this is refused (see care)


def _tuples(m: linalg.Matrix) -> Rows:
    return tuple(tuple(float(x) for x in row) for row in m)


# Within these ranges every design is either solved to 1e-10 of scipy's gains or refused because its
# slowest pole would be slower than SLOWEST_POLE (checked on a grid of their corners: tests/model/test_lq.py)
STATE_WEIGHT = Interval(0.0, 1e4)
INPUT_WEIGHT = Interval(1e-4, 1e4)


@dataclass(frozen=True)
class LqWeights:
    """Scalar LQ weights (dimensionless): Q = diag(q_ball I, q_board I) + q_psi C_psi' C_psi, R = r_mu I.

    Weighting psi speeds up the slow closed-loop pair that only rotation can move; docs/model.md
    gives the poles and the trade-off against the pantograph's singularity margin.
    """

    q_ball: float = var(1.0, "1", "LQ state weight on the ball offset (xb, yb)", STATE_WEIGHT)
    q_board: float = var(2.0, "1", "LQ state weight on the board offset (xe - x_g, ye - y_g)", STATE_WEIGHT)
    q_psi: float = var(10.0, "1", "LQ state weight on psi = ball offset + board offset / 2", STATE_WEIGHT)
    r_mu: float = var(1.0, "1", "LQ input weight on (mu1, mu2)", INPUT_WEIGHT)

    def __post_init__(self) -> None:
        check(self)

    def gains(self) -> tuple[Rows, Rows]:
        """The LQ gains (K+, K-) of these weights (`lq_gains`); ValueError naming the weights when
        the design is refused."""
        try:
            return lq_gains(*self.matrices())
        except ValueError as exc:
            raise ValueError(
                f"LQ weights q_ball = {self.q_ball!r}, q_board = {self.q_board!r}, q_psi = {self.q_psi!r}, "
                f"r_mu = {self.r_mu!r}: {exc}"
            ) from None

    def matrices(self) -> tuple[Rows, Rows]:
        """Q (4 x 4) and R (2 x 2), as tuples of rows."""
        diagonal = (self.q_ball, self.q_ball, self.q_board, self.q_board)
        psi = linalg.matmul(linalg.transpose(C_PSI), C_PSI)
        Q = tuple(tuple((diagonal[i] if i == j else 0.0) + self.q_psi * psi[i][j] for j in range(4)) for i in range(4))
        return Q, ((self.r_mu, 0.0), (0.0, self.r_mu))


def lq_weights(
    q_ball: float = LqWeights.q_ball,
    q_board: float = LqWeights.q_board,
    q_psi: float = LqWeights.q_psi,
    r_mu: float = LqWeights.r_mu,
) -> tuple[Rows, Rows]:
    """Q (4 x 4) and R (2 x 2) of `LqWeights(q_ball, q_board, q_psi, r_mu)`."""
    return LqWeights(q_ball, q_board, q_psi, r_mu).matrices()


def _residual(a: linalg.Matrix, g: linalg.Matrix, Q: linalg.Matrix, P: linalg.Matrix) -> list[list[float]]:
    """a' P + P a - P g P + Q (g = b R^-1 b')."""
    ap = linalg.matmul(linalg.transpose(a), P)
    pa = linalg.matmul(P, a)
    pgp = linalg.matmul(linalg.matmul(P, g), P)
    return [[ap[i][j] + pa[i][j] - pgp[i][j] + Q[i][j] for j in range(len(a))] for i in range(len(a))]


def _lyapunov(m: linalg.Matrix, w: linalg.Matrix) -> list[list[float]]:
    """X with m' X + X m + w = 0 (m stable, w symmetric), from its n^2 x n^2 linear system."""
    n = len(m)
    system = [[0.0] * (n * n) for _ in range(n * n)]
    for i in range(n):
        for j in range(n):
            row = system[i * n + j]
            for k in range(n):
                row[k * n + j] += m[k][i]  # (m' X)_ij
                row[i * n + k] += m[k][j]  # (X m)_ij
    x = linalg.solve(system, [-w[i][j] for i in range(n) for j in range(n)])
    return [[0.5 * (x[i * n + j] + x[j * n + i]) for j in range(n)] for i in range(n)]


def balance(Q: linalg.Matrix, g: linalg.Matrix) -> float:
    """The factor s (a power of 2) by which the Hamiltonian's coupling blocks are rescaled,
    [[a, -g s], [-Q / s, -a']] = T^-1 H T with T = diag(I, s I): 1 while |Q| and |g| are within
    BALANCE_BAND of each other, else the one that makes them alike. Scaling Q and R together by c
    scales s by c, so the rescaled Hamiltonian, its eigenvalues and the gains do not change."""
    q, r = linalg.max_abs(Q), linalg.max_abs(g)
    if q == 0.0 or r == 0.0 or 1.0 / BALANCE_BAND <= q / r <= BALANCE_BAND:
        return 1.0
    return 2.0 ** round(0.5 * math.log2(q / r))


def care(a: linalg.Matrix, b: linalg.Matrix, Q: linalg.Matrix, R: linalg.Matrix) -> Rows:
    """Stabilising solution P of the continuous algebraic Riccati equation
    a' P + P a - P b R^-1 b' P + Q = 0: P = s U2 U1^-1 from the eigenvectors (U1; U2) of the
    Hamiltonian [[a, -g s], [-Q / s, -a']] (g = b R^-1 b', s from `balance`) for its stable
    eigenvalues, then one Newton-Kleinman step, (a - g P)' P+ + P+ (a - g P) + Q + P g P = 0, kept when it
    lowers the residual.

    Plain Python (linalg.py), so that python-control and scipy.linalg are not imported at run time
    (the tests check this against control.lqr and scipy.linalg.solve_continuous_are). Both refusals
    are scale-invariant (Q and R scaled together give the same gains and the same verdict): ValueError
    when the Hamiltonian has an eigenvalue with |Re| <= SLOWEST_POLE (its eigenvalues are the closed
    loop's poles and their mirror images: such a design has no stabilising solution, when Q leaves a
    mode of a unobserved or (a, b) is not stabilisable, or one whose slowest mode would not converge
    in any excursion), or when the residual is not small (> RESIDUAL_TOL times the size of its terms
    Q and P g P: the weights make the equation too ill-conditioned to solve accurately).
    """
    n = len(a)
    g = linalg.matmul(b, linalg.solve(R, linalg.transpose(b)))
    s = balance(Q, g)
    hamiltonian = [list(a[i]) + [-x * s for x in g[i]] for i in range(n)] + [
        [-x / s for x in Q[i]] + [-a[j][i] for j in range(n)] for i in range(n)
    ]
    try:
        lam, vec = linalg.eig(hamiltonian)
    except ArithmeticError as exc:  # the QR iteration did not converge
        raise ValueError(f"LQ design: {exc}") from exc
    stable = [k for k in range(2 * n) if lam[k].real < -SLOWEST_POLE]
    if len(stable) != n or any(abs(x.real) <= SLOWEST_POLE for x in lam):
        raise ValueError(
            f"LQ design: the closed loop would have a pole with |Re| <= {SLOWEST_POLE:g} per rad of tau (the "
            "Hamiltonian's eigenvalue nearest the imaginary axis): no stabilising solution (Q leaves a mode of A "
            "unobserved, or (A, B) is not stabilisable), or one too slow to converge in any excursion"
        )
    u1t = [[vec[i][k] for i in range(n)] for k in stable]  # U1', U2'
    u2t = [[vec[n + i][k] for i in range(n)] for k in stable]
    pt = linalg.solve(u1t, u2t)  # (U2 U1^-1)'
    P = [[s * (0.5 * (pt[j][i].real + pt[i][j].real)) for j in range(n)] for i in range(n)]
    error = linalg.max_abs(_residual(a, g, Q, P))
    closed = [[a[i][j] - linalg.dot(g[i], [P[k][j] for k in range(n)]) for j in range(n)] for i in range(n)]
    pgp = linalg.matmul(linalg.matmul(P, g), P)
    try:
        polished = _lyapunov(closed, [[Q[i][j] + pgp[i][j] for j in range(n)] for i in range(n)])
    except ValueError:  # a singular Lyapunov system: no polish
        polished = None
    if polished is not None:
        polished_error = linalg.max_abs(_residual(a, g, Q, polished))
        if polished_error < error:
            P, error = polished, polished_error
    size = max(linalg.max_abs(Q), linalg.max_abs(linalg.matmul(linalg.matmul(P, g), P)))
    if not error <= RESIDUAL_TOL * size:
        raise ValueError(
            f"LQ design: the Riccati equation is solved only to a residual of {error:.3g} against terms of "
            f"{size:.3g}: the weights make it too ill-conditioned to solve accurately"
        )
    return _tuples(P)


def _checked(m):
    """m as rows of floats and its shape (as numpy reports it); rows () when m is no matrix."""
    try:
        rows = [[float(x) for x in row] for row in m]
    except TypeError:  # a number, or a vector
        return (), ((len(m),) if hasattr(m, "__len__") else ())
    widths = {len(row) for row in rows}
    return rows, ((len(rows), *widths) if len(widths) <= 1 else f"ragged rows of lengths {sorted(widths)}")


def lq_gains(Q: linalg.Matrix, R: linalg.Matrix) -> tuple[Rows, Rows]:
    """LQ gains (K+, K-), each 2 x 4 as tuples of rows, for tau increasing and tau decreasing; mu = -K xi.

    K = R^-1 B' P with P from `care` on (A, B) and on (-A, -B) (the same as control.lqr).
    Q (4 x 4) and R (2 x 2) may be any sequences of rows (tuples, lists, arrays).
    Raises ValueError when Q is not symmetric positive semidefinite or R not positive definite.
    """
    Q, q_shape = _checked(Q)
    R, r_shape = _checked(R)
    if q_shape != (4, 4) or r_shape != (2, 2):
        raise ValueError(f"Q must be 4 x 4 and R 2 x 2, got {q_shape} and {r_shape}")
    if not all(math.isfinite(x) for m in (Q, R) for row in m for x in row):
        raise ValueError("LQ weights must be finite")
    for m in (Q, R):  # as numpy.allclose(m, m')
        if any(abs(m[i][j] - m[j][i]) > 1e-8 + 1e-5 * abs(m[j][i]) for i in range(len(m)) for j in range(len(m))):
            raise ValueError("LQ weights Q and R must be symmetric")
    q_min, r_min = linalg.eigvalsh(Q)[0], linalg.eigvalsh(R)[0]
    if q_min < 0.0 or r_min <= 0.0:
        raise ValueError(
            f"LQ weights: Q must be positive semidefinite (smallest eigenvalue {q_min:.3g}) "
            f"and R positive definite (smallest eigenvalue {r_min:.3g})"
        )
    minus_a = [[-x for x in row] for row in A]
    minus_b = [[-x for x in row] for row in B]
    bt = linalg.transpose(B)
    k_plus = linalg.solve(R, linalg.matmul(bt, care(A, B, Q, R)))
    k_minus = linalg.solve(R, linalg.matmul(linalg.transpose(minus_b), care(minus_a, minus_b, Q, R)))
    return _tuples(k_plus), _tuples(k_minus)


def closed_loop(k: linalg.Matrix) -> list[list[float]]:
    """A - B K (4 x 4) for a gain K (2 x 4)."""
    bk = linalg.matmul(B, k)
    return [[A[i][j] - bk[i][j] for j in range(4)] for i in range(4)]


def closed_loop_poles(k_plus: linalg.Matrix, k_minus: linalg.Matrix) -> tuple[tuple[complex, ...], tuple[complex, ...]]:
    """Closed-loop poles per radian of the phase's own time axis (tau for +1, s = -tau for -1)."""
    minus = [[-x for x in row] for row in closed_loop(k_minus)]
    return tuple(linalg.eigvals(closed_loop(k_plus))), tuple(linalg.eigvals(minus))
