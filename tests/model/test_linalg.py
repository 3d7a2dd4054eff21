"""Plain-Python linear algebra (linalg.py) against numpy on random small matrices.

Tolerances are relative to the sizes involved: |a x - b| to |a| |x|, eigenpairs to |a|, each a
few hundred units of roundoff at most (eps = 2.2e-16)."""

import numpy as np
import pytest

from ballplate.model import linalg

TOL = 1e-12
SIZES = (1, 2, 3, 4, 5, 8)


def random_matrices(n, count, seed, complex_=False):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        a = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-3, 3)
        yield a + 1j * rng.normal(size=(n, n)) * np.abs(a).max() if complex_ else a


@pytest.mark.parametrize("n", SIZES + (16,))
def test_solve_and_inv_against_numpy(n):
    rng = np.random.default_rng(n)
    for a in random_matrices(n, 40, seed=n):
        b = rng.normal(size=(n, 3))
        x = np.array(linalg.solve(a.tolist(), b.tolist()))
        assert np.abs(a @ x - b).max() <= TOL * np.abs(a).max() * np.abs(x).max()
        expected = np.linalg.solve(a, b)
        assert np.abs(x - expected).max() <= TOL * np.linalg.cond(a) * np.abs(expected).max()
        vector = np.array(linalg.solve(a.tolist(), b[:, 0].tolist()))
        assert vector.shape == (n,) and np.array_equal(vector, x[:, 0])
        ainv = np.array(linalg.inv(a.tolist()))
        assert np.abs(ainv @ a - np.eye(n)).max() <= TOL * np.abs(ainv).max() * np.abs(a).max()


def test_solve_works_on_complex_matrices_and_refuses_a_singular_one():
    a = next(random_matrices(4, 1, seed=3, complex_=True))
    b = np.arange(4.0) + 1j
    x = np.array(linalg.solve(a.tolist(), b.tolist()))
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=0, atol=TOL * np.abs(x).max() * np.linalg.cond(a))
    with pytest.raises(ValueError, match="singular"):
        linalg.solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 0.0])


def test_matmul_transpose_and_dot():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(3, 4)), rng.normal(size=(4, 2))
    np.testing.assert_allclose(linalg.matmul(a.tolist(), b.tolist()), a @ b, rtol=1e-15, atol=1e-15)
    assert linalg.transpose(a.tolist()) == a.T.tolist()
    np.testing.assert_allclose(linalg.matvec(a.tolist(), b[:, 0].tolist()), a @ b[:, 0], rtol=1e-15, atol=1e-15)
    assert linalg.dot([0.1, 0.2, 0.3], [1.0, 1.0, 1.0]) == (0.1 + 0.2) + 0.3  # left to right, no compensation


def check_eigenpairs(a, lam, v):
    """a v_k = lam_k v_k with |v_k| = 1, and the eigenvalues numpy's (as a set)."""
    lam, v = np.array(lam), np.array(v)
    size = np.abs(a).max()
    assert np.abs(a @ v - v * lam).max() <= TOL * size
    np.testing.assert_allclose(np.linalg.norm(v, axis=0), 1.0, rtol=0, atol=1e-14)
    expected = np.linalg.eigvals(a)
    # the eigenvalues as a set: each of ours has one of numpy's near it, and the other way round
    for ours, theirs in ((lam, expected), (expected, lam)):
        for x in ours:
            assert np.abs(theirs - x).min() <= TOL * size  # (these are well conditioned: at most 5e-15 here)
    return lam, v


@pytest.mark.parametrize("n", SIZES)
def test_eig_of_random_real_matrices_has_numpys_eigenvalues_and_true_eigenvectors(n):
    pairs = 0
    for a in random_matrices(n, 60, seed=10 + n):
        lam, v = check_eigenpairs(a, *linalg.eig(a.tolist()))
        pairs += int(np.sum(np.abs(lam.imag) > 1e-6))
        # eigvals is eig's eigenvalues
        assert linalg.eigvals(a.tolist()) == lam.tolist()
    assert n < 2 or pairs > 0  # complex pairs were among them


@pytest.mark.parametrize("n", SIZES)
def test_eig_of_random_complex_matrices(n):
    for a in random_matrices(n, 30, seed=20 + n, complex_=True):
        check_eigenpairs(a, *linalg.eig(a.tolist()))


@pytest.mark.parametrize(
    "a",
    [
        [[0.0, -1.0], [1.0, 0.0]],  # +-i: a pair on the imaginary axis
        [[2.0, 0.0], [0.0, 2.0]],  # a double eigenvalue, diagonal
        [[1.0, 1.0], [0.0, 1.0]],  # a Jordan block (one eigenvector: both columns along it)
        [[0.0, 0.0], [0.0, 0.0]],
        [[0.0, -0.5, 0, 0], [0.5, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]],  # A of the time-state form
    ],
)
def test_eig_of_special_matrices(a):
    a = np.array(a, dtype=float)
    lam, v = linalg.eig(a.tolist())
    assert np.abs(a @ np.array(v) - np.array(v) * np.array(lam)).max() <= 1e-14 * max(1.0, np.abs(a).max())
    np.testing.assert_allclose(np.sort_complex(np.array(lam)), np.sort_complex(np.linalg.eigvals(a)), atol=1e-7)


def test_a_double_real_eigenvalue_of_a_rotation_symmetric_matrix_gets_independent_eigenvectors():
    """The real form of a complex 2 x 2 matrix with a real eigenvalue (as the closed loop of the
    gentlest design of the family, -sqrt(2) twice): V stays well conditioned."""
    m = np.array([[-1.0 + 0.5j, 0.3], [0.2j, -2.0]])
    m -= (np.linalg.eigvals(m)[0].imag) * 1j * np.eye(2)  # shift so that one eigenvalue is real
    real = np.block([[m.real, -m.imag], [m.imag, m.real]])
    lam, v = check_eigenpairs(real, *linalg.eig(real.tolist()))
    assert np.linalg.cond(v) < 1e3


@pytest.mark.parametrize("n", (1, 2, 3, 4, 6, 8))
def test_eigvalsh_against_numpy(n):
    for a in random_matrices(n, 40, seed=30 + n):
        s = a + a.T
        got = linalg.eigvalsh(s.tolist())
        assert got == sorted(got)
        np.testing.assert_allclose(got, np.linalg.eigvalsh(s), rtol=0, atol=TOL * np.abs(s).max())


def test_eigvalsh_of_semidefinite_and_diagonal_matrices():
    c = np.array([[1.0, 0.0, 0.5, 0.0], [0.0, 1.0, 0.0, 0.5]])
    assert linalg.eigvalsh((10.0 * c.T @ c).tolist())[0] == pytest.approx(0.0, abs=1e-14)
    assert linalg.eigvalsh(np.diag([3.0, -1.0, 2.0]).tolist()) == [-1.0, 2.0, 3.0]
    assert linalg.eigvalsh([[0.0, 0.0], [0.0, 0.0]]) == [0.0, 0.0]
