"""Time-state control of the ball between floor and board (Sec. 3, Sec. 4.3, eq. 15-27).

Coordinates (eq. 15-16): xi = (xb, yb, xe - xg, ye - yg) in m, tau = theta_e in rad.
Inputs (eq. 17-19): mu1 = u1/u3, mu2 = u2/u3 (m/rad), mu3 = u3 = theta_e_dot (rad/s).
The time-state form (eq. 20) and the two LQ gains K+ (tau increasing) and K- (tau decreasing)
are in lq.py.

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

__all__ = [  # the contract (contract.py) with the controller
    "AUTO_DELAY",
    "COMMAND_DOC",
    "LAND_TOL",
    "LOOP",
    "MEASUREMENT_DOC",
    "OrientationMode",
    "TurnRule",
    "Command",
    "ControllerParams",
    "ControllerState",
    "Measurement",
    "TimeStateController",
]

import cmath
import math
import sys
from collections.abc import Sequence
from typing import NamedTuple

from . import loops, plant, schedule
from .contract import (
    AUTO_DELAY,
    COMMAND_DOC,
    LOOP,
    MEASUREMENT_DOC,
    Command,
    ControllerParams,
    ControllerState,
    Measurement,
    OrientationMode,
    TurnRule,
    as_rows,
)
from .lq import LqWeights, closed_loop
from .pantograph import Geometry, KinematicsError, forward, forward_or_none, joint_speeds

LAND_TOL = 1e-10  # rad: |tau| below this after the landing step counts as tau = 0
ANGLE_LIMIT = 1e3  # rad: inputs theta_e, q1, q2 beyond this are refused (not a state of the plant)
DELAY_TOL = 1e-9  # rad: a board-angle advance this close to mu3 h shows which command acted


class _Excursion(NamedTuple):
    """One design flown in one outbound direction: outbound and return gains (2 x 4, as tuples) and
    the modes of the return closed loop, for the landing prediction."""

    k_out: tuple
    k_back: tuple
    landing: schedule.Modes


def _excursions(k_plus, k_minus, up: schedule.Modes, down: schedule.Modes) -> dict[int, _Excursion]:
    """The design's excursion for each outbound direction (+1: K+ out, K- back; -1: the mirror), with
    `up` and `down` the closed loops of K+ and K- (schedule.Modes)."""
    kp, km = as_rows(k_plus), as_rows(k_minus)
    return {1: _Excursion(kp, km, down), -1: _Excursion(km, kp, up)}


def _chi_norm(xi: tuple[float, float, float, float], tau: float) -> float:
    """|chi| of eq. 10 (SI units mixed: m and rad) from xi (eq. 15) and tau (eq. 16)."""
    return math.sqrt(xi[0] ** 2 + xi[1] ** 2 + xi[2] ** 2 + xi[3] ** 2 + tau * tau)


def _landing(back: schedule.Modes, xi: tuple[float, float, float, float], tau: float) -> float:
    """|xi| on arrival at tau = 0 under the return closed loop `back`, started at tau."""
    y0, y1, y2, y3 = back.at(xi, -tau)  # xi(0) = expm(-F tau) xi(tau)
    return math.sqrt(y0 * y0 + y1 * y1 + y2 * y2 + y3 * y3)


class TimeStateController:
    """Sampled time-state controller: reads the plant at t_k and commands joint speeds for [t_k, t_k + h]."""

    def __init__(self, params: ControllerParams | None = None, family: Sequence[LqWeights] = schedule.FAMILY) -> None:
        """The controller with `params`; the scheduler's designs are the first family_size of `family`."""
        self.params = p = params or ControllerParams()
        self.k_plus, self.k_minus = p.weights.gains()
        self._fixed = _excursions(
            self.k_plus,
            self.k_minus,
            schedule.Modes(closed_loop(self.k_plus)),
            schedule.Modes(closed_loop(self.k_minus)),
        )
        self._modes = self._fixed[1].landing
        self.designs = (
            [schedule.Design(w) for w in family[: p.family_size]] if p.turn_rule == TurnRule.SCHEDULED else []
        )
        self._family = [_excursions(d.k_plus, d.k_minus, d.up, d.down) for d in self.designs]
        # for command_delay = 1: the plant's motion, without its singularity guard or (in effect) board edge
        self._plant_model = plant.PlantParams(p.geometry, board_half_width=sys.float_info.max, margin_limit=0.0)
        self.state = ControllerState()

    def reset(self) -> None:
        """Back to the start: not started, no switches."""
        self.state = ControllerState()

    def predicted_landing(self, xi: tuple[float, float, float, float], tau: float) -> float:
        """|xi| on arrival at tau = 0 if phase -1 of the fixed design started now at tau (m)."""
        return _landing(self._modes, xi, tau)

    def _excursion(self) -> _Excursion:
        st = self.state
        return (self._family[st.excursion.design] if st.excursion.design >= 0 else self._fixed)[st.excursion.direction]

    def step(self, y: Measurement, h: float) -> Command:
        """Command for the step [t, t + h] (h in s) from the plant measured at t.

        Raises SingularityError when the commanded motion starts too close to a singularity,
        KinematicsError when it would leave the workspace within the step or when the inputs do
        not fit this controller's l and d, ValueError for inputs that cannot be a plant state.
        """
        p, st = self.params, self.state
        _check_measurement(p.geometry, y, h)
        if p.orientation_mode != OrientationMode.POSITION and not st.watch.q_moved:
            loops.watch(p, st.watch, y)
        if p.command_delay == AUTO_DELAY and st.delay.theta_prev is not None:
            self._detect_delay(y.theta_e)
        if st.budget.elapsed >= p.budget and not self._done():  # out of time: hold still, wherever it is
            st.budget.holding, st.phase = True, 0
        st.budget.elapsed += h
        delay = st.delay.detected if p.command_delay == AUTO_DELAY else p.command_delay
        if not st.started and not st.held_start and not self._consistent(forward_or_none(p.geometry, y.q1, y.q2), y):
            # Importers that do not pass the initial outputs on (fmpy.ssp) give zeros on the first
            # step: hold still once; the next sample is the plant at rest, and a real mismatch of l
            # or d is reported then.
            st.held_start = True
            chi_norm = _chi_norm((y.xb, y.yb, y.xe - p.x_g, y.ye - p.y_g), y.theta_e)
            cmd = Command(**{**self._diagnostics(delay, chi_norm, loops.errors(p, y)), "restarts": 0, "holding": False})
        else:
            # with a motor lag, control the rest state q + T w: its rate is the command exactly, so
            # with delay 1 it is predicted at t + h from the command acting now like the lag-free plant
            seen = self._at_rest(y, st.motor_speeds) if p.motor_lag > 0.0 else y
            cmd = self._command(self._predict(seen, h) if delay else seen, h, delay)
        if p.motor_lag > 0.0:  # the motors over [t, t + h] follow the command acting then
            st.motor_speeds = self._lagged(st.last_q_dot if delay else cmd[:3], h)
        st.last_q_dot = cmd[:3]
        st.delay.theta_prev, st.delay.h_prev, st.delay.mu3_sent = y.theta_e, h, (cmd.mu3, st.delay.mu3_sent[0])
        return cmd

    def _diagnostics(self, delay: int, chi_norm: float, errors: tuple[float, float]) -> dict:
        """The fields of a Command that report the controller's state, by name."""
        st = self.state
        return dict(
            switches=st.switches,
            design=st.excursion.design,
            delay=delay,
            restarts=st.budget.restarts,
            holding=st.budget.holding,
            chi_norm=chi_norm,
            orientation_error=errors[0],
            tilt_error=errors[1],
        )

    def _done(self) -> bool:
        """Stopped at the goal: the position, and the orientation as orientation_mode asks."""
        st = self.state
        return (
            st.converged
            and st.phase == 0
            and (self.params.orientation_mode == OrientationMode.POSITION or st.loop.oriented)
        )

    def _detect_delay(self, theta_e: float) -> None:
        """Which command moved the board since the last sample: the last one (delay 0) or the one before (1);
        and whether it moved at all (not: the plant does not follow, or the inputs are not connected)."""
        st = self.state
        advance = theta_e - st.delay.theta_prev
        st.delay.stalled = advance == 0.0 and st.delay.mu3_sent[0] != 0.0 and st.delay.mu3_sent[1] != 0.0
        off_0 = abs(advance - st.delay.mu3_sent[0] * st.delay.h_prev)
        off_1 = abs(advance - st.delay.mu3_sent[1] * st.delay.h_prev)
        if off_0 <= DELAY_TOL < off_1:
            st.delay.detected = 0
        elif off_1 <= DELAY_TOL < off_0:
            st.delay.detected = 1

    def _consistent(self, pose, y: Measurement) -> bool:
        return pose is not None and abs(pose.xe - y.xe) + abs(pose.ye - y.ye) <= self.params.mismatch_tol

    def _check_consistent(self, pose, y: Measurement) -> None:
        """The measured board centre must be where q1, q2 put it with this controller's l and d."""
        if not self._consistent(pose, y):
            g = self.params.geometry
            raise KinematicsError(
                f"inputs inconsistent with l = {g.l} m, d = {g.d} m: q1, q2 put E at ({pose.xe:.9g}, {pose.ye:.9g}) m "
                f"but the inputs say ({y.xe:.9g}, {y.ye:.9g}) m; plant and controller must have the same l and d"
            )

    def _predict(self, y: Measurement, h: float) -> Measurement:
        """The plant measured at t + h, from y at t under the command acting over [t, t + h]."""
        pp = self._plant_model
        pose = forward(pp.geometry, y.q1, y.q2)
        self._check_consistent(pose, y)
        q3 = y.theta_e - pose.phi1  # theta_e = phi1 + q3
        q, norm = loops.measured(y)
        s = plant.step(
            pp,
            plant.PlantState(y.q1, y.q2, q3, y.xb, y.yb, *q),
            *self.state.last_q_dot,
            h,
            attitude=loops.is_rotation(norm),
        )
        return Measurement.of(plant.outputs(pp, s))

    def _lagged(self, u: tuple, h: float) -> tuple[float, float, float]:
        """The modelled motor speeds (rad/s) after h s of the command u (rad/s), from motor_speeds."""
        decay = math.exp(-h / self.params.motor_lag)
        return tuple(ui + (wi - ui) * decay for ui, wi in zip(u, self.state.motor_speeds))

    def _at_rest(self, y: Measurement, w: tuple) -> Measurement:
        """Where the plant measured as y would come to rest if the command stopped now: each joint
        turns on by motor_lag * w (the integral of w e^(-t/T)); E and theta_e follow from the
        pantograph, the ball from eq. 12-13 over that motion to first order. y itself when the rest
        pose is out of reach."""
        g, lag = self.params.geometry, self.params.motor_lag
        pose = forward(g, y.q1, y.q2)
        q1, q2 = y.q1 + lag * w[0], y.q2 + lag * w[1]
        rest = forward_or_none(g, q1, q2)
        if rest is None:
            return y
        theta = rest.phi1 + (y.theta_e - pose.phi1) + lag * w[2]  # theta_e = phi1 + q3
        z = cmath.exp(0.5j * (theta - y.theta_e)) * complex(y.xb, y.yb) - 0.5 * complex(
            rest.xe - pose.xe, rest.ye - pose.ye
        )
        return y._replace(xb=z.real, yb=z.imag, xe=rest.xe, ye=rest.ye, theta_e=theta, q1=q1, q2=q2)

    def _turn_or_land(self, xi: tuple, tau: float, chi_norm: float) -> None:
        """The phase machine at a sample (Sec. 3 steps 1-2): start, turn, land, stop or start over.

        An excursion flies outbound (phase = direction) until it turns, then returns (phase =
        -direction) and lands on tau = 0; direction +1 is the paper's order."""
        p, st = self.params, self.state
        if st.budget.holding:
            return
        if st.converged and chi_norm > p.restart_threshold:  # moved off the goal since the stop: start over
            st.started = st.converged = False
        if not st.started:
            st.started = True
            if chi_norm <= p.eps_stop:
                st.converged = True
            else:
                self._start_excursion(xi, tau)
        sigma = st.excursion.direction
        if st.phase == sigma and sigma * tau > 0.0:
            bounded = sigma * tau >= p.tau_max and p.turn_rule != TurnRule.PAPER
            if (
                not bounded and self.designs and sigma * tau >= st.excursion.recheck_at
            ):  # (at tau_max it turns: no plan)
                self._recheck(xi, tau)
            if bounded or self._small(xi, tau) <= p.turn_margin * p.eps_stop:
                st.phase, st.switches = -sigma, st.switches + 1
        elif st.phase == -sigma and sigma * tau <= LAND_TOL:
            if chi_norm <= p.eps_stop:
                st.phase, st.converged = 0, True
            else:
                self._start_excursion(xi, tau)
                if st.phase == sigma:  # tau turns back (else it runs on through 0, or holds)
                    st.switches += 1

    def _small(self, xi: tuple, tau: float) -> float:
        """What the turn test compares with turn_margin eps_stop: its predicted landing, or for the
        paper's literal rule |xi| / turn_margin (that is, |xi| itself against eps_stop)."""
        if self.params.turn_rule == TurnRule.PAPER:
            return math.sqrt(xi[0] ** 2 + xi[1] ** 2 + xi[2] ** 2 + xi[3] ** 2) * self.params.turn_margin
        return _landing(self._excursion().landing, xi, tau)

    def _plan(self, xi: tuple, tau: float, directions: tuple, designs: list | None = None) -> schedule.Plan:
        """The scheduler's choice among `designs` (default: the whole family) from (xi, tau)."""
        p = self.params
        return schedule.plan(
            self.designs if designs is None else designs,
            p.geometry,
            (p.x_g, p.y_g),
            p.limits,
            xi,
            tau,
            p.turn_margin * p.eps_stop,
            p.tau_max,
            p.mu3_max,
            directions,
        )

    def _start_excursion(self, xi: tuple, tau: float) -> None:
        """Choose the design and outbound direction of a new excursion (scheduled), or the fixed one;
        past max_restarts, hold still instead."""
        st = self.state
        if st.budget.exhausted(self.params):
            st.budget.holding, st.phase = True, 0
            return
        st.budget.excursions += 1
        if self.designs:
            chosen = self._plan(xi, tau, (1, -1))
            st.excursion.design, st.excursion.direction = chosen.design, chosen.direction
            st.excursion.recheck_at = st.excursion.direction * tau + self.params.recheck
        else:
            st.excursion.design, st.excursion.direction = -1, 1
        st.phase = st.excursion.direction

    def _recheck(self, xi: tuple, tau: float) -> None:
        """Check that the rest of the excursion, as predicted from here, still keeps the limits; if
        not, re-plan it in its direction and take the design that picks."""
        st = self.state
        flown = self._plan(xi, tau, (st.excursion.direction,), [self.designs[st.excursion.design]])
        if flown is not None and not flown.safe:  # (None: tau at tau_max, the turn is now)
            st.excursion.design = self._plan(xi, tau, (st.excursion.direction,)).design
        st.excursion.recheck_at = st.excursion.direction * tau + self.params.recheck

    def _command(self, y: Measurement, h: float, delay: int) -> Command:
        p, st = self.params, self.state
        xi = (y.xb, y.yb, y.xe - p.x_g, y.ye - p.y_g)  # eq. 15
        tau = y.theta_e  # eq. 16
        chi_norm = _chi_norm(xi, tau)
        errors = loops.errors(p, y)
        if st.phase == LOOP:
            return self._fly(y, h, delay, chi_norm, errors)
        self._turn_or_land(xi, tau, chi_norm)
        if p.orientation_mode != OrientationMode.POSITION and st.phase == 0 and st.converged and not st.budget.holding:
            loops.check_live(p, st.watch)
            seen = loops.averaged(p, st.loop, y)
            if seen is not None:
                st.loop.oriented = loops.error(p, seen) <= p.orientation_tol
                if not st.loop.oriented and loops.start(p, st, y, seen, h):
                    return self._fly(y, h, delay, chi_norm, errors)
        elif st.loop.q_count:  # readings at rest are averaged only while at rest
            st.loop.q_sum, st.loop.q_count = (0.0, 0.0, 0.0, 0.0), 0
        if st.phase == 0:
            return Command(converged=self._done(), **self._diagnostics(delay, chi_norm, errors))
        excursion, sigma = self._excursion(), st.excursion.direction
        if st.phase == sigma:
            k, mu3 = excursion.k_out, sigma * p.mu3_max
        else:
            k, mu3 = excursion.k_back, -sigma * min(p.mu3_max, sigma * tau / h)  # land on tau = 0 exactly
        mu1 = -(k[0][0] * xi[0] + k[0][1] * xi[1] + k[0][2] * xi[2] + k[0][3] * xi[3])
        mu2 = -(k[1][0] * xi[0] + k[1][1] * xi[1] + k[1][2] * xi[2] + k[1][3] * xi[3])
        pose = forward(p.geometry, y.q1, y.q2)
        if not delay:  # (predicted inputs are consistent by construction)
            self._check_consistent(pose, y)
        q1_dot, q2_dot = joint_speeds(pose, mu1 * mu3, mu2 * mu3, p.margin_limit)  # eq. 22-24
        phi1_next = forward(p.geometry, y.q1 + q1_dot * h, y.q2 + q2_dot * h).phi1
        q3_dot = mu3 - (phi1_next - pose.phi1) / h  # eq. 26-27 with theta_e = phi1 + q3
        return Command(
            q1_dot=q1_dot,
            q2_dot=q2_dot,
            q3_dot=q3_dot,
            mu1=mu1,
            mu2=mu2,
            mu3=mu3,
            phase=st.phase,
            **self._diagnostics(delay, chi_norm, errors),
        )

    def _fly(self, y: Measurement, h: float, delay: int, chi_norm: float, errors: tuple) -> Command:
        """The step of an orientation loop (loops.fly), theta_e held still."""
        pose = forward(self.params.geometry, y.q1, y.q2)
        if not delay:
            self._check_consistent(pose, y)
        q1_dot, q2_dot, q3_dot = loops.fly(self.params, self.state, y, h, pose)
        return Command(
            q1_dot=q1_dot, q2_dot=q2_dot, q3_dot=q3_dot, phase=LOOP, **self._diagnostics(delay, chi_norm, errors)
        )


def _check_measurement(g: Geometry, y: Measurement, h: float) -> None:
    """Refuse inputs that cannot be a state of the plant: not finite, beyond its reach, absurd angles,
    quaternion components beyond 2 (a unit quaternion's are at most 1)."""
    reach = 2.0 * g.l + g.d  # m: no point of the plant (or a ball on its board) is this far out
    limits = (reach, reach, reach, reach, ANGLE_LIMIT, ANGLE_LIMIT, ANGLE_LIMIT, 2.0, 2.0, 2.0, 2.0)
    for name, value, limit in zip(Measurement._fields, y, limits):
        if not -limit <= value <= limit:
            unit = MEASUREMENT_DOC[name][0]
            raise ValueError(f"input {name} = {value!r} {unit}: must be finite and within +/-{limit:g} {unit}")
    if not 0.0 < h < math.inf:
        raise ValueError(f"h = {h!r} s: must be finite and > 0")
