"""FMU adapter: the time-state controller of the ball-plate system, ballplate.model.timestate.

In doStep(t, h) it reads its inputs (the plant at t) and sets the joint speeds to hold over
[t, t + h]: step it before the plant (Gauss-Seidel) to reproduce the in-process loop exactly.
Every start value is the library's default (ControllerParams, LqWeights, Geometry).
"""

import math
from dataclasses import asdict
from operator import attrgetter

from ...model import plant, schedule, timestate
from ...model.lq import LqWeights
from ...model.pantograph import Geometry
from ..slave import DefaultExperiment, SafeSlave  # the base every ballplate FMU shares

DEFAULTS = timestate.ControllerParams()
WEIGHTS = LqWeights()
LIMITS = DEFAULTS.limits
TURN_RULES = timestate.TURN_RULES  # the Integer parameter turn_rule indexes these
ORIENTATION_MODES = timestate.ORIENTATION_MODES  # the Integer parameter orientation_mode indexes these
# the inputs start at the plant's initial outputs for its default pose, so that a tool running the
# controller alone (unconnected, as a checker does) steps from a plant state
_PLANT = plant.PlantParams()
START_INPUTS = timestate.Measurement.of(
    plant.outputs(_PLANT, plant.initial_state(_PLANT, **asdict(plant.InitialPose())))
)


class TimeStateController(SafeSlave):
    description = (
        "Time-state controller (board angle as time axis, LQ feedback for tau increasing and "
        "decreasing) commanding the joint speeds of the ball-plate pantograph"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = "parameter"
        self.declare("l", P, DEFAULTS.geometry.l, "m", "length of every pantograph link (as the plant)")
        self.declare("d", P, DEFAULTS.geometry.d, "m", "distance between the arm roots (as the plant)")
        self.declare("x_g", P, DEFAULTS.x_g, "m", "goal of the board centre and the ball, x")
        self.declare("y_g", P, DEFAULTS.y_g, "m", "goal of the board centre and the ball, y")
        self.declare("mu3_max", P, DEFAULTS.mu3_max, "rad/s", "speed of the new time axis |mu3|")
        self.declare("q_ball", P, WEIGHTS.q_ball, "1", "LQ state weight on the ball offset (xb, yb)")
        self.declare("q_board", P, WEIGHTS.q_board, "1", "LQ state weight on the board offset (xe - x_g, ye - y_g)")
        self.declare("q_psi", P, WEIGHTS.q_psi, "1", "LQ state weight on psi = ball offset + board offset / 2")
        self.declare("r_mu", P, WEIGHTS.r, "1", "LQ input weight on (mu1, mu2)")
        self.declare("eps_stop", P, DEFAULTS.eps_stop, "1", "stop when |chi| <= eps_stop at tau = 0 (SI norm of chi)")
        self.declare("tau_max", P, DEFAULTS.tau_max, "rad", "largest excursion of tau in one increasing phase")
        self.declare(
            "turn_margin",
            P,
            DEFAULTS.turn_margin,
            "1",
            "turn when the predicted |xi| at tau = 0 is <= turn_margin * eps_stop",
        )
        self.declare(
            "turn_rule",
            P,
            TURN_RULES.index(DEFAULTS.turn_rule),
            None,
            "0: the paper's literal rule (turn when |xi| <= eps_stop); 1: predictive (turn when the landing "
            "is predicted <= turn_margin eps_stop); 2: scheduled (the fastest safe design of the family)",
        )
        self.declare(
            "family_size",
            P,
            len(DEFAULTS.family),
            None,
            f"designs of the family the scheduler may use, gentlest first (1 to {len(DEFAULTS.family)})",
        )
        self.declare("safe_margin", P, LIMITS.min_margin, "1", "smallest singularity margin a scheduled path may reach")
        self.declare(
            "board_half_width", P, LIMITS.board_half_width, "m", "half-width of the plant's board (as the plant)"
        )
        self.declare(
            "ball_edge", P, LIMITS.ball_edge, "m", "closest a scheduled path may bring the ball to the board edge"
        )
        self.declare(
            "max_joint_speed", P, LIMITS.max_joint_speed, "rad/s", "largest joint speed a scheduled path may need"
        )
        self.declare(
            "max_board_speed", P, LIMITS.max_board_speed, "m/s", "largest board speed a scheduled path may need"
        )
        self.declare(
            "recheck", P, DEFAULTS.recheck, "rad", "the scheduled plan is checked again every recheck rad of tau"
        )
        self.declare(
            "eps_restart",
            P,
            0.0,
            "1",
            "once stopped, start over only when |chi| exceeds this (hysteresis, >= eps_stop; 0: eps_stop)",
        )
        self.declare(
            "max_restarts",
            P,
            DEFAULTS.max_restarts,
            None,
            "excursions allowed after the first; past it the controller holds still (-1: no limit)",
        )
        self.declare(
            "time_budget",
            P,
            0.0,
            "s",
            "stop at the goal within this long, else hold still (output holding; 0: no limit)",
        )
        self.declare(
            "mismatch_tol",
            P,
            DEFAULTS.mismatch_tol,
            "m",
            "measured E farther than this from where q1, q2 "
            "put it with l and d is refused as a geometry mismatch with the plant",
        )
        self.declare(
            "motor_lag",
            P,
            DEFAULTS.motor_lag,
            "s",
            "the motors' first-order lag as the controller assumes "
            "it (0: none); it then controls the state the plant would come to rest in",
        )
        self.declare(
            "command_delay",
            P,
            DEFAULTS.command_delay,
            None,
            "-1: detect from the plant's response whether the command acts at once or one step late; "
            "0: it acts over [t, t+h] (Gauss-Seidel); 1: one step late (Jacobi), the plant at t+h is predicted",
        )
        self.declare(
            "orientation_mode",
            P,
            ORIENTATION_MODES.index(DEFAULTS.orientation_mode),
            None,
            "0: position only (the paper); 1: also the ball's body z axis to the goal's (tilt); 2: also the "
            "ball's whole orientation to the goal (loops with theta_e still once at the goal)",
        )
        for name, value in zip(("q_goal_w", "q_goal_x", "q_goal_y", "q_goal_z"), DEFAULTS.q_goal):
            self.declare(
                name,
                P,
                value,
                "1",
                f"goal orientation of the ball, body to world, {name[-1]} (normalised by the controller)",
            )
        self.declare(
            "orientation_tol",
            P,
            DEFAULTS.orientation_tol,
            "deg",
            "orientation (or tilt) error within which the goal counts as reached",
        )
        self.declare("ball_radius", P, DEFAULTS.ball_radius, "m", "ball radius (as the plant)")
        self.declare(
            "loop_speed",
            P,
            DEFAULTS.loop_speed,
            "m/s",
            "peak speed of the ball's centre in an orientation loop (the board moves twice as fast)",
        )
        self.declare(
            "orientation_samples",
            P,
            DEFAULTS.orientation_samples,
            None,
            "orientation readings averaged "
            "(the ball at rest at the goal) for each decision to fly a loop or stop (1: each sample)",
        )
        source = {
            "xb": "xb_sensed, the ball sensor (or xb)",
            "yb": "yb_sensed, the ball sensor (or yb)",
            **{f"ball_q{c}": f"ball_q{c}_sensed, the sensor (or ball_q{c})" for c in "wxyz"},
        }
        doc = {
            name: (unit, f"{text} (plant output {source.get(name, name)})")
            for name, (unit, text) in timestate.MEASUREMENT_DOC.items()
        }
        self.declare_inputs(START_INPUTS, doc)
        self.declare_outputs(timestate.Command(orientation_error=0.0, tilt_error=0.0), timestate.COMMAND_DOC)
        self._controller = None
        self._read_inputs = attrgetter(*timestate.Measurement._fields)

    def _params(self):
        weights = LqWeights(self.q_ball, self.q_board, self.q_psi, self.r_mu)
        return timestate.ControllerParams.from_weights(
            weights,
            geometry=Geometry(self.l, self.d),
            x_g=self.x_g,
            y_g=self.y_g,
            mu3_max=self.mu3_max,
            eps_stop=self.eps_stop,
            tau_max=self.tau_max,
            turn_margin=self.turn_margin,
            command_delay=self.command_delay,
            turn_rule=self._turn_rule(),
            family=self._family(),
            limits=schedule.Limits(
                self.safe_margin, self.board_half_width, self.ball_edge, self.max_joint_speed, self.max_board_speed
            ),
            recheck=self.recheck,
            eps_restart=self.eps_restart or None,
            max_restarts=self.max_restarts,
            mismatch_tol=self.mismatch_tol,
            motor_lag=self.motor_lag,
            time_budget=self.time_budget or math.inf,
            orientation_mode=self._orientation_mode(),
            q_goal=(self.q_goal_w, self.q_goal_x, self.q_goal_y, self.q_goal_z),
            orientation_tol=self.orientation_tol,
            ball_radius=self.ball_radius,
            loop_speed=self.loop_speed,
            orientation_samples=self.orientation_samples,
        )

    def _orientation_mode(self):
        if self.orientation_mode not in range(len(ORIENTATION_MODES)):
            raise ValueError(
                f"orientation_mode = {self.orientation_mode!r}: must be 0 (position), 1 (tilt) or 2 (attitude)"
            )
        return ORIENTATION_MODES[self.orientation_mode]

    def _turn_rule(self):
        if self.turn_rule not in range(len(TURN_RULES)):
            raise ValueError(f"turn_rule = {self.turn_rule!r}: must be 0 (paper), 1 (predictive) or 2 (scheduled)")
        return TURN_RULES[self.turn_rule]

    def _family(self):
        if not 1 <= self.family_size <= len(DEFAULTS.family):
            raise ValueError(f"family_size = {self.family_size!r}: must be 1 to {len(DEFAULTS.family)}")
        return DEFAULTS.family[: self.family_size]

    def _initialize(self):
        self._controller = timestate.TimeStateController(self._params())

    def _step(self, t, h):
        held, holding, stalled = (
            self._controller.state.held_start,
            self._controller.state.holding,
            self._controller.state.stalled,
        )
        self._publish(self._controller.step(timestate.Measurement._make(self._read_inputs(self)), h))
        if self._controller.state.stalled and not stalled:
            self._warning(
                f"t = {t!r} s: the board angle theta_e has not moved over the last step although the "
                "commands turned it: the plant does not follow (are the inputs connected to the plant's "
                "outputs?)"
            )
        if self._controller.state.held_start and not held:
            self._warning(
                f"the inputs at t = {t!r} s are not a plant state (did the importer pass the plant's "
                "initial outputs on?); holding still for this first step"
            )
        if self._controller.state.holding and not holding:
            why = (
                f"time_budget = {self.time_budget} s ran out"
                if self._controller.state.elapsed > self.time_budget > 0
                else f"max_restarts = {self.max_restarts} excursions after the first did not reach |chi| <= eps_stop"
                + (" and the orientation within orientation_tol" if self.orientation_mode else "")
            )
            self._warning(f"t = {t!r} s: {why} (|chi| = {self.chi_norm:.3g}); holding still (output holding)")

    def _model_state(self):
        return self._controller.state.to_dict()

    def _restore_model_state(self, state):
        if self._controller is None:
            self._controller = timestate.TimeStateController(self._params())
        self._controller.state = timestate.ControllerState.from_dict(state)
