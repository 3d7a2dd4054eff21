"""Time-state controller: phase machine, input transformation, and the paper case."""

import math

import numpy as np
import pytest
import scipy.linalg

from ballplate.model import lq, plant, reference
from ballplate.model.lq import LqWeights
from ballplate.model.pantograph import KinematicsError, forward, inverse
from ballplate.model.plant import PlantParams
from ballplate.model.timestate import LAND_TOL, ControllerParams, Measurement, TimeStateController, TurnRule
from helpers.starts import random_starts

A, B = np.array(lq.A), np.array(lq.B)  # the time-state form (lq.py keeps it as tuples of rows)


@pytest.mark.parametrize("kwargs", [dict(mu3_max=0.0), dict(mu3_max=math.inf), dict(eps_stop=0.0), dict(tau_max=-1.0)])
def test_bad_controller_parameters_are_rejected(kwargs):
    with pytest.raises(ValueError):
        ControllerParams(**kwargs)


def test_unreachable_goal_is_rejected():
    with pytest.raises(ValueError, match="^goal: board centre .* is out of reach"):
        ControllerParams(y_g=0.6)


def test_commanded_joint_speeds_give_the_commanded_board_velocity_and_angle_step():
    ctrl = TimeStateController()
    pp = PlantParams()
    s = plant.initial_state(pp, **reference.NOMINAL_START)
    y = plant.outputs(pp, s)
    h = 1e-3
    cmd = ctrl.step(Measurement.of(y), h)
    pose = forward(pp.geometry, y.q1, y.q2)
    # eq. 22-24: J q_dot = (mu1, mu2) mu3
    assert abs(pose.j11 * cmd.q1_dot + pose.j12 * cmd.q2_dot - cmd.mu1 * cmd.mu3) < 1e-14
    assert abs(pose.j21 * cmd.q1_dot + pose.j22 * cmd.q2_dot - cmd.mu2 * cmd.mu3) < 1e-14
    # theta_e advances by exactly mu3 h over the held step
    y1 = plant.outputs(pp, plant.step(pp, s, cmd.q1_dot, cmd.q2_dot, cmd.q3_dot, h))
    assert abs(y1.theta_e - (y.theta_e + cmd.mu3 * h)) < 1e-14


def test_paper_case_converges_to_1e6_within_30_s_and_stops(paper_run):
    tr = paper_run.trajectory
    assert paper_run.converged and paper_run.t_converged < 30.0
    assert tr.time_to(1e-6) <= paper_run.t_converged
    stopped = tr["time"] >= paper_run.t_converged
    assert np.all(tr["phase"][stopped] == 0)
    assert np.all(tr["q1_dot"][stopped] == 0) and np.all(tr["q3_dot"][stopped] == 0)
    assert tr["chi_norm"][-1] <= 1e-6


def test_paper_case_stays_far_from_singularities_and_on_the_board(paper_run):
    tr = paper_run.trajectory
    assert tr["singularity_margin"].min() > 0.3
    assert np.all(tr["on_board"] == 1)


def test_phase_machine_turns_lands_on_tau_zero_and_stops(paper_run):
    tr = paper_run.trajectory
    phase, tau = tr["phase"], tr["theta_e"]
    outbound = phase[0]
    assert outbound in (1, -1)
    changes = np.nonzero(np.diff(phase))[0] + 1
    assert len(changes) >= 2 and phase[-1] == 0
    for k in changes:
        if phase[k - 1] == -outbound:  # a landing: tau at that sample is 0 to round-off
            assert abs(tau[k]) < 1e-12
    assert np.abs(tau).max() <= ControllerParams().tau_max + 2.0 * 1e-3  # tau_max plus one step
    assert int(tr["switches"][-1]) == int(np.sum(np.abs(np.diff(phase[phase != 0])) == 2))


def test_from_a_start_off_the_step_grid_the_last_step_of_each_return_lands_exactly_on_tau_zero():
    # theta_e0 = 0.3001 rad: tau is no whole number of steps of mu3 h = 0.002 rad from 0, so only the
    # last return step's scaled mu3 lands it; without the scaling the loop never converges
    r = reference.run(start={**reference.NOMINAL_START, "theta_e0": 0.3001}, t_stop=15.0, stop_when_converged=True)
    tr = r.trajectory
    assert r.converged and r.t_converged == pytest.approx(9.514, abs=1e-3)
    phase, tau, mu3 = tr["phase"], tr["theta_e"], tr["mu3"]
    outbound = phase[0]
    landings = [k for k in np.nonzero(np.diff(phase))[0] + 1 if phase[k - 1] == -outbound]
    assert landings
    for k in landings:
        assert abs(tau[k]) <= LAND_TOL  # exactly on 0 but for round-off
        assert 0 < abs(mu3[k - 1]) < ControllerParams().mu3_max - 1e-9  # the landing step was scaled


# Regression pins: the figures of the fixed-design rules on the nominal start, as found on 2026-12-13;
# each next to a test that derives or bounds it from the closed-form time-state solution.
@pytest.mark.parametrize("tau_max, time, switches", [(2 * math.pi, 15.322, 5), (4 * math.pi, 12.568, 1)])
def test_regression_pin_of_the_fixed_design_predictive_rule(tau_max, time, switches):
    r = reference.run(
        controller_params=ControllerParams(turn_rule=TurnRule.PREDICTIVE, tau_max=tau_max),
        t_stop=30.0,
        stop_when_converged=True,
    )
    assert r.t_converged == pytest.approx(time, abs=1e-9) and r.trajectory["switches"][-1] == switches


@pytest.mark.parametrize("tau_max", [2 * math.pi, 4 * math.pi])
def test_the_predictive_rule_flies_whole_excursions_of_tau_max_but_the_last(tau_max):
    # each excursion that does not turn early goes out to tau_max and back: 2 tau_max / mu3 s; the
    # time to converge is that per excursion but the last, plus the last one's own, plus a step
    p = ControllerParams(turn_rule=TurnRule.PREDICTIVE, tau_max=tau_max)
    r = reference.run(controller_params=p, t_stop=30.0, stop_when_converged=True)
    excursions = (int(r.trajectory["switches"][-1]) + 1) // 2
    whole = 2 * tau_max / p.mu3_max
    assert (excursions - 1) * whole < r.t_converged <= excursions * whole + 2e-3


def test_regression_pin_of_the_papers_literal_rule_and_its_derivation():
    p = ControllerParams(turn_rule=TurnRule.PAPER)
    r = reference.run(controller_params=p, t_stop=40.0, stop_when_converged=True)
    tr = r.trajectory
    assert r.t_converged == pytest.approx(23.058, abs=1e-9) and tr["switches"][-1] == 1  # the pin
    turn = int(np.argmax(tr["phase"] == -1))
    xi = np.sqrt(tr["xb"] ** 2 + tr["yb"] ** 2 + tr["xe"] ** 2 + (tr["ye"] - 0.35) ** 2)
    assert xi[turn] <= 1e-6 < xi[turn - 2]
    # derived: the outbound closed loop d xi/d tau = (A - B K+) xi from xi0 in closed form; |xi| first
    # falls to eps_stop at tau_turn, and the run is tau_turn out and tau_turn back at |mu3|
    c = TimeStateController(p)
    start = reference.NOMINAL_START
    xi0 = np.array([start["xb0"], start["yb0"], start["xe0"] - p.x_g, start["ye0"] - p.y_g])
    taus = np.arange(0.0, 30.0, 1e-4)
    lam, v = np.linalg.eig(A - B @ c.k_plus)
    path = np.real((v * np.exp(np.outer(taus, lam))[:, None, :]) @ np.linalg.solve(v, xi0))
    tau_turn = taus[np.argmax(np.linalg.norm(path, axis=1) <= p.eps_stop)]
    assert r.t_converged == pytest.approx(2 * tau_turn / p.mu3_max, abs=5e-3)


def test_mu3_magnitude_is_the_paper_value_except_on_landing_steps(paper_run):
    tr = paper_run.trajectory
    mu3 = np.abs(tr["mu3"][tr["phase"] != 0])
    assert mu3.max() == 2.0
    assert np.mean(mu3 == 2.0) > 0.99


def test_twenty_random_starts_converge_within_120_s():
    # twenty of the seeded box's starts in the Python model (the fifty of tests/native/test_native_controller.py
    # run 2 s each through both kinds of FMU, for the same bits)
    times = []
    for start in random_starts(20):
        r = reference.run(start=start, t_stop=120.0, stop_when_converged=True)
        assert r.converged, start
        times.append(r.t_converged)
    assert max(times) < 120.0


def test_a_stopped_controller_starts_over_when_the_plant_leaves_the_goal():
    ctrl = TimeStateController()
    q1, q2 = inverse(ctrl.params.geometry, 0.0, 0.35)
    cmd = ctrl.step(Measurement(xb=0.0, yb=0.0, xe=0.0, ye=0.35, theta_e=0.0, q1=q1, q2=q2), 1e-3)
    assert cmd.phase == 0 and cmd.converged
    cmd = ctrl.step(Measurement(xb=0.002, yb=0.0, xe=0.0, ye=0.35, theta_e=0.0, q1=q1, q2=q2), 1e-3)
    assert cmd.phase == 1 and not cmd.converged and cmd.mu3 == 2.0


def test_command_delay_predicts_the_plant_one_step_ahead():
    """With command_delay = 1 the command from the plant at t equals the undelayed one at t + h."""
    pp = PlantParams()
    delayed = TimeStateController(ControllerParams(command_delay=1, turn_rule=TurnRule.PREDICTIVE))
    direct = TimeStateController(ControllerParams(turn_rule=TurnRule.PREDICTIVE))
    s = plant.initial_state(pp, **reference.NOMINAL_START)
    y = plant.outputs(pp, s)
    h = 1e-3
    first = direct.step(Measurement.of(y), h)
    delayed.state.last_q_dot = first[:3]
    delayed.state.started, delayed.state.phase = True, 1
    s1 = plant.step(pp, s, *first[:3], h)
    y1 = plant.outputs(pp, s1)
    expected = direct.step(Measurement.of(y1), h)
    got = delayed.step(Measurement.of(y), h)
    assert got._replace(delay=0) == expected and got.delay == 1


def closed_loop(controller: TimeStateController, late: int, n_steps: int, h: float = 1e-3) -> list:
    """The library plant under `controller` with the command acting `late` steps late (0 or 1)."""
    pp = PlantParams()
    s = plant.initial_state(pp, **reference.NOMINAL_START)
    acting, rows = (0.0, 0.0, 0.0), []
    for _ in range(n_steps):
        cmd = controller.step(Measurement.of(plant.outputs(pp, s)), h)
        now = cmd[:3] if late == 0 else acting
        s, acting = plant.step(pp, s, *now, h), cmd[:3]
        rows.append((s, cmd))
    return rows


@pytest.mark.parametrize("late", [0, 1])
def test_by_default_the_controller_detects_whether_its_command_acts_at_once_or_one_step_late(late):
    auto = closed_loop(TimeStateController(), late, 400)
    told = closed_loop(TimeStateController(ControllerParams(command_delay=late)), late, 400)
    assert [c.delay for _, c in auto[2:]] == [late] * 398  # known from the first move on
    assert [s for s, _ in auto] == [s for s, _ in told]  # and then the same run as when told


def test_a_command_delay_that_is_not_detect_0_or_1_is_refused():
    with pytest.raises(ValueError, match="command_delay"):
        ControllerParams(command_delay=2)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(eps_restart=1e-7), "eps_restart"),
        (dict(max_restarts=-2), "max_restarts"),
        (dict(mismatch_tol=0.0), "mismatch_tol"),
    ],
)
def test_bad_stop_and_mismatch_parameters_are_refused(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ControllerParams(**kwargs)


# (1, 2, 8, 1), the gentlest design of the family, has a double real pole, -sqrt(2)
@pytest.mark.parametrize("weights", [(1, 2, 10, 1), (5, 0.1, 0, 1), (1, 1, 0, 1), (1, 2, 8, 1)])
def test_predicted_landing_is_the_phase_minus_closed_loop_run_back_to_tau_zero(weights):
    c = TimeStateController(ControllerParams(weights=LqWeights(*weights)))
    xi = np.array([0.03, -0.02, 0.1, -0.07])
    for tau in (0.0, 0.4, 1.3, 5.0):
        expected = np.linalg.norm(scipy.linalg.expm(-(A - B @ c.k_minus) * tau) @ xi)
        assert c.predicted_landing(tuple(xi), tau) == pytest.approx(expected, rel=1e-12, abs=1e-15)


def stopped_at_goal(**kwargs) -> tuple[TimeStateController, float, float]:
    ctrl = TimeStateController(ControllerParams(**kwargs))
    q1, q2 = inverse(ctrl.params.geometry, 0.0, 0.35)
    assert ctrl.step(Measurement(0.0, 0.0, 0.0, 0.35, 0.0, q1, q2), 1e-3).converged
    return ctrl, q1, q2


def test_with_hysteresis_a_stopped_controller_stays_stopped_inside_the_restart_band():
    ctrl, q1, q2 = stopped_at_goal(eps_restart=1e-4)
    cmd = ctrl.step(Measurement(5e-5, 0.0, 0.0, 0.35, 0.0, q1, q2), 1e-3)  # above eps_stop, inside the band
    assert cmd.phase == 0 and cmd.converged and cmd.q1_dot == 0.0 and cmd.restarts == 0
    cmd = ctrl.step(Measurement(2e-4, 0.0, 0.0, 0.35, 0.0, q1, q2), 1e-3)  # beyond it: start over
    assert cmd.phase != 0 and not cmd.converged and ctrl.state.budget.excursions == 1


def test_past_max_restarts_the_controller_holds_still_and_says_so():
    p = ControllerParams(turn_rule=TurnRule.PREDICTIVE, tau_max=2 * math.pi, max_restarts=1)  # needs 3 excursions
    tr = reference.run(controller_params=p, t_stop=30.0).trajectory
    k = int(np.argmax(tr["holding"] == 1))
    assert k > 0 and np.all(tr["holding"][k:] == 1) and not tr["converged"].any()
    assert np.all(tr["phase"][k:] == 0) and all(np.all(tr[n][k:] == 0.0) for n in ("q1_dot", "q2_dot", "q3_dot"))
    assert tr["restarts"][-1] == 1 and abs(tr["theta_e"][k]) < 1e-12  # it stopped on a landing


def test_the_geometry_mismatch_tolerance_is_a_parameter():
    from ballplate.model.pantograph import Geometry

    pp = PlantParams(Geometry(0.2381, 0.05))  # 0.1 mm longer links than the controller assumes
    y = Measurement.of(plant.outputs(pp, plant.initial_state(pp, **reference.NOMINAL_START)))
    with pytest.raises(KinematicsError, match="same l and d"):
        strict = TimeStateController()
        strict.step(y, 1e-3)  # (the first sample is held) ...
        strict.step(y, 1e-3)  # ... the second is refused
    tolerant = TimeStateController(ControllerParams(mismatch_tol=1e-3))
    assert tolerant.step(y, 1e-3).phase != 0


def test_at_tau_max_a_due_recheck_turns_instead_of_planning():
    """The sample where tau first passes tau_max with a re-check due: the controller turns (the plan
    would have no span left), instead of raising from an empty choice."""
    p = ControllerParams(tau_max=2 * math.pi, command_delay=0)
    c = TimeStateController(p)
    q1, q2 = inverse(p.geometry, 0.0, 0.35)
    st = c.state
    st.started, st.phase = True, 1
    st.excursion.design, st.excursion.direction, st.excursion.recheck_at = 0, 1, 0.0
    pose = forward(p.geometry, q1, q2)
    tau = 2 * math.pi + 1e-3
    y = Measurement(0.01, 0.0, pose.xe, pose.ye, tau, q1, q2)
    cmd = c.step(y, 1e-2)
    assert cmd.phase == -1 and cmd.switches == 1


# the seeded starts of the box (helpers.starts.random_starts) on which runs raised before the turn at
# tau_max came before the re-check (found by running every start on the code before the fix)
ABORTED_2PI_10MS = [89, 118, 119, 142, 161, 189, 193]  # 7 of the first 200
ABORTED_2PI_MU3_6 = [10, 13, 18, 71]  # 4 of the first 100


@pytest.mark.parametrize(
    "kwargs, h, starts",
    [
        (dict(tau_max=2 * math.pi), 1e-2, ABORTED_2PI_10MS),
        (dict(tau_max=2 * math.pi, mu3_max=6.0), 1e-3, ABORTED_2PI_MU3_6),
    ],
)
def test_starts_of_the_box_that_aborted_at_tau_max_now_run(kwargs, h, starts):
    """Seeded starts of the robustness box on which the run raised at tau_max (ValueError: max() arg is
    an empty sequence) before the turn came first: they run to their end and converge."""
    for i in starts:
        r = reference.run(
            controller_params=ControllerParams(**kwargs),
            start=random_starts(200)[i],
            h=h,
            t_stop=40.0,
            stop_when_converged=True,
        )
        assert r.converged, i
