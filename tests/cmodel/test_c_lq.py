"""cmodel/lq.c computes what model/lq.py computes, bit for bit, and refuses with the same messages:
the weights' matrices, balance, _residual, _lyapunov, care, lq_gains and LqWeights.gains (the
fixed design and every design of the family, the grid of the weights' range corners, scaled Q and
R, random stabilisable systems), closed_loop and closed_loop_poles; every refusal of care and
lq_gains and the errors of linalg and math that pass through them. The bindings and the comparisons
are in tests/helpers/lq_cases.py."""

import itertools
import math
import random
import subprocess
from pathlib import Path

import pytest

from ballplate.fmu import toolchain
from ballplate.model import linalg, lq, schedule
from helpers import lq_cases as cases

SEED = 20260613
I2 = [[1.0, 0.0], [0.0, 1.0]]
I4 = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
POLE_REFUSAL = (
    "LQ design: the closed loop would have a pole with |Re| <= 0.001 per rad of tau (the Hamiltonian's eigenvalue "
    "nearest the imaginary axis): no stabilising solution (Q leaves a mode of A unobserved, or (A, B) is not "
    "stabilisable), or one too slow to converge in any excursion"
)


@pytest.fixture(scope="module")
def lib(tmp_path_factory, c_toolchain):
    tc = c_toolchain
    return cases.Lib(cases.compile_library(tmp_path_factory.mktemp("lq") / "lq_test.so", toolchain, tc))


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


def designs() -> list[lq.LqWeights]:
    """The fixed design (the default weights) and the nine of the family."""
    return [lq.LqWeights(), *schedule.FAMILY]


def corner_weights() -> list[lq.LqWeights]:
    """The grid of the ranges' corners of tests/model/test_lq.py (625 designs)."""
    state, control = lq.STATE_WEIGHT, lq.INPUT_WEIGHT
    q = [0.0, state.high**-0.5, 1.0, state.high**0.5, state.high]
    r = [control.low, control.low**0.5, 1.0, control.high**0.5, control.high]
    return [lq.LqWeights(a, b, c, d) for a in q for b in q for c in q for d in r]


def random_weights(salt: str, count: int) -> list[lq.LqWeights]:
    r = rng(salt)
    return [
        lq.LqWeights(*(10.0 ** r.uniform(-2.0, 3.0) for _ in range(3)), 10.0 ** r.uniform(-3.0, 3.0))
        for _ in range(count)
    ]


def unchecked(*values: float) -> lq.LqWeights:
    """LqWeights of values outside their ranges, past __post_init__'s checks (which are not lq.c's)."""
    w = object.__new__(lq.LqWeights)
    for name, x in zip(("q_ball", "q_board", "q_psi", "r_mu"), values):
        object.__setattr__(w, name, x)
    return w


def scaled(m, factor: float) -> list[list[float]]:
    return [[x * factor for x in row] for row in m]


def minus(m) -> list[list[float]]:
    return [[-x for x in row] for row in m]


def coupling(b, R) -> list[list[float]]:
    """g = b R^-1 b', as care computes it."""
    return linalg.matmul(b, linalg.solve(R, linalg.transpose(b)))


def stabilisable_system(r: random.Random, n: int, m: int):
    """Random (a, b) and symmetric positive definite Q, R (as tests/model/test_lq.py draws them)."""
    a = [[r.gauss(0.0, 1.0) for _ in range(n)] for _ in range(n)]
    b = [[r.gauss(0.0, 1.0) for _ in range(m)] for _ in range(n)]
    q = [[r.gauss(0.0, 1.0) for _ in range(n)] for _ in range(n)]
    p = [[r.gauss(0.0, 1.0) for _ in range(m)] for _ in range(m)]
    Q = linalg.add(linalg.matmul(q, linalg.transpose(q)), linalg.identity(n), 0.1)
    R = linalg.add(linalg.matmul(p, linalg.transpose(p)), linalg.identity(m), 0.1)
    return a, b, Q, R


def gains_of(w):
    return w.gains()


# ---- the weights' matrices, closed loops ---------------------------------------------------------


def test_the_weights_matrices_are_pythons(lib):
    weights = designs() + corner_weights() + random_weights("matrices", 200) + [lq.LqWeights(-0.0, -0.0, -0.0, 1.0)]
    assert cases.differences(lq.LqWeights.matrices, lib.matrices, [(w,) for w in weights]) == []


def test_the_closed_loop_of_a_zero_gain_is_a_and_of_any_gain_pythons(lib):
    zero = [[0.0] * 4, [0.0] * 4]
    assert lib.closed_loop(zero) == [list(row) for row in lq.A]
    r = rng("closed loop")
    gains = [k for w in designs() for k in w.gains()] + [[[r.gauss(0.0, 3.0) for _ in range(4)] for _ in range(2)]]
    gains += [[[-0.0] * 4, [-0.0] * 4], [[1.0, -1.0, 0.5, 0.0], [0.0, 2.0, -0.0, 1.0]]]
    assert cases.differences(lq.closed_loop, lib.closed_loop, [(k,) for k in gains + [zero]]) == []


def test_closed_loop_poles_of_every_design_are_pythons(lib):
    assert cases.differences(lq.closed_loop_poles, lib.closed_loop_poles, [w.gains() for w in designs()]) == []


# ---- balance, _residual, _lyapunov ----------------------------------------------------------------


def test_balance_is_pythons_near_and_far_from_the_band(lib):
    pairs = []
    for w in designs() + corner_weights()[::7]:
        Q, R = w.matrices()
        pairs += [(Q, coupling(lq.B, R)), (Q, coupling(minus(lq.B), R))]
    base_q, base_g = pairs[0]
    for e in range(-40, 41):  # ratios across BALANCE_BAND, its edges and its halfway points
        pairs.append((scaled(base_q, 2.0**e / 11.0), base_g))
        pairs.append((base_q, scaled(base_g, 11.0 * 2.0 ** (e + 0.5))))
    pairs += [([[0.0] * 4] * 4, base_g), (base_q, [[0.0] * 4] * 4), (scaled(base_q, 1e300), scaled(base_g, 1e-300))]
    edge = lq.BALANCE_BAND
    pairs += [(scaled(I2, edge), I2), (I2, scaled(I2, edge)), (scaled(I2, edge * (1.0 + 2.0**-52)), I2)]  # its edges
    assert cases.differences(lq.balance, lib.balance, pairs) == []


def test_balance_fails_as_math_log2_round_and_pow_fail(lib):
    infinite_g, nan_g = [[math.inf, 0.0], [0.0, 1.0]], [[math.nan, 0.0], [0.0, 1.0]]
    huge_q, tiny_g = [[1e300, 0.0], [0.0, 1.0]], [[5e-324, 0.0], [0.0, 0.0]]
    expected = {
        (0, 0): ("ValueError", "math domain error"),  # log2(0.0)
        (1, 1): ("ValueError", "cannot convert float NaN to integer"),  # round(nan)
        (2, 2): ("ArithmeticError", "cannot convert float infinity to integer"),  # round(inf): OverflowError
    }
    pairs = [(I2, infinite_g), (I2, nan_g), (huge_q, tiny_g)]
    for k, (Q, g) in enumerate(pairs):
        assert cases.outcome(lq.balance, Q, g) == expected[k, k]
    assert cases.differences(lq.balance, lib.balance, pairs) == []


def test_residual_and_lyapunov_are_pythons(lib):
    r = rng("lyapunov")
    systems = []
    for n in (1, 2, 3, 4):
        for _ in range(20):
            m = [[r.gauss(0.0, 1.0) - (2.0 if i == j else 0.0) for j in range(n)] for i in range(n)]
            w = [[r.gauss(0.0, 1.0) for _ in range(n)] for _ in range(n)]
            systems.append((m, [[w[i][j] + w[j][i] for j in range(n)] for i in range(n)]))
    for w in designs():
        Q, _ = w.matrices()
        systems += [(lq.closed_loop(k), Q) for k in w.gains()]
    assert cases.differences(lq._lyapunov, lib.lyapunov, systems) == []
    residuals = [(m, w, w, m) for m, w in systems]  # (a, g, Q, P) of any shapes alike
    assert cases.differences(lq._residual, lib.residual, residuals) == []


def test_a_singular_lyapunov_system_is_refused_as_python_does(lib):
    zero = [[0.0] * 4] * 4
    assert cases.outcome(lq._lyapunov, zero, I4) == ("ValueError", "solve: the matrix is singular")
    assert cases.differences(lq._lyapunov, lib.lyapunov, [(zero, I4)]) == []


# ---- care -------------------------------------------------------------------------------------


def test_care_of_every_design_for_both_directions_of_tau_is_pythons(lib):
    cases_ = []
    for w in designs():
        Q, R = w.matrices()
        cases_ += [(lq.A, lq.B, Q, R), (minus(lq.A), minus(lq.B), Q, R)]
    assert len(cases_) == 20
    assert cases.differences(lq.care, lib.care, cases_) == []


@pytest.mark.parametrize("n, m", [(1, 1), (2, 1), (2, 2), (3, 1), (3, 2), (4, 1), (4, 2), (4, 3), (4, 4)])
def test_care_of_random_stabilisable_systems_is_pythons(lib, n, m):
    r = rng(f"care {n} {m}")
    systems = [stabilisable_system(r, n, m) for _ in range(8)]
    assert cases.differences(lq.care, lib.care, systems) == []


def test_care_refuses_as_python_does(lib):
    nan_a = [[math.nan] * 4] * 4
    singular_r = [[1.0, 2.0], [2.0, 4.0]]
    refused = [
        ((lq.A, lq.B, [[0.0] * 4] * 4, I2), POLE_REFUSAL),  # Q leaves the rotation unobserved
        ((nan_a, lq.B, I4, I2), "LQ design: eig: the QR iteration did not converge"),  # eig's ArithmeticError
        ((lq.A, lq.B, I4, singular_r), "solve: the matrix is singular"),  # R^-1 b'
        ((lq.A, lq.B, I4, scaled(I2, 1e-320)), "math domain error"),  # g infinite: balance's log2(0)
        ((lq.A, lq.B, unchecked(0.0, 0.0, 1e12, 1e-12).matrices()[0], scaled(I2, 1e-12)), "LQ design: the Riccati"),
    ]
    for args, message in refused:
        kind, text = cases.outcome(lq.care, *args)
        assert kind == "ValueError" and text.startswith(message), text
    assert cases.differences(lq.care, lib.care, [args for args, _ in refused]) == []


def test_care_refuses_what_the_c_cannot_hold(lib):
    with pytest.raises(ValueError, match="care: at most 4 states and 4 inputs here, got 5 and 1"):
        lib.care([[0.0] * 5] * 5, [[1.0]] * 5, [[0.0] * 5] * 5, [[1.0]])


# ---- lq_gains and LqWeights.gains ------------------------------------------------------------------


def test_the_gains_of_the_fixed_design_and_of_the_family_are_pythons(lib):
    assert cases.differences(gains_of, lib.gains, [(w,) for w in designs()]) == []


def test_the_gains_on_the_grid_of_the_weights_corners_are_pythons_and_refused_alike(lib):
    grid = corner_weights()
    refused = sum(cases.outcome(gains_of, w)[0] != "ok" for w in grid)
    assert 0 < refused < len(grid) // 4  # both outcomes are compared
    assert cases.differences(gains_of, lib.gains, [(w,) for w in grid]) == []


def test_a_refusal_names_the_weights_as_python_does(lib):
    w = lq.LqWeights(0.0, 0.0, 0.0, 1.0)
    kind, message = cases.outcome(gains_of, w)
    assert (
        kind == "ValueError"
        and message == f"LQ weights q_ball = 0.0, q_board = 0.0, q_psi = 0.0, r_mu = 1.0: {POLE_REFUSAL}"
    )
    assert cases.outcome(lib.gains, w) == (kind, message)


def test_the_gains_of_random_weights_are_pythons(lib):
    assert cases.differences(gains_of, lib.gains, [(w,) for w in random_weights("gains", 60)]) == []


@pytest.mark.parametrize("factor", [1e-12, 1e-6, 0.5, 3.0, 1e4, 1e8])
def test_gains_of_q_and_r_scaled_together_are_pythons(lib, factor):
    pairs = [(scaled(Q, factor), scaled(R, factor)) for Q, R in (w.matrices() for w in designs())]
    assert cases.differences(lq.lq_gains, lib.lq_gains, pairs) == []


def test_gains_of_q_or_r_scaled_alone_are_pythons(lib):
    Q, R = lq.LqWeights().matrices()
    pairs = [(scaled(Q, 10.0**e), R) for e in range(-8, 9)] + [(Q, scaled(R, 10.0**e)) for e in range(-8, 9)]
    assert cases.differences(lq.lq_gains, lib.lq_gains, pairs) == []


def test_lq_gains_refuses_weights_as_python_does(lib):
    asymmetric = [[1.0, 1.0, 1.0, 1.0], [0.0, 1.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.0, 1.0]]
    nearly = [row[:] for row in I4]
    nearly[0][1] = 1e-8 * 0.99  # within numpy.allclose's tolerance: symmetric enough
    refused = [
        ([[math.nan] * 4] * 4, I2, "LQ weights must be finite"),
        (I4, [[1.0, 0.0], [0.0, math.inf]], "LQ weights must be finite"),
        (asymmetric, I2, "LQ weights Q and R must be symmetric"),
        (I4, [[1.0, 0.5], [0.0, 1.0]], "LQ weights Q and R must be symmetric"),
        (
            [[1.0 if i == j < 3 else -1.0 if i == j else 0.0 for j in range(4)] for i in range(4)],
            I2,
            "positive semidefinite (smallest eigenvalue -1)",
        ),
        (I4, [[1.0, 0.0], [0.0, -2.0]], "positive definite (smallest eigenvalue -2)"),
        (I4, [[0.0, 0.0], [0.0, 0.0]], "positive definite (smallest eigenvalue 0)"),
        (I4, [[1.0, 0.0], [0.0, -0.0]], "positive definite (smallest eigenvalue -0)"),
        (
            scaled(I4, -1e-300),
            scaled(I2, -1e-5),
            "semidefinite (smallest eigenvalue -1e-300) and R positive definite (smallest eigenvalue -1e-05)",
        ),
        ([[1.7e308] * 4] * 4, I2, "LQ design: eig: the QR iteration did not converge"),
        (I4, scaled(I2, 1e300), "LQ design: eig: the QR iteration did not converge"),
        (I4, scaled(I2, 5e-324), "math domain error"),
    ]
    for Q, R, text in refused:
        kind, message = cases.outcome(lq.lq_gains, Q, R)
        assert kind == "ValueError" and text in message, message
    pairs = [(Q, R) for Q, R, _ in refused] + [(nearly, I2)]
    assert cases.differences(lq.lq_gains, lib.lq_gains, pairs) == []


def test_gains_of_weights_outside_their_ranges_are_pythons_refused_or_not(lib):
    grid = itertools.product([0.0, 1e-8, 1.0, 1e12], [0.0, 1e-8, 1.0, 1e12], [0.0, 1e-8, 1.0, 1e12], [1e-12, 1.0, 1e8])
    weights = [unchecked(*values) for values in grid]
    refusals = [text for kind, text in (cases.outcome(gains_of, w) for w in weights) if kind != "ok"]
    assert any("Riccati" in text for text in refusals) and any("pole" in text for text in refusals)
    assert cases.differences(gains_of, lib.gains, [(w,) for w in weights]) == []


BENCH = Path(__file__).with_name("lq_bench.c")


def test_the_benchmark_designs_what_the_python_designs(tmp_path, c_toolchain):
    """tests/cmodel/lq_bench.c, which the instruction count of the C design is measured on (the
    fixed design and the family's: 20 CARE solutions), prints the Python's gains to the bit."""
    tc = c_toolchain
    cmodel = toolchain.CMODEL
    sources = [BENCH, *(cmodel / name for name in ("lq.c", "linalg.c", "compat.c", "errors.c"))]
    exe = toolchain.compile_c(
        sources,
        tmp_path / "lq_bench",
        shared=False,
        include_dirs=[cmodel],
        defines=cases.hypot_defines(),
        warnings_as_errors=True,
        toolchain=tc,
    )
    weights = designs() + [lq.LqWeights(0.0, 0.0, 0.0, 1.0)]
    args = [repr(x) for w in weights for x in (w.q_ball, w.q_board, w.q_psi, w.r_mu)]
    lines = subprocess.run(
        [exe, "2", *args], capture_output=True, text=True, check=True, timeout=60
    ).stdout.splitlines()
    assert len(lines) == len(weights)
    for w, line in zip(designs(), lines):
        k_plus, k_minus = w.gains()
        assert [float.fromhex(x) for x in line.split()] == [x for row in k_plus + k_minus for x in row]
    assert lines[-1] == f"error {cases.ERR_VALUE} {cases.outcome(gains_of, weights[-1])[1]}"
