"""Dense linear algebra on small matrices in plain Python (the FMUs carry no numpy).

A matrix is a sequence of rows (lists or tuples of float or complex), a vector a sequence of
numbers. Results are new lists. Sizes here are 2 to 16, so the textbook algorithms are used as
they stand: Gaussian elimination with partial pivoting; for eigenvalues the reduction to
Hessenberg form by Householder reflections, then the shifted QR iteration with deflation on
complex numbers (Wilkinson shifts, Givens rotations) to the complex Schur form, and the
eigenvectors by back-substitution on it; for symmetric matrices the cyclic Jacobi method.

Every sum is accumulated left to right in an explicit loop (never the builtin sum(), whose
rounding changed in Python 3.12), so results are the same bits on every Python version.
Quantities are dimensionless here: the units are the caller's.
"""

from __future__ import annotations

import cmath
import math
import numbers
from collections.abc import Sequence

EPS = 2.0**-52  # the spacing of floats at 1
MAX_QR_STEPS = 30  # QR steps allowed per eigenvalue before the iteration gives up
MAX_JACOBI_SWEEPS = 30  # Jacobi sweeps allowed (convergence is quadratic: 5 to 10 are the rule)

Matrix = Sequence[Sequence[complex]]
Vector = Sequence[complex]


def identity(n: int) -> list[list[float]]:
    """The n x n identity."""
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def transpose(a: Matrix) -> list[list]:
    """a' (no complex conjugation)."""
    return [list(column) for column in zip(*a)]


def dot(x: Vector, y: Vector):
    """x . y = x_1 y_1 + x_2 y_2 + ... (no complex conjugation), accumulated left to right."""
    total = 0.0
    for xi, yi in zip(x, y):
        total += xi * yi
    return total


def matvec(a: Matrix, x: Vector) -> list:
    """a x."""
    return [dot(row, x) for row in a]


def matmul(a: Matrix, b: Matrix) -> list[list]:
    """a b."""
    columns = list(zip(*b))
    return [[dot(row, column) for column in columns] for row in a]


def add(a: Matrix, b: Matrix, scale: float = 1.0) -> list[list]:
    """a + scale b."""
    return [[x + scale * y for x, y in zip(ra, rb)] for ra, rb in zip(a, b)]


def max_abs(a: Matrix) -> float:
    """The largest |a_ij| (0 for an empty matrix)."""
    return max((abs(x) for row in a for x in row), default=0.0)


def solve(a: Matrix, b: Matrix | Vector) -> list:
    """x with a x = b for a square a, by Gaussian elimination with partial pivoting; b a matrix
    (x then one column per column of b) or a vector. Raises ValueError when a is singular."""
    n = len(a)
    vector = len(b) > 0 and isinstance(b[0], numbers.Number)
    rhs = [[bi] for bi in b] if vector else [list(row) for row in b]
    if any(len(row) != n for row in a) or len(rhs) != n:
        raise ValueError(
            f"solve: a must be square and b have as many rows, got {n} x {len(a[0]) if n else 0} and {len(rhs)} rows"
        )
    m = [list(row) + r for row, r in zip(a, rhs)]
    width = len(m[0]) if n else 0
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(m[i][k]))
        if m[p][k] == 0.0:
            raise ValueError("solve: the matrix is singular")
        m[k], m[p] = m[p], m[k]
        pivot = m[k]
        for i in range(k + 1, n):
            f = m[i][k] / pivot[k]
            if f != 0.0:
                row = m[i]
                for j in range(k, width):
                    row[j] -= f * pivot[j]
    x = [[0.0] * (width - n) for _ in range(n)]
    for i in range(n - 1, -1, -1):
        row = m[i]
        for j in range(width - n):
            s = row[n + j]
            for k in range(i + 1, n):
                s -= row[k] * x[k][j]
            x[i][j] = s / row[i]
    return [xi[0] for xi in x] if vector else x


def inv(a: Matrix) -> list[list]:
    """a^-1 (ValueError when a is singular)."""
    return solve(a, identity(len(a)))


def _norm(x: Vector) -> float:
    """Euclidean norm of a real or complex vector."""
    total = 0.0
    for xi in x:
        total += xi.real * xi.real + xi.imag * xi.imag
    return math.sqrt(total)


def hessenberg(a: Matrix) -> tuple[list[list[complex]], list[list[complex]]]:
    """(h, q) with a = q h q^H, h upper Hessenberg (zero below the first subdiagonal) and q unitary,
    by Householder reflections."""
    n = len(a)
    h = [[complex(x) for x in row] for row in a]
    q = [[complex(x) for x in row] for row in identity(n)]
    for k in range(n - 2):
        x = [h[i][k] for i in range(k + 1, n)]
        alpha = _norm(x)
        if alpha == 0.0:
            continue
        phase = x[0] / abs(x[0]) if x[0] != 0 else 1.0
        x[0] += phase * alpha  # v = x + e^(i arg x0) |x| e1: no cancellation
        scale = _norm(x)
        v = [xi / scale for xi in x]
        # h <- (I - 2 v v^H) h (I - 2 v v^H), q <- q (I - 2 v v^H); v lives on rows/columns k+1..n-1
        for j in range(n):
            s = 0j
            for i, vi in enumerate(v):
                s += vi.conjugate() * h[k + 1 + i][j]
            for i, vi in enumerate(v):
                h[k + 1 + i][j] -= 2.0 * vi * s
        for m in (h, q):
            for row in m:
                s = 0j
                for i, vi in enumerate(v):
                    s += row[k + 1 + i] * vi
                for i, vi in enumerate(v):
                    row[k + 1 + i] -= 2.0 * s * vi.conjugate()
        for i in range(k + 2, n):
            h[i][k] = 0j
    return h, q


def _rotation(x: complex, y: complex) -> tuple[float, complex]:
    """(c, s), c real, with [[c, s], [-conj(s), c]] unitary and taking (x, y) to (r, 0)."""
    r = math.hypot(abs(x), abs(y))
    if r == 0.0:
        return 1.0, 0j
    if x == 0:
        return 0.0, 1 + 0j
    return abs(x) / r, (x / abs(x)) * y.conjugate() / r


def schur(a: Matrix) -> tuple[list[list[complex]], list[list[complex]]]:
    """(t, z) with a = z t z^H, t upper triangular (the eigenvalues on its diagonal) and z unitary:
    the Hessenberg form, then implicit single-shift QR steps with Wilkinson shifts, deflating at
    every negligible subdiagonal entry. Raises ArithmeticError if it does not converge."""
    t, z = hessenberg(a)
    n = len(t)
    hi, iterations = n - 1, 0
    while hi > 0:
        lo = hi  # the active block is lo..hi: find the last negligible subdiagonal entry
        while lo > 0:
            size = abs(t[lo - 1][lo - 1]) + abs(t[lo][lo])
            if size == 0.0:
                size = max_abs(t)
            if abs(t[lo][lo - 1]) <= EPS * size:
                t[lo][lo - 1] = 0j
                break
            lo -= 1
        if lo == hi:  # t[hi][hi] has converged
            hi, iterations = hi - 1, 0
            continue
        iterations += 1
        if iterations > MAX_QR_STEPS:
            raise ArithmeticError("eig: the QR iteration did not converge")
        p, q, r, s = t[hi - 1][hi - 1], t[hi - 1][hi], t[hi][hi - 1], t[hi][hi]
        if iterations % 10 == 0:  # exceptional shift, should the iteration cycle
            shift = s + 0.75 * abs(r)
        else:  # Wilkinson: the eigenvalue of the trailing 2 x 2 block nearer to its last entry
            half = 0.5 * (p - s)
            root = cmath.sqrt(half * half + q * r)
            if (half.conjugate() * root).real < 0.0:
                root = -root
            denominator = half + root
            shift = s - (q * r / denominator if denominator != 0 else 0j)
        x, y = t[lo][lo] - shift, t[lo + 1][lo]
        for k in range(lo, hi):
            c, sn = _rotation(x, y)
            cs = sn.conjugate()
            for j in range(max(lo, k - 1), n):  # rows k, k+1 from the left
                a1, a2 = t[k][j], t[k + 1][j]
                t[k][j], t[k + 1][j] = c * a1 + sn * a2, c * a2 - cs * a1
            for m, rows in ((t, range(min(k + 2, hi) + 1)), (z, range(n))):  # columns k, k+1 from the right
                for i in rows:
                    a1, a2 = m[i][k], m[i][k + 1]
                    m[i][k], m[i][k + 1] = c * a1 + cs * a2, c * a2 - sn * a1
            if k > lo:
                t[k + 1][k - 1] = 0j
            if k + 1 < hi:
                x, y = t[k + 1][k], t[k + 2][k]
    for i in range(n):
        for j in range(i):
            t[i][j] = 0j
    return t, z


def eig(a: Matrix) -> tuple[list[complex], list[list[complex]]]:
    """Eigenvalues lam and eigenvectors (the columns of v, each of unit Euclidean norm) of a square
    matrix, a v[:, k] = lam[k] v[:, k], from the complex Schur form a = z t z^H: t y = lam_k y by
    back-substitution (y_k = 1, y_j = 0 beyond k), v = z y. The eigenvalues of a real matrix are
    computed in complex arithmetic, so a real one may carry an imaginary part of round-off size
    and a conjugate pair need not be exactly conjugate."""
    t, z = schur(a)
    n = len(t)
    lam = [t[k][k] for k in range(n)]
    smallest = max(EPS * max_abs(t), 1e-300)
    v = [[0j] * n for _ in range(n)]
    for k in range(n):
        y = [0j] * n
        y[k] = 1 + 0j
        for j in range(k - 1, -1, -1):
            s = 0j
            for m in range(j + 1, k + 1):
                s += t[j][m] * y[m]
            d = t[j][j] - lam[k]
            if abs(d) < smallest:  # a repeated eigenvalue: perturb, as LAPACK's ztrevc does
                d = smallest
            y[j] = -s / d
        x = [dot(row[: k + 1], y[: k + 1]) for row in z]
        scale = _norm(x)
        for i in range(n):
            v[i][k] = x[i] / scale
    return lam, v


def eigvals(a: Matrix) -> list[complex]:
    """The eigenvalues of a square matrix (the diagonal of its complex Schur form)."""
    t, _ = schur(a)
    return [t[k][k] for k in range(len(t))]


def _nans_last(x: float) -> tuple[bool, float]:
    """A total order for sorting floats: ascending, NaNs after every number. Plain sorted() leaves NaNs
    where its merge happens to compare them, which differs between Python versions (3.13's runs)."""
    return (x != x, x)


def eigvalsh(a: Matrix) -> list[float]:
    """The eigenvalues of a real symmetric matrix, ascending (NaNs last, equal values such as 0.0 and -0.0
    in their order), by cyclic Jacobi rotations (each one zeroes an off-diagonal pair) until the
    off-diagonal part is negligible."""
    n = len(a)
    m = [[float(x) for x in row] for row in a]
    for _ in range(MAX_JACOBI_SWEEPS):
        off = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                off += m[i][j] * m[i][j]
        diagonal = 0.0
        for i in range(n):
            diagonal += m[i][i] * m[i][i]
        if off <= (EPS * EPS) * diagonal or off == 0.0:
            return sorted((m[i][i] for i in range(n)), key=_nans_last)
        for p in range(n - 1):
            for q in range(p + 1, n):
                if m[p][q] == 0.0:
                    continue
                theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # columns p, q, then rows p, q: m <- J' m J
                    mkp, mkq = m[k][p], m[k][q]
                    m[k][p], m[k][q] = c * mkp - s * mkq, s * mkp + c * mkq
                for k in range(n):
                    mpk, mqk = m[p][k], m[q][k]
                    m[p][k], m[q][k] = c * mpk - s * mqk, s * mpk + c * mqk
                m[p][q] = m[q][p] = 0.0
    raise ArithmeticError("eigvalsh: the Jacobi iteration did not converge")
