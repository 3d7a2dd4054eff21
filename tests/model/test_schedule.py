"""Safe predictive scheduling: the predicted paths, the choice, and the controller that flies it."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ballplate.model import lq, reference, schedule
from ballplate.model.lq import LqWeights
from ballplate.model.pantograph import Geometry, KinematicsError, forward, inverse
from ballplate.model.timestate import ControllerParams, TurnRule

A, B = np.array(lq.A), np.array(lq.B)  # the time-state form (lq.py keeps it as tuples of rows)
G, GOAL, LIMITS = Geometry(), (0.0, 0.35), schedule.Limits()
DESIGNS = [schedule.Design(w) for w in schedule.FAMILY]
THRESHOLD = 0.5e-6


@pytest.mark.parametrize("weights", schedule.FAMILY)
def test_every_design_of_the_family_is_the_lq_solution_of_python_control(weights):
    import control

    d = schedule.Design(weights)
    Q, R = map(np.array, weights.matrices())
    np.testing.assert_allclose(d.k_plus, control.lqr(A, B, Q, R)[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(d.k_minus, control.lqr(-A, -B, Q, R)[0], rtol=1e-9, atol=1e-12)


def test_the_vectorised_margins_are_the_pantographs():
    rng = np.random.default_rng(4)
    xe, ye = rng.uniform(-0.15, 0.15, 300), rng.uniform(0.2, 0.46, 300)
    got = schedule.margins(G, xe, ye)
    for x, y, m in zip(xe, ye, got):
        try:
            expected = forward(G, *inverse(G, x, y)).margin
        except KinematicsError:
            expected = 0.0
        assert m == pytest.approx(expected, abs=1e-12)


def test_the_predicted_path_is_the_matrix_exponential_of_the_closed_loop():
    import scipy.linalg

    d, xi0 = DESIGNS[3], np.array([0.03, -0.02, 0.1, -0.07])
    path = schedule.predict(d, 1, xi0, 0.0, THRESHOLD, 4 * math.pi, 0.05)
    xi, tau, tau_turn = path.xi, path.tau, path.tau_turn
    k = int(np.searchsorted(tau, 2.0))  # a point of the outbound phase
    np.testing.assert_allclose(xi[k], scipy.linalg.expm((A - B @ d.k_plus) * tau[k]) @ xi0, atol=1e-13)
    landed = scipy.linalg.expm(-(A - B @ d.k_minus) * tau_turn) @ xi[path.turn]
    assert np.linalg.norm(landed) <= THRESHOLD and abs(tau[-1]) == 0.0
    np.testing.assert_allclose(xi[-1], landed, atol=1e-12)


@pytest.mark.parametrize("i", range(len(schedule.FAMILY)))
def test_the_modal_paths_are_the_matrix_exponential_of_both_closed_loops(i):
    """Modes.path and Modes.apply against scipy's expm, for every design (the first has a double
    real eigenvalue, -sqrt(2) twice), forward and backward in tau, to 1e-13 of |expm(F s)| |x|."""
    import scipy.linalg

    d = DESIGNS[i]
    rng = np.random.default_rng(i)
    xs = rng.uniform(-0.1, 0.1, size=(8, 4))
    s = np.array([0.0, 0.01, 0.3, 1.0, 2.5, 4.0, 6.0, 4 * math.pi])
    for modes, k in ((d.up, d.k_plus), (d.down, d.k_minus)):
        F = A - B @ np.array(k)
        for sign in (1.0, -1.0):  # the return loop is run backward (s = -tau) to predict the landing
            expected = [scipy.linalg.expm(F * sign * si) for si in s]
            path = np.array(modes.path(xs[0], sign * s))
            applied = np.array(modes.apply(xs, sign * s))
            for j, e in enumerate(expected):
                size = np.abs(e).max() * np.abs(xs).max()
                assert np.abs(path[j] - e @ xs[0]).max() <= 1e-13 * size
                assert np.abs(applied[j] - e @ xs[j]).max() <= 1e-13 * size


def test_the_grids_are_numpys_linspace_to_the_bit():
    cases = ((0.0, 4 * math.pi, 630), (0.0, 12.1, 606), (9.53, 0.0, 478), (-3.1, 0.0, 2), (0.0, 0.0, 3))
    for start, stop, num in cases:
        assert schedule._linspace(start, stop, num) == np.linspace(start, stop, num).tolist()


STATES = st.tuples(
    st.floats(-0.03, 0.03),
    st.floats(-0.03, 0.03),
    st.floats(-0.1, 0.1),
    st.floats(-0.1, 0.1),
    st.floats(-math.pi / 4, math.pi / 4),
)


@settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(STATES)
def test_the_scheduler_never_picks_a_path_below_the_margin_it_was_given(state):
    *xi, tau = state
    chosen = schedule.plan(DESIGNS, G, GOAL, LIMITS, xi, tau, THRESHOLD, 4 * math.pi, 2.0)
    # the chosen path again, checked independently against the pantograph's own kinematics
    path, taus, _ = schedule.predict(
        DESIGNS[chosen.design], chosen.direction, np.array(xi), tau, THRESHOLD, 4 * math.pi, LIMITS.grid
    )
    smallest = min(_margin(xe + GOAL[0], ye + GOAL[1]) for xe, ye in np.asarray(path)[:, 2:4])
    assert smallest == pytest.approx(chosen.min_margin, abs=1e-12)
    if chosen.safe:
        assert smallest >= LIMITS.safe_margin
    else:  # nothing was safe: the gentlest path
        others = [schedule.plan([d], G, GOAL, LIMITS, xi, tau, THRESHOLD, 4 * math.pi, 2.0) for d in DESIGNS]
        assert not any(o.safe for o in others) and chosen.min_margin >= max(o.min_margin for o in others) - 1e-12


def _margin(xe, ye):
    try:
        return forward(G, *inverse(G, xe, ye)).margin
    except KinematicsError:
        return 0.0


def test_the_scheduler_is_faster_than_a_safe_candidate_it_did_not_pick():
    xi, tau = [0.03, -0.02, 0.1, -0.07], 0.0
    chosen = schedule.plan(DESIGNS, G, GOAL, LIMITS, xi, tau, THRESHOLD, 4 * math.pi, 2.0)
    gentle = schedule.plan(DESIGNS[:1], G, GOAL, LIMITS, xi, tau, THRESHOLD, 4 * math.pi, 2.0, directions=(1,))
    assert chosen.safe and gentle.safe and chosen.duration < gentle.duration


@pytest.mark.parametrize("rule", TurnRule)
def test_every_rule_converges_on_the_nominal_start_in_process(rule):
    r = reference.run(controller_params=ControllerParams(turn_rule=rule), t_stop=30.0, stop_when_converged=True)
    assert r.converged and r.trajectory["chi_norm"][-1] <= 1e-6


def test_the_scheduled_controller_flies_the_design_and_direction_it_planned(paper_run):
    # the plan made from the nominal start (the paper case needs one excursion, with no re-plan)
    p = ControllerParams()
    start = reference.NOMINAL_START
    xi0 = (start["xb0"], start["yb0"], start["xe0"] - p.x_g, start["ye0"] - p.y_g)
    planned = schedule.plan(
        DESIGNS, G, GOAL, LIMITS, xi0, start["theta_e0"], p.turn_margin * p.eps_stop, p.tau_max, p.mu3_max
    )
    tr = paper_run.trajectory
    flying = tr["phase"] != 0
    assert planned.safe and set(tr["design"][flying].astype(int)) == {planned.design}
    assert tr["phase"][0] == planned.direction  # the outbound direction
    turn = int(np.argmax(tr["phase"] == -planned.direction))
    assert tr["theta_e"][turn] == pytest.approx(planned.tau_turn, abs=0.03)  # the predicted turn (0.02 rad grid)
    assert tr["singularity_margin"].min() >= LIMITS.safe_margin
    assert np.abs(tr["mu3"]).max() <= p.mu3_max


def test_bad_limits_and_rules_are_refused():
    with pytest.raises(ValueError, match="turn_rule"):
        ControllerParams(turn_rule=3)
    with pytest.raises(ValueError, match="ball_edge"):
        schedule.Limits(ball_edge=0.2)
    with pytest.raises(ValueError, match="recheck"):
        ControllerParams(recheck=0.0)
    with pytest.raises(ValueError, match="family_size = 0: must be 1 to 9"):
        ControllerParams(family_size=0)
    assert ControllerParams(family_size=1).family == schedule.FAMILY[:1]


def test_a_recheck_replans_when_the_design_being_flown_is_no_longer_safe():
    from ballplate.model import plant
    from ballplate.model.timestate import Measurement, TimeStateController
    from helpers.starts import random_starts

    start = random_starts(50)[25]  # far edge of the box: the fast design drives Arm 2 into a singularity
    gentle, fast = LqWeights(1.0, 2.0, 10.0, 1.0), LqWeights(1.0, 1.0, 10.0, 1.0)
    c = TimeStateController(
        ControllerParams(family_size=2, command_delay=0), family=(gentle, fast)
    )  # y is held: no detection
    pp = plant.PlantParams()
    y = Measurement.of(plant.outputs(pp, plant.initial_state(pp, **start)))
    c.step(y, 1e-3)
    st = c.state
    st.excursion.design, st.excursion.direction, st.phase, st.excursion.recheck_at = 1, 1, 1, 0.0  # the fast one, up
    cmd = c.step(y, 1e-3)
    assert cmd.design == 0 and st.excursion.recheck_at == pytest.approx(y.theta_e + c.params.recheck)
    st.excursion.recheck_at = 0.0
    assert c.step(y, 1e-3).design == 0  # the gentle one, still safe, is kept


@pytest.mark.parametrize("direction, tau0", [(1, 0.0), (1, 0.7), (1, -0.4), (-1, -0.7), (-1, 0.3)])
def test_a_predicted_path_knows_its_turn_outbound_rows_up_to_it_then_the_return_to_zero(direction, tau0):
    path = schedule.predict(DESIGNS[2], direction, (0.02, -0.01, 0.05, -0.04), tau0, THRESHOLD, 4 * math.pi, 0.02)
    out, back = [direction * t for t in path.tau[: path.turn + 1]], path.tau[path.turn + 1 :]
    assert out == sorted(out) and direction * path.tau_turn == max(out)  # rising to the turn
    assert [direction * t for t in back] == sorted((direction * t for t in back), reverse=True) and back[-1] == 0.0


def _board_speeds(path, rows, gain, mu3):
    k = np.array(gain)
    return [float(np.hypot(*(-(k @ np.array(path.xi[i])) * mu3))) for i in rows]


def test_the_return_leg_is_checked_with_the_return_gain():
    """A re-check late in the outbound leg (tau0 != 0, from a state the design flew to) sees a short outbound
    leg and a return leg whose rows need the board speeds of the return gain, 1.4 times what the outbound
    gain gives: a limit between the two refuses the plan (the whole path checked with the outbound gain,
    as a wrong split did, would keep it)."""
    d, direction, mu3 = DESIGNS[4], 1, 2.0
    flown = schedule.predict(d, direction, (0.02, -0.01, 0.08, -0.05), 0.0, THRESHOLD, 4 * math.pi, LIMITS.grid)
    k = 9 * flown.turn // 10
    xi0, tau0 = tuple(flown.xi[k]), flown.tau[k]
    path = schedule.predict(d, direction, xi0, tau0, THRESHOLD, 4 * math.pi, LIMITS.grid)
    k_out, k_back = d.gains(direction)
    rows_out, rows_back = range(path.turn + 1), range(path.turn + 1, len(path.xi))
    needed = max(max(_board_speeds(path, rows_out, k_out, mu3)), max(_board_speeds(path, rows_back, k_back, mu3)))
    with_outbound_gain = max(_board_speeds(path, range(len(path.xi)), k_out, mu3))
    assert needed > with_outbound_gain  # the return gain asks more of the board here
    between = schedule.Limits(max_board_speed=0.5 * (needed + with_outbound_gain))
    assert not schedule.plan([d], G, GOAL, between, xi0, tau0, THRESHOLD, 4 * math.pi, mu3, (direction,)).safe
    above = schedule.Limits(max_board_speed=1.01 * needed)
    assert schedule.plan([d], G, GOAL, above, xi0, tau0, THRESHOLD, 4 * math.pi, mu3, (direction,)).safe


@pytest.mark.parametrize("tau_max", [4 * math.pi, 1e4, 1e8, math.inf])
def test_a_plans_grid_ends_once_the_turn_is_certain_whatever_tau_max(tau_max):
    """The outbound grid is made as it goes and ends at the turn, which `reach` bounds: the same short
    path for a horizon of 4 pi or of 1e8 rad (it was built whole first, 5e9 points for 1e8)."""
    path = schedule.predict(DESIGNS[0], 1, (0.03, -0.02, 0.1, -0.07), 0.0, THRESHOLD, tau_max, LIMITS.grid)
    out, back = DESIGNS[0].loops(1)
    limit = schedule.reach(out, back, 1, out.coordinates((0.03, -0.02, 0.1, -0.07)), 0.0, THRESHOLD)
    assert path.tau_turn <= limit + 2 * LIMITS.grid and len(path.xi) < 3 * limit / LIMITS.grid


def test_past_its_reach_the_landing_is_below_the_threshold():
    """reach bounds the landing from above: at every grid point beyond it the predicted landing is at
    most the threshold, for every design, both directions and seeded starts."""
    rng = np.random.default_rng(5)
    for d in DESIGNS:
        for direction in (1, -1):
            out, back = d.loops(direction)
            for _ in range(3):
                xi0, tau0 = rng.uniform(-0.1, 0.1, 4), rng.uniform(-1.0, 1.0)
                c = out.coordinates(xi0)
                s0 = schedule.reach(out, back, direction, c, tau0, THRESHOLD)
                for s in s0 + np.linspace(0.0, 20.0, 21):
                    landing = np.linalg.norm(back.at(out._modal(c, direction * s), -(tau0 + direction * s)))
                    assert landing <= THRESHOLD, (direction, s0, s)
