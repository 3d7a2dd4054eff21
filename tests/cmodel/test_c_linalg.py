"""cmodel/linalg.c computes what model/linalg.py computes, bit for bit, and refuses with the same
exceptions: each function against its Python twin on seeded random matrices of every size the model
uses (2: R; 4: Q, the closed loops and their eigenvectors; 8: the Hamiltonians; 16: the Lyapunov
systems), real and complex as the model calls them, on the model's own matrices, and on the special
ones (repeated eigenvalues, zeros of both signs, infinities, NaNs, singular matrices). The bindings
and the comparisons are in tests/helpers/lq_cases.py."""

import math
import random

import pytest

from ballplate.fmu import toolchain
from ballplate.model import linalg, lq, schedule
from helpers import lq_cases as cases

SEED = 20260612
MODEL_SIZES = (2, 4, 8, 16)
SIZES = (1, 2, 3, 4, 5, 8, 16)
SPECIAL = [0.0, -0.0, 1.0, -1.0, 0.5, -2.0, 1e-300, 5e-324, 1e300, math.inf, -math.inf, math.nan]


@pytest.fixture(scope="module")
def lib(tmp_path_factory, c_toolchain):
    tc = c_toolchain
    return cases.Lib(cases.compile_library(tmp_path_factory.mktemp("linalg") / "lq_test.so", toolchain, tc))


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


def real_matrix(r: random.Random, n: int, m: int | None = None) -> list[list[float]]:
    """Gaussian entries times a random magnitude 10**[-3, 3]."""
    scale = 10.0 ** r.uniform(-3.0, 3.0)
    return [[r.gauss(0.0, 1.0) * scale for _ in range(n if m is None else m)] for _ in range(n)]


def complex_matrix(r: random.Random, n: int, m: int | None = None) -> list[list[complex]]:
    re, im = real_matrix(r, n, m), real_matrix(r, n, m)
    return [[complex(x, y) for x, y in zip(a, b)] for a, b in zip(re, im)]


def special_matrix(r: random.Random, n: int, m: int | None = None) -> list[list[float]]:
    """Entries drawn from the special values and small integers (ties, zeros of both signs)."""
    pool = SPECIAL + [float(k) for k in range(-3, 4)]
    return [[r.choice(pool) for _ in range(n if m is None else m)] for _ in range(n)]


def sparse_matrix(r: random.Random, n: int) -> list[list[float]]:
    """Mostly zeros and small integers: exact zeros and ties in the QR iteration, and (in about 3 in
    100) the exceptional shifts of a stalling one."""
    return [[r.choice([0.0, 0.0, 0.0, 1.0, -1.0, 2.0]) for _ in range(n)] for _ in range(n)]


def signed_zero_matrix(r: random.Random, n: int) -> list[list[complex]]:
    """Complex entries whose parts are often zeros of either sign."""
    pool = [0j, complex(-0.0, -0.0), complex(0.0, -0.0), complex(-0.0, 0.0), 1 + 0j, -1 + 0j, 1j, -1j, 1 + 1j, 2 - 0j]
    pool += [complex(1.0, -0.0), complex(-0.0, 1.0)]
    return [[r.choice(pool) for _ in range(n)] for _ in range(n)]


def designs() -> list[lq.LqWeights]:
    """The fixed design (the default weights) and every design of the family."""
    return [lq.LqWeights(), *schedule.FAMILY]


def closed_loops() -> list[list[list[float]]]:
    """A - B K+, A - B K- and -(A - B K-) of every design: the matrices Modes and closed_loop_poles take."""
    loops = []
    for w in designs():
        k_plus, k_minus = w.gains()
        minus = lq.closed_loop(k_minus)
        loops += [lq.closed_loop(k_plus), minus, [[-x for x in row] for row in minus]]
    return loops


def hamiltonians() -> list[list[list[float]]]:
    """The Hamiltonians care builds for every design, tau up and down (as lq.care builds them)."""
    found = []
    minus_a, minus_b = [[-x for x in row] for row in lq.A], [[-x for x in row] for row in lq.B]
    for w in designs():
        Q, R = w.matrices()
        for a, b in ((lq.A, lq.B), (minus_a, minus_b)):
            g = linalg.matmul(b, linalg.solve(R, linalg.transpose(b)))
            s = lq.balance(Q, g)
            found.append(
                [list(a[i]) + [-x * s for x in g[i]] for i in range(4)]
                + [[-x / s for x in Q[i]] + [-a[j][i] for j in range(4)] for i in range(4)]
            )
    return found


SPECIAL_SQUARES = [
    [[0.0, -1.0], [1.0, 0.0]],  # +-i
    [[2.0, 0.0], [0.0, 2.0]],  # a double eigenvalue, diagonal
    [[1.0, 1.0], [0.0, 1.0]],  # a Jordan block: eig's perturbed back-substitution
    [[0.0, 0.0], [0.0, 0.0]],
    [[-0.0, -0.0], [-0.0, -0.0]],
    [[5.0]],
    [[-0.0]],
    [list(row) for row in lq.A],  # the time-state form: a double eigenvalue 0
    [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],  # a cyclic permutation: cube roots of 1
    [[1.0, 1.0, 0.0, 0.0], [0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.0, 1.0]],  # Jordan 4
    [[1.0 if j == i + 1 else 0.0 for j in range(8)] for i in range(8)],  # nilpotent shift
    [[3.0 if i == j else 0.0 for j in range(5)] for i in range(5)],  # a multiple of the identity
    [[1e-300, 1.0], [1e-300, 1e-300]],
    [[5e-324, 5e-324], [-5e-324, 5e-324]],  # subnormal
    [[1e300, 1e300], [-1e300, 1e300]],
    [[1e200, 2e200, 0.0], [3e200, 1e200, 1e200], [0.0, 1e200, 2e200]],  # squares overflow in the norm
]


def test_the_structs_are_as_the_binding_restates_them(lib):
    assert lib.layout() == (16, 4 + cases.MODEL_MESSAGE_SIZE, 4, 32)


# ---- products, sums and norms -------------------------------------------------------------------


def test_identity_and_transpose_are_pythons(lib):
    assert cases.differences(linalg.identity, lib.identity, [(n,) for n in SIZES]) == []
    r = rng("transpose")
    shapes = [(n, m) for n in SIZES for m in (1, 2, 4, 16)]
    matrices = [real_matrix(r, n, m) for n, m in shapes] + [special_matrix(r, n, m) for n, m in shapes]
    assert cases.differences(linalg.transpose, lib.transpose, [(a,) for a in matrices]) == []


def test_dot_of_floats_and_of_complex_numbers_is_pythons_left_to_right_sum(lib):
    r = rng("dot")
    real = [(real_matrix(r, 1, n)[0], real_matrix(r, 1, n)[0]) for n in SIZES for _ in range(20)]
    real += [(special_matrix(r, 1, n)[0], special_matrix(r, 1, n)[0]) for n in SIZES for _ in range(20)]
    real += [([0.1, 0.2, 0.3], [1.0, 1.0, 1.0]), ([-0.0], [1.0]), ([-0.0, -0.0], [1.0, 1.0])]
    assert cases.differences(linalg.dot, lib.dot, real) == []
    both = [(complex_matrix(r, 1, n)[0], complex_matrix(r, 1, n)[0]) for n in SIZES for _ in range(20)]
    both += [([complex(-0.0, -0.0)], [complex(1.0, 0.0)]), ([complex(1.0, -0.0)], [complex(-0.0, 1.0)])]
    assert all(type(linalg.dot(x, y)) is complex for x, y in both)
    assert cases.differences(linalg.dot, lib.dot_complex, both) == []


def test_matvec_matmul_and_add_are_pythons(lib):
    r = rng("products")
    shapes = [(n, m, p) for n in (1, 2, 4, 8) for m in (1, 2, 4, 16) for p in (1, 2, 4)]
    pairs = [(real_matrix(r, n, m), real_matrix(r, m, p)) for n, m, p in shapes]
    pairs += [(special_matrix(r, n, m), special_matrix(r, m, p)) for n, m, p in shapes]
    assert cases.differences(linalg.matmul, lib.matmul, pairs) == []
    vectors = [(a, [row[0] for row in b]) for a, b in pairs]
    assert cases.differences(linalg.matvec, lib.matvec, vectors) == []
    sums = [(a, real_matrix(r, len(a), len(a[0])), r.choice([1.0, -1.0, 0.5, -0.0, 1e300])) for a, _ in pairs]
    sums += [(a, special_matrix(r, len(a), len(a[0]))) for a, _ in pairs]  # scale's default 1.0
    assert cases.differences(linalg.add, lib.add, sums) == []


def test_max_abs_is_pythons_max_nan_first_or_later(lib):
    r = rng("max_abs")
    matrices = [real_matrix(r, n, m) for n in SIZES for m in (1, 4)] + [special_matrix(r, n) for n in SIZES * 5]
    matrices += [[[math.nan, 1.0]], [[1.0, math.nan]], [[-0.0, 0.0]], [[0.0, -0.0]], [[-math.inf, math.nan]]]
    assert cases.differences(linalg.max_abs, lib.max_abs, [(a,) for a in matrices]) == []
    assert lib.max_abs([]) == linalg.max_abs([]) == 0.0


def test_max_abs_of_complex_numbers_is_pythons_and_refuses_an_overflowing_abs(lib):
    r = rng("max_abs complex")
    matrices = [complex_matrix(r, n) for n in SIZES] + [[[complex(math.nan, 1.0), complex(math.inf, math.nan)]]]
    assert cases.differences(linalg.max_abs, lib.max_abs_complex, [(a,) for a in matrices]) == []
    huge = [[complex(1.0, 0.0), complex(1.5e308, 1.5e308)]]
    assert cases.outcome(linalg.max_abs, huge) == ("ArithmeticError", "absolute value too large")
    assert cases.differences(linalg.max_abs, lib.max_abs_complex, [(huge,)]) == []


# ---- solve and inv ------------------------------------------------------------------------------


@pytest.mark.parametrize("n", SIZES)
def test_solve_of_floats_is_pythons_for_a_matrix_or_a_vector(lib, n):
    r = rng(f"solve {n}")
    systems = [(real_matrix(r, n), real_matrix(r, n, m)) for m in (1, 2, 4, n) for _ in range(10)]
    systems += [(a, [row[0] for row in b]) for a, b in systems[:10]]  # b a vector: x a vector
    systems += [(special_matrix(r, n), special_matrix(r, n, 2)) for _ in range(20)]
    assert cases.differences(linalg.solve, lib.solve, systems) == []


@pytest.mark.parametrize("n", SIZES)
def test_solve_of_a_complex_matrix_is_pythons_for_complex_and_real_right_hand_sides(lib, n):
    r = rng(f"solve complex {n}")
    systems = [(complex_matrix(r, n), complex_matrix(r, n, m)) for m in (1, 4, n) for _ in range(8)]
    systems += [(complex_matrix(r, n), real_matrix(r, n, m)) for m in (1, n) for _ in range(8)]  # floats mixed in
    systems += [(a, [row[0] for row in b]) for a, b in systems[:5]]
    assert cases.differences(linalg.solve, lib.solve_complex, systems) == []


def test_a_singular_matrix_is_refused_with_pythons_message(lib):
    singular = [[[1.0, 2.0], [2.0, 4.0]], [[0.0, 0.0], [0.0, 0.0]], [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]]
    for a in singular:
        b = [[1.0] for _ in a]
        assert cases.outcome(linalg.solve, a, b) == ("ValueError", "solve: the matrix is singular")
        assert cases.differences(linalg.solve, lib.solve, [(a, b)]) == []
        complex_a = [[complex(x, 0.0) for x in row] for row in a]
        assert cases.differences(linalg.solve, lib.solve_complex, [(complex_a, b)]) == []
    assert cases.differences(linalg.inv, lib.inv, [(a,) for a in singular]) == []


def test_solve_refuses_an_overflowing_abs_of_a_pivot_as_python_does(lib):
    a = [[complex(1.5e308, 1.5e308), complex(1.0, 0.0)], [complex(1.0, 0.0), complex(2.0, 0.0)]]
    assert cases.outcome(linalg.solve, a, [1.0, 2.0]) == ("ArithmeticError", "absolute value too large")
    assert cases.differences(linalg.solve, lib.solve_complex, [(a, [1.0, 2.0])]) == []


@pytest.mark.parametrize("n", SIZES)
def test_inv_of_floats_and_of_complex_matrices_is_pythons(lib, n):
    r = rng(f"inv {n}")
    assert cases.differences(linalg.inv, lib.inv, [(real_matrix(r, n),) for _ in range(20)]) == []
    assert cases.differences(linalg.inv, lib.inv_complex, [(complex_matrix(r, n),) for _ in range(20)]) == []


def test_inv_of_the_eigenvectors_of_every_closed_loop_is_pythons(lib):
    # schedule.Modes: linalg.inv(v) of eig's complex v
    vectors = [linalg.eig(f)[1] for f in closed_loops()]
    assert cases.differences(linalg.inv, lib.inv_complex, [(v,) for v in vectors]) == []


# ---- Hessenberg, Schur, eigenvalues -------------------------------------------------------------


def random_squares(salt: str, sizes=SIZES, count: int = 10) -> list[list[list]]:
    r = rng(salt)
    return [make(r, n) for n in sizes for make in (real_matrix, complex_matrix) for _ in range(count)]


@pytest.mark.parametrize("name", ["hessenberg", "schur"])
def test_hessenberg_and_schur_forms_are_pythons(lib, name):
    matrices = random_squares(name) + SPECIAL_SQUARES + closed_loops() + hamiltonians()
    assert cases.differences(getattr(linalg, name), getattr(lib, name), [(a,) for a in matrices]) == []


@pytest.mark.parametrize("n", SIZES)
def test_eig_and_eigvals_of_random_matrices_are_pythons(lib, n):
    matrices = [(a,) for a in random_squares(f"eig {n}", (n,), 15)]
    assert cases.differences(linalg.eig, lib.eig, matrices) == []
    assert cases.differences(linalg.eigvals, lib.eigvals, matrices) == []


def test_eig_of_every_designs_closed_loops_and_hamiltonians_is_pythons(lib):
    matrices = [(a,) for a in closed_loops() + hamiltonians()]
    assert len(matrices) == 3 * 10 + 2 * 10
    assert cases.differences(linalg.eig, lib.eig, matrices) == []
    assert cases.differences(linalg.eigvals, lib.eigvals, matrices) == []


def test_the_gentlest_designs_double_real_pole_is_pythons(lib):
    """Design (1, 2, 8, 1) of the family has a double real pole, -sqrt(2): its eigenvalues and
    eigenvectors (as Modes takes them) are the Python's bits."""
    k_plus, _ = schedule.FAMILY[0].gains()
    loop = lq.closed_loop(k_plus)
    lam = sorted(linalg.eigvals(loop), key=lambda z: z.real)
    assert abs(lam[0] - lam[1]) < 1e-6 and abs(lam[0] + math.sqrt(2.0)) < 1e-6
    assert cases.differences(linalg.eig, lib.eig, [(loop,)]) == []


def test_eig_of_special_matrices_is_pythons(lib):
    r = rng("special eig")
    matrices = SPECIAL_SQUARES + [special_matrix(r, n) for n in (2, 3, 4) for _ in range(30)]
    assert cases.differences(linalg.eig, lib.eig, [(a,) for a in matrices]) == []


@pytest.mark.parametrize("n", (2, 3, 4, 5))
def test_eig_of_sparse_and_signed_zero_matrices_is_pythons(lib, n):
    r = rng(f"sparse eig {n}")
    matrices = [(sparse_matrix(r, n),) for _ in range(150)] + [(signed_zero_matrix(r, n),) for _ in range(150)]
    assert cases.differences(linalg.eig, lib.eig, matrices) == []
    assert cases.differences(linalg.hessenberg, lib.hessenberg, matrices) == []


def test_a_qr_iteration_that_does_not_converge_is_refused_as_python_does(lib):
    for a in ([[math.nan, 1.0], [1.0, 0.0]], [[1.0, math.nan, 0.0], [1.0, 2.0, 3.0], [0.0, 1.0, 1.0]]):
        assert cases.outcome(linalg.eig, a) == ("ArithmeticError", "eig: the QR iteration did not converge")
        assert cases.differences(linalg.eig, lib.eig, [(a,)]) == []
        assert cases.differences(linalg.eigvals, lib.eigvals, [(a,)]) == []


def test_an_overflowing_abs_in_the_schur_form_is_refused_as_python_does(lib):
    a = [[1.0, 1.0, 0.0], [complex(1.5e308, 1.5e308), 0j, 0j], [complex(1.0, 1.0), 0j, 0j]]
    assert cases.outcome(linalg.hessenberg, a) == ("ArithmeticError", "absolute value too large")
    assert cases.differences(linalg.hessenberg, lib.hessenberg, [(a,)]) == []
    assert cases.differences(linalg.eig, lib.eig, [(a,)]) == []


# ---- eigvalsh -----------------------------------------------------------------------------------


@pytest.mark.parametrize("n", MODEL_SIZES)
def test_eigvalsh_of_random_symmetric_matrices_is_pythons(lib, n):
    r = rng(f"eigvalsh {n}")
    matrices = []
    for _ in range(30):
        a = real_matrix(r, n)
        matrices.append([[a[i][j] + a[j][i] for j in range(n)] for i in range(n)])
    assert cases.differences(linalg.eigvalsh, lib.eigvalsh, [(a,) for a in matrices]) == []


def test_eigvalsh_of_the_weights_is_pythons(lib):
    grid = [0.0, 1e-2, 1.0, 100.0, 1e4]
    weights = [lq.LqWeights(a, b, c, 1.0) for a in grid for b in grid for c in grid]
    matrices = [w.matrices()[0] for w in weights + designs()]
    assert cases.differences(linalg.eigvalsh, lib.eigvalsh, [(a,) for a in matrices]) == []


def test_eigvalsh_sorts_ascending_ties_in_order_and_nans_last(lib):
    """A diagonal matrix is returned as its diagonal sorted: equal values (0.0 and -0.0) in their order
    (a stable sort), NaNs after every number, in both languages and on every Python."""
    r = rng("sorted")
    pool = [0.0, -0.0, 1.0, -1.0, 2.0, math.inf, -math.inf, math.nan, 1e-300]
    diagonals = [[r.choice(pool) for _ in range(n)] for n in range(1, 17) for _ in range(40)]
    diagonals += [[float(k) for k in range(n, 0, -1)] for n in (2, 5, 16)] + [[3.0, 2.0, 2.0, 1.0]]
    matrices = [[[d[i] if i == j else 0.0 for j in range(len(d))] for i in range(len(d))] for d in diagonals]
    assert cases.differences(linalg.eigvalsh, lib.eigvalsh, [(a,) for a in matrices]) == []
    for d, m in zip(diagonals, matrices):
        got = linalg.eigvalsh(m)
        numbers = [x for x in got if not math.isnan(x)]
        assert numbers == sorted(x for x in d if not math.isnan(x)) and all(map(math.isnan, got[len(numbers) :]))


def test_a_jacobi_iteration_that_does_not_converge_is_refused_as_python_does(lib):
    # a NaN off the diagonal: each rotation spreads it to the other pairs (2 x 2 it is zeroed and returned)
    a = [[1.0, math.nan, 0.0], [math.nan, 2.0, 0.0], [0.0, 0.0, 3.0]]
    assert cases.outcome(linalg.eigvalsh, a) == ("ArithmeticError", "eigvalsh: the Jacobi iteration did not converge")
    two = [[1.0, math.nan], [math.nan, 2.0]]
    assert cases.differences(linalg.eigvalsh, lib.eigvalsh, [(a,), (two,)]) == []


def test_sizes_beyond_linalg_max_are_refused_not_overrun(lib):
    big = [[1.0 if i == j else 0.0 for j in range(17)] for i in range(17)]
    with pytest.raises(ValueError, match="at most 16 rows and columns here, got 17 x 1"):
        lib.solve(big, [1.0] * 17)
    with pytest.raises(ValueError, match="eigvalsh: at most 16"):
        lib.eigvalsh(big)
