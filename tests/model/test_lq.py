"""LQ design of the time-state form (eq. 20) for tau increasing and decreasing."""

import numpy as np
import pytest
import scipy.linalg

from ballplate.model import lq
from ballplate.model.lq import LqWeights, care, closed_loop_poles, lq_gains, lq_weights

A, B = np.array(lq.A), np.array(lq.B)  # lq.py keeps them as tuples of rows
RNG_WEIGHTS = [tuple(w) for w in np.random.default_rng(11).uniform(0.05, 20.0, size=(6, 4))]


def test_gains_are_the_lq_solutions_for_both_directions_of_tau():
    Q, R = map(np.array, lq_weights())
    k_plus, k_minus = map(np.array, lq_gains(Q, R))
    for a, b, k in ((A, B, k_plus), (-A, -B, k_minus)):
        p = scipy.linalg.solve_continuous_are(a, b, Q, R)
        residual = a.T @ p + p @ a - p @ b @ np.linalg.solve(R, b.T) @ p + Q
        assert np.abs(residual).max() < 1e-9
        np.testing.assert_allclose(k, np.linalg.solve(R, b.T @ p), atol=1e-9)
    assert np.abs(k_plus - k_minus).max() > 0.1  # two different designs


@pytest.mark.parametrize("weights", [(1, 2, 10, 1), (1, 1, 0, 1), (0.1, 5, 3, 0.2), (20, 0.5, 100, 4)])
def test_gains_equal_python_control_lqr(weights):
    import control

    Q, R = map(np.array, lq_weights(*weights))
    k_plus, k_minus = lq_gains(Q, R)
    np.testing.assert_allclose(k_plus, control.lqr(A, B, Q, R)[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(k_minus, control.lqr(-A, -B, Q, R)[0], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("weights", [LqWeights(), *(LqWeights(*w) for w in RNG_WEIGHTS)])
def test_care_and_the_gains_equal_scipy_and_python_control_to_1e_10_of_their_size(weights):
    import control

    Q, R = map(np.array, weights.matrices())
    for a, b, k in ((A, B, lq_gains(Q, R)[0]), (-A, -B, lq_gains(Q, R)[1])):
        expected = scipy.linalg.solve_continuous_are(a, b, Q, R)
        got = np.array(care(a.tolist(), b.tolist(), Q.tolist(), R.tolist()))
        assert np.abs(got - expected).max() <= 1e-10 * np.abs(expected).max()
        k_lqr = control.lqr(a, b, Q, R)[0]
        assert np.abs(np.array(k) - k_lqr).max() <= 1e-10 * np.abs(k_lqr).max()


@pytest.mark.parametrize("n, m, seed", [(2, 1, 0), (3, 1, 1), (4, 2, 2), (5, 2, 3), (6, 3, 4)])
def test_care_solves_random_stabilisable_systems_as_scipy_does(n, m, seed):
    """care is general: random (a, b) with full symmetric positive definite Q and R, unstable a included."""
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    q, r = rng.normal(size=(n, n)), rng.normal(size=(m, m))
    Q, R = q @ q.T + 0.1 * np.eye(n), r @ r.T + 0.1 * np.eye(m)
    expected = scipy.linalg.solve_continuous_are(a, b, Q, R)
    got = np.array(care(a.tolist(), b.tolist(), Q.tolist(), R.tolist()))
    assert np.abs(got - expected).max() <= 1e-10 * np.abs(expected).max()
    assert np.array_equal(got, got.T)


def test_an_inaccurate_riccati_solution_is_refused_not_returned(monkeypatch):
    monkeypatch.setattr(lq, "RESIDUAL_TOL", 0.0)  # no residual is small enough now
    with pytest.raises(ValueError, match="residual"):
        lq_gains(*lq_weights())


def test_the_gains_are_tuples_of_floats():
    k_plus, k_minus = lq_gains(*lq_weights())
    for k in (k_plus, k_minus):
        assert isinstance(k, tuple) and len(k) == 2 and all(len(row) == 4 for row in k)
        assert all(type(x) is float for row in k for x in row)


def test_weights_that_leave_the_rotation_unobserved_have_no_lq_solution():
    with pytest.raises(ValueError, match="no stabilising solution"):
        lq_gains(np.zeros((4, 4)), np.eye(2))


def test_both_closed_loops_are_hurwitz_per_radian_of_tau():
    poles_plus, poles_minus = map(np.array, closed_loop_poles(*lq_gains(*lq_weights())))
    assert poles_plus.real.max() < -0.5 and poles_minus.real.max() < -0.5


def test_closed_loop_poles_are_numpys_eigenvalues():
    k_plus, k_minus = map(np.array, lq_gains(*lq_weights()))
    got_plus, got_minus = closed_loop_poles(k_plus, k_minus)
    expected_plus, expected_minus = np.linalg.eigvals(A - B @ k_plus), np.linalg.eigvals(B @ k_minus - A)
    for got, expected in ((got_plus, expected_plus), (got_minus, expected_minus)):
        np.testing.assert_allclose(np.sort_complex(np.array(got)), np.sort_complex(expected), rtol=0, atol=1e-13)


def test_default_weights_speed_up_the_slow_pair_of_q_identity():
    slow_identity = np.array(closed_loop_poles(*lq_gains(np.eye(4), np.eye(2)))[0]).real.max()
    slow_default = np.array(closed_loop_poles(*lq_gains(*lq_weights()))[0]).real.max()
    assert slow_identity > -0.3 and slow_default < -0.5


@pytest.mark.parametrize(
    "Q, R",
    [
        (np.diag([1, 1, 1, -1.0]), np.eye(2)),
        (np.eye(4), np.zeros((2, 2))),
        (np.eye(4), np.diag([1.0, -1.0])),
        (np.eye(3), np.eye(2)),
    ],
)
def test_weights_that_are_not_positive_definite_are_rejected(Q, R):
    with pytest.raises(ValueError, match="LQ weights|must be"):
        lq_gains(Q, R)


@pytest.mark.parametrize(
    "Q, R, message",
    [
        (np.diag([1, 1, 1, -1.0]), np.eye(2), r"positive semidefinite \(smallest eigenvalue -1\)"),
        (np.eye(4), np.diag([1.0, -2.0]), r"positive definite \(smallest eigenvalue -2\)"),
        (np.eye(3), np.eye(2), r"got \(3, 3\) and \(2, 2\)"),
        (np.eye(4) + np.triu(np.ones((4, 4)), 1), np.eye(2), "must be symmetric"),
        (np.full((4, 4), np.nan), np.eye(2), "must be finite"),
    ],
)
def test_the_messages_name_what_is_wrong_with_the_weights(Q, R, message):
    with pytest.raises(ValueError, match=message):
        lq_gains(Q, R)


def test_scalar_weights_build_q_with_the_psi_term_and_r():
    Q, R = LqWeights(q_ball=1.0, q_board=2.0, q_psi=10.0, r_mu=3.0).matrices()
    # psi = (xb, yb) + (xe - xg, ye - yg)/2: the cross terms ball-board are q_psi / 2
    assert Q[0][0] == 11.0 and Q[2][2] == 2.0 + 10.0 / 4 and Q[0][2] == 5.0 and Q[0][1] == 0.0
    assert np.array_equal(R, 3.0 * np.eye(2))
    C = np.array(lq.C_PSI)
    assert np.array_equal(Q, np.diag([1.0, 1.0, 2.0, 2.0]) + 10.0 * C.T @ C)  # bit for bit as numpy builds it


@pytest.mark.parametrize("factor", [1e-12, 1e-6, 1e4, 1e8])
def test_scaling_q_and_r_together_leaves_the_gains_as_they_are_to_round_off(factor):
    Q, R = map(np.array, lq_weights())
    for scaled, unscaled in zip(lq_gains(Q * factor, R * factor), lq_gains(Q, R)):
        np.testing.assert_allclose(scaled, unscaled, rtol=1e-13, atol=1e-13)


def test_the_hamiltonian_is_rescaled_by_a_power_of_two_only_when_q_and_g_are_far_apart():
    Q, R = lq_weights()
    g = [[0.25, 0, -0.5, 0], [0, 0.25, 0, -0.5], [-0.5, 0, 1, 0], [0, -0.5, 0, 1]]  # B R^-1 B' for R = I
    assert lq.balance(Q, g) == 1.0  # the defaults: |Q| = 11, |g| = 1
    big = [[x * 1e8 for x in row] for row in Q]
    s = lq.balance(big, g)
    assert s == 2.0 ** round(0.5 * np.log2(11e8)) and 0.5 <= (11e8 / s) / s <= 2.0


def _corner_weights():
    low, high = lq.STATE_WEIGHT, lq.INPUT_WEIGHT
    q = [0.0, low.high**-0.5, 1.0, low.high**0.5, low.high]
    r = [high.low, high.low**0.5, 1.0, high.high**0.5, high.high]
    return [LqWeights(a, b, c, d) for a in q for b in q for c in q for d in r]


def test_within_their_ranges_the_weights_are_solved_accurately_or_refused_for_a_pole_too_slow():
    """On a grid of the ranges' corners: the gains within 1e-10 of scipy's, or refused saying that the
    slowest pole would be at most SLOWEST_POLE per rad, which scipy's solution confirms (or scipy finds
    no solution either)."""
    refused = 0
    for w in _corner_weights():
        Q, R = map(np.array, w.matrices())
        try:
            gains = w.gains()
        except ValueError as exc:
            refused += 1
            assert "pole with |Re| <= 0.001" in str(exc) and f"q_psi = {w.q_psi!r}" in str(exc), exc
            try:
                p = scipy.linalg.solve_continuous_are(A, B, Q, R)
            except np.linalg.LinAlgError:  # "eigenvalues too close to the imaginary axis"
                continue
            slowest = -np.linalg.eigvals(A - B @ np.linalg.solve(R, B.T @ p)).real.max()
            assert slowest <= 2 * lq.SLOWEST_POLE, w
            continue
        expected = [scipy.linalg.solve_continuous_are(a, b, Q, R) for a, b in ((A, B), (-A, -B))]
        for got, p, b in zip(gains, expected, (B, -B)):
            k = np.linalg.solve(R, b.T @ p)
            assert np.abs(np.array(got) - k).max() <= 1e-10 * np.abs(k).max(), w
    assert 0 < refused < len(_corner_weights()) // 4


def test_weights_outside_their_ranges_are_refused_naming_them():
    for kwargs, text in [
        (dict(q_ball=-1.0), r"^q_ball = -1.0: must be in \[0, 10000\]$"),
        (dict(q_psi=1e5), r"^q_psi = 100000.0: must be in \[0, 10000\]$"),
        (dict(r_mu=1e-5), r"^r_mu = 1e-05: must be in \[0.0001, 10000\]$"),
        (dict(r_mu=np.nan), r"^r_mu = nan: must be in \[0.0001, 10000\]$"),
    ]:
        with pytest.raises(ValueError, match=text):
            LqWeights(**kwargs)
