"""FMU adapter: the time-state controller of the ball-plate system, ballplate.timestate.

In doStep(t, h) it reads its inputs (the plant at t) and sets the joint speeds to hold over
[t, t + h]: step it before the plant (Gauss-Seidel) to reproduce the in-process loop exactly.
"""
import dataclasses
import math

from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from ballplate.fmu_adapter import SafeSlave as Fmi2Slave  # the base every ballplate FMU shares
from ballplate.pantograph import Geometry
from ballplate import timestate


class TimeStateController(Fmi2Slave):
    description = ("Time-state controller (board angle as time axis, LQ feedback for tau increasing and "
                   "decreasing) commanding the joint speeds of the ball-plate pantograph")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P, I, O = "parameter", "input", "output"
        self.declare("l", P, 0.238, "m", "length of every pantograph link (as the plant)")
        self.declare("d", P, 0.05, "m", "distance between the arm roots (as the plant)")
        self.declare("x_g", P, 0.0, "m", "goal of the board centre and the ball, x")
        self.declare("y_g", P, 0.35, "m", "goal of the board centre and the ball, y")
        self.declare("mu3_max", P, 2.0, "rad/s", "speed of the new time axis |mu3|")
        self.declare("q_ball", P, 1.0, "1", "LQ state weight on the ball offset (xb, yb)")
        self.declare("q_board", P, 2.0, "1", "LQ state weight on the board offset (xe - x_g, ye - y_g)")
        self.declare("q_psi", P, 10.0, "1", "LQ state weight on psi = ball offset + board offset / 2")
        self.declare("r_mu", P, 1.0, "1", "LQ input weight on (mu1, mu2)")
        self.declare("eps_stop", P, 1e-6, "1", "stop when |chi| <= eps_stop at tau = 0 (SI norm of chi)")
        self.declare("tau_max", P, 2 * math.pi, "rad", "largest excursion of tau in one increasing phase")
        self.declare("turn_margin", P, 0.5, "1", "turn when the predicted |xi| at tau = 0 is <= turn_margin * eps_stop")
        self.declare("command_delay", P, 0, None, "0: command acts over [t, t+h] (Gauss-Seidel, controller first); "
                     "1: it acts one step late (Jacobi masters), the controller predicts the plant at t+h")
        self.declare("xb", I, 0.0, "m", "ball centre relative to E, world x (plant output xb)")
        self.declare("yb", I, 0.0, "m", "ball centre relative to E, world y (plant output yb)")
        self.declare("xe", I, 0.0, "m", "board centre E, x (plant output xe)")
        self.declare("ye", I, 0.0, "m", "board centre E, y (plant output ye)")
        self.declare("theta_e", I, 0.0, "rad", "board angle (plant output theta_e)")
        self.declare("q1", I, 0.0, "rad", "Motor 1 angle (plant output q1)")
        self.declare("q2", I, 0.0, "rad", "Motor 2 angle (plant output q2)")
        self.declare("q1_dot", O, 0.0, "rad/s", "Motor 1 speed to hold over the step")
        self.declare("q2_dot", O, 0.0, "rad/s", "Motor 2 speed to hold over the step")
        self.declare("q3_dot", O, 0.0, "rad/s", "Motor 3 speed to hold over the step")
        self.declare("mu1", O, 0.0, "m/rad", "board x velocity per board angular velocity, u1/u3 (eq. 17)")
        self.declare("mu2", O, 0.0, "m/rad", "board y velocity per board angular velocity, u2/u3 (eq. 18)")
        self.declare("mu3", O, 0.0, "rad/s", "board angular velocity, speed of the time axis (eq. 19)")
        self.declare("phase", O, 0, None, "+1 tau increasing, -1 tau decreasing, 0 stopped")
        self.declare("switches", O, 0, None, "reversals of the direction of tau so far")
        self.declare("chi_norm", O, 0.0, "1", "|chi| of eq. 10 at the last sample (SI units mixed: m and rad)")
        self.declare("converged", O, False, None, "stopped at the goal with |chi| <= eps_stop")
        self._controller = None

    def _params(self):
        Q, R = timestate.lq_weights(self.q_ball, self.q_board, self.q_psi, self.r_mu)
        return timestate.ControllerParams(
            Geometry(self.l, self.d), self.x_g, self.y_g, self.mu3_max,
            tuple(map(tuple, Q.tolist())), tuple(map(tuple, R.tolist())),
            self.eps_stop, self.tau_max, self.turn_margin, command_delay=self.command_delay,
        )

    def _initialize(self):
        self._controller = timestate.TimeStateController(self._params())

    def _step(self, t, h):
        held = self._controller.state.held_start
        self._publish(self._controller.step(self.xb, self.yb, self.xe, self.ye, self.theta_e, self.q1, self.q2, h))
        if self._controller.state.held_start and not held:
            self.log(f"{self.instance_name}: the inputs at t = {t!r} s are not a plant state (did the importer pass "
                     "the plant's initial outputs on?); holding still for this first step", Fmi2Status.warning)

    def _model_state(self):
        return dataclasses.asdict(self._controller.state)

    def _restore_model_state(self, state):
        if self._controller is None:
            self._controller = timestate.TimeStateController(self._params())
        state = dict(state, last_q_dot=tuple(state["last_q_dot"]))
        self._controller.state = timestate.ControllerState(**state)
