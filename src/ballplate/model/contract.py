"""The time-state controller's contract (timestate.py): its parameters, what it measures, what it
commands and its state. Lengths m, angles rad, speeds rad/s; each parameter is declared once, with
its FMU variable (declared.py).

Parameters that need more than their one-line description:
- turn_rule: PAPER is the literal reading (phase +1 until |xi| <= eps_stop, then phase -1; the paper
  bounds no excursion, so tau_max does not apply); PREDICTIVE runs phase +1 until the landing of phase
  -1 is predicted to be small; SCHEDULED (the default) takes, at each excursion's start, the fastest
  design of the first `family_size` of schedule.FAMILY and outbound direction whose predicted path keeps
  `limits`, predicts the rest of the path again every `recheck` rad of the outbound phase and re-plans it
  if it no longer keeps them (schedule.py). `weights`: the fixed design's LQ weights, used by PAPER and
  PREDICTIVE.
- eps_restart 0 means eps_stop, time_budget 0 (or inf) no limit, as their descriptions say: a
  parameter's value is its FMU variable's.
- max_restarts, time_budget: past them the controller holds still and says so (`holding`) instead of
  turning the board forever.
- command_delay: AUTO_DELAY (-1, the default) to detect it, or the number of steps by which the command
  computed from the plant at t acts late: 0 when it acts over [t, t + h] (Gauss-Seidel, either order),
  1 when it acts over [t + h, t + 2h] (Jacobi masters). With delay 1 the controller predicts the plant at
  t + h from the command acting now with the plant model (exact when the plant has the same l and d)
  and controls that state. Detection: theta_e advances by exactly mu3 h over a held step, so the board
  angle's advance tells which command moved the plant (the last one: delay 0, the one before: delay 1)
  whenever those two commands differ in mu3, as they do on the first move; until then delay 0 is assumed.
- orientation_mode: POSITION (the paper's goal), TILT (also the ball's body z axis to q_goal's) or
  ATTITUDE (also the ball's whole orientation to q_goal). Once stopped at the goal, the controller then
  flies loops of the ball with theta_e held still (attitude.py), measures, and repeats until the
  orientation is within orientation_tol; the position controller cleans up what a loop left. Each loop
  counts as an excursion (max_restarts, time_budget). orientation_samples: readings averaged (the ball at
  rest at the goal) for each decision to fly a loop or stop, and for its plan.
- motor_lag: the controller then tracks the motors' speeds w from its own commands and controls the
  state the plant would come to rest in if the commands stopped now, q + motor_lag w (per joint, with the
  board and ball moved accordingly to first order, eq. 12-13): that state obeys d/dt (q + T w) = u
  exactly, so the lag drops out of the loop.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Annotated, NamedTuple

from . import attitude, orientation, plant, schedule, sensor
from .declared import (
    FINITE,
    NOT_NEGATIVE,
    POSITIVE,
    Interval,
    OneOf,
    Reads,
    Signal,
    check,
    group,
    internal,
    signal_docs,
    sources,
    var,
)
from .lq import LqWeights
from .pantograph import Geometry, KinematicsError, inverse

AUTO_DELAY = -1  # command_delay: detect whether the command acts at once or one step late
LOOP = 2  # phase: an orientation loop with theta_e held still (loops.py)


class TurnRule(enum.IntEnum):
    """When phase +1 turns (the Integer parameter turn_rule; the module docstring says more)."""

    PAPER = 0
    PREDICTIVE = 1
    SCHEDULED = 2


class OrientationMode(enum.IntEnum):
    """What the controller brings to the goal besides the position (the Integer parameter orientation_mode)."""

    POSITION = 0
    TILT = 1
    ATTITUDE = 2


def as_rows(m) -> tuple:
    """A matrix (any sequence of rows) as a tuple of rows of floats."""
    return tuple(tuple(float(x) for x in row) for row in m)


def goal_fields(q) -> dict[str, float]:
    """The parameters q_goal_w .. q_goal_z of the goal orientation q = (w, x, y, z)."""
    w, x, y, z = q
    return {"q_goal_w": w, "q_goal_x": x, "q_goal_y": y, "q_goal_z": z}


# -- the rules across the controller's fields (declared.py) -----------------------------------
def restart_not_below_stop(p: ControllerParams) -> str | None:
    """A restart threshold is eps_stop (0) or above it: else the controller would start over at once."""
    if p.eps_restart == 0.0 or p.eps_restart >= p.eps_stop:
        return None
    return f"eps_restart = {p.eps_restart!r}: must be >= eps_stop = {p.eps_stop!r} (or 0 for eps_stop)"


def goal_is_rotation(p: ControllerParams) -> str | None:
    """The goal orientation is a quaternion that can be normalised."""
    q = (p.q_goal_w, p.q_goal_x, p.q_goal_y, p.q_goal_z)
    if math.hypot(*q) > 1e-6:
        return None
    return f"q_goal_w .. q_goal_z = {q!r}: must not all be 0 (|q| > 1e-6)"


def goal_reachable(p: ControllerParams) -> str | None:
    """The goal (x_g, y_g) is in reach of both arms."""
    try:
        inverse(p.geometry, p.x_g, p.y_g)
    except KinematicsError as exc:
        return f"goal: {exc}"
    return None


@dataclass(frozen=True)
class ControllerParams:
    """Time-state controller parameters (the module docstring says more of some)."""

    geometry: Geometry = group(Geometry, suffix=" (as the plant)")
    x_g: float = var(0.0, "m", "goal of the board centre and the ball, x", FINITE)
    y_g: float = var(0.35, "m", "goal of the board centre and the ball, y", FINITE)
    mu3_max: float = var(2.0, "rad/s", "speed of the new time axis |mu3|", POSITIVE)
    weights: LqWeights = group(LqWeights)  # the fixed design's (turn_rule paper, predictive)
    eps_stop: float = var(1e-6, "1", "stop when |chi| <= eps_stop at tau = 0 (SI norm of chi)", POSITIVE)
    tau_max: float = var(
        4.0 * math.pi,
        "rad",
        "largest excursion of tau in one increasing phase",
        Interval(0.0, math.inf, low_open=True),
    )
    turn_margin: float = var(
        0.5,
        "1",
        "turn when the predicted |xi| at tau = 0 is <= turn_margin * eps_stop",
        Interval(0.0, 1.0, low_open=True),
    )
    margin_limit: float = internal(
        0.02,
        "the singularity measure at or below which a commanded motion is refused",
        Interval(0.0, 1.0, high_open=True),
    )
    turn_rule: TurnRule = var(
        TurnRule.SCHEDULED,
        None,
        "0: the paper's literal rule (turn when |xi| <= eps_stop); 1: predictive (turn when the landing "
        "is predicted <= turn_margin eps_stop); 2: scheduled (the fastest safe design of the family)",
        OneOf.of(TurnRule),
    )
    family_size: int = var(
        len(schedule.FAMILY),
        None,
        f"designs of the family the scheduler may use, gentlest first (1 to {len(schedule.FAMILY)})",
        Interval(1, len(schedule.FAMILY), text=f"1 to {len(schedule.FAMILY)}"),
    )
    limits: schedule.Limits = group(schedule.Limits)
    recheck: float = var(
        0.5,
        "rad",
        "the scheduled plan is checked again every recheck rad of tau",
        Interval(0.0, math.inf, low_open=True, text="> 0"),
    )
    eps_restart: float = var(
        0.0,
        "1",
        "once stopped, start over only when |chi| exceeds this (hysteresis, >= eps_stop; 0: eps_stop)",
        NOT_NEGATIVE,
    )
    max_restarts: int = var(
        -1,
        None,
        "excursions allowed after the first; past it the controller holds still (-1: no limit)",
        Interval(-1, math.inf, text=">= 0, or -1 for no limit"),
    )
    time_budget: float = var(
        0.0,
        "s",
        "stop at the goal within this long, else hold still (output holding; 0: no limit)",
        Interval(0.0, math.inf, text=">= 0 (0 or inf: no limit)"),
    )
    mismatch_tol: float = var(
        1e-6,
        "m",
        "measured E farther than this from where q1, q2 "
        "put it with l and d is refused as a geometry mismatch with the plant",
        POSITIVE,
    )
    motor_lag: float = var(
        0.0,
        "s",
        "the motors' first-order lag as the controller assumes "
        "it (0: none); it then controls the state the plant would come to rest in",
        Interval(0.0, 10.0),
    )
    command_delay: int = var(
        AUTO_DELAY,
        None,
        "-1: detect from the plant's response whether the command acts at once or one step late; "
        "0: it acts over [t, t+h] (Gauss-Seidel); 1: one step late (Jacobi), the plant at t+h is predicted",
        OneOf((AUTO_DELAY, 0, 1), text=f"{AUTO_DELAY} (detect), 0 or 1 (steps)"),
    )
    orientation_mode: OrientationMode = var(
        OrientationMode.POSITION,
        None,
        "0: position only (the paper); 1: also the ball's body z axis to the goal's (tilt); 2: also the "
        "ball's whole orientation to the goal (loops with theta_e still once at the goal)",
        OneOf.of(OrientationMode),
    )
    q_goal_w: float = var(
        1.0, "1", "goal orientation of the ball, body to world, w (normalised by the controller)", FINITE
    )
    q_goal_x: float = var(
        0.0, "1", "goal orientation of the ball, body to world, x (normalised by the controller)", FINITE
    )
    q_goal_y: float = var(
        0.0, "1", "goal orientation of the ball, body to world, y (normalised by the controller)", FINITE
    )
    q_goal_z: float = var(
        0.0, "1", "goal orientation of the ball, body to world, z (normalised by the controller)", FINITE
    )
    orientation_tol: float = var(
        0.1,
        "deg",
        "orientation (or tilt) error within which the goal counts as reached",
        Interval(0.0, 180.0, low_open=True, high_open=True),
    )
    ball_radius: float = var(0.02, "m", "ball radius (as the plant)", POSITIVE)
    loop_speed: float = var(
        0.25,
        "m/s",
        "peak speed of the ball's centre in an orientation loop (the board moves twice as fast)",
        POSITIVE,
    )
    orientation_samples: int = var(
        1,
        None,
        "orientation readings averaged "
        "(the ball at rest at the goal) for each decision to fly a loop or stop (1: each sample)",
        Interval(1, 100_000, text="a whole number in [1, 100000]"),
    )

    RULES = (restart_not_below_stop, goal_is_rotation, goal_reachable)  # rules across fields (declared.py)

    def __post_init__(self) -> None:
        check(self)

    @cached_property
    def q_goal(self) -> orientation.Quaternion:
        """The goal orientation, normalised (body to world, scalar first)."""
        return orientation.normalised((self.q_goal_w, self.q_goal_x, self.q_goal_y, self.q_goal_z))

    @property
    def restart_threshold(self) -> float:
        """|chi| above which a stopped controller starts over (eps_restart, or eps_stop for 0)."""
        return self.eps_restart or self.eps_stop

    @property
    def budget(self) -> float:
        """The time budget (s): time_budget, or inf for 0 (no limit)."""
        return self.time_budget or math.inf

    @property
    def family(self) -> tuple[LqWeights, ...]:
        """The designs the scheduler may use: the first family_size of schedule.FAMILY."""
        return schedule.FAMILY[: self.family_size]


_PLANT, _SENSOR = plant.PlantOutputs, sensor.SensorOutputs


class Measurement(NamedTuple):
    """What the controller reads of the plant at a sample: each field the plant output it names (the
    sensor's, standing for the true value beside it)."""

    xb: Annotated[float, Reads(_SENSOR, "xb_sensed", instead=(_PLANT, "xb"))]
    yb: Annotated[float, Reads(_SENSOR, "yb_sensed", instead=(_PLANT, "yb"))]
    xe: Annotated[float, Reads(_PLANT, "xe")]
    ye: Annotated[float, Reads(_PLANT, "ye")]
    theta_e: Annotated[float, Reads(_PLANT, "theta_e")]
    q1: Annotated[float, Reads(_PLANT, "q1")]
    q2: Annotated[float, Reads(_PLANT, "q2")]
    ball_qw: Annotated[float, Reads(_SENSOR, "ball_qw_sensed", instead=(_PLANT, "ball_qw"))] = 1.0
    ball_qx: Annotated[float, Reads(_SENSOR, "ball_qx_sensed", instead=(_PLANT, "ball_qx"))] = 0.0
    ball_qy: Annotated[float, Reads(_SENSOR, "ball_qy_sensed", instead=(_PLANT, "ball_qy"))] = 0.0
    ball_qz: Annotated[float, Reads(_SENSOR, "ball_qz_sensed", instead=(_PLANT, "ball_qz"))] = 0.0

    @classmethod
    def of(cls, y: plant.PlantOutputs, ball: tuple | None = None) -> Measurement:
        """The measurement in the plant outputs y; `ball`: the ball offset (m), and optionally its
        orientation after it, as a sensor reports them instead of y's true values."""
        ball = (y.xb, y.yb) if ball is None else tuple(ball)
        q = ball[2:6] if len(ball) >= 6 else (y.ball_qw, y.ball_qx, y.ball_qy, y.ball_qz)
        return cls(ball[0], ball[1], y.xe, y.ye, y.theta_e, y.q1, y.q2, *q)


MEASUREMENT_DOC = signal_docs(Measurement)  # unit and description of each field


class Command(NamedTuple):
    """What the controller commands for the next step, and its diagnostics (built by keyword; the
    defaults are the controller at rest, the order is the FMU's output order)."""

    q1_dot: Annotated[float, Signal("rad/s", "Motor 1 speed to hold over the step")] = 0.0
    q2_dot: Annotated[float, Signal("rad/s", "Motor 2 speed to hold over the step")] = 0.0
    q3_dot: Annotated[float, Signal("rad/s", "Motor 3 speed to hold over the step")] = 0.0
    mu1: Annotated[float, Signal("m/rad", "board x velocity per board angular velocity, u1/u3 (eq. 17)")] = 0.0
    mu2: Annotated[float, Signal("m/rad", "board y velocity per board angular velocity, u2/u3 (eq. 18)")] = 0.0
    mu3: Annotated[float, Signal("rad/s", "board angular velocity, speed of the time axis (eq. 19)")] = 0.0
    phase: Annotated[
        int,
        Signal(None, "+1 tau increasing, -1 tau decreasing, 0 stopped, 2 an orientation loop with theta_e held still"),
    ] = 0
    switches: Annotated[int, Signal(None, "reversals of the direction of tau so far")] = 0
    design: Annotated[
        int,
        Signal(None, "design in use: index in the family (turn_rule scheduled), -1 the fixed design (q_ball..r_mu)"),
    ] = -1
    delay: Annotated[
        int, Signal(None, "steps by which the command acts late, as used (detected when command_delay = -1): 0 or 1")
    ] = 0
    restarts: Annotated[int, Signal(None, "excursions started after the first")] = 0
    holding: Annotated[bool, Signal(None, "more than max_restarts excursions would be needed: holding still")] = False
    chi_norm: Annotated[float, Signal("1", "|chi| of eq. 10 at the last sample (SI units mixed: m and rad)")] = 0.0
    converged: Annotated[
        bool,
        Signal(
            None,
            "stopped at the goal with |chi| <= eps_stop (and, in orientation_mode 1 or 2, the "
            "orientation within orientation_tol)",
        ),
    ] = False
    orientation_error: Annotated[
        float, Signal("deg", "geodesic angle from the ball's orientation (inputs ball_q*) to the goal q_goal")
    ] = math.nan
    tilt_error: Annotated[float, Signal("deg", "angle between the ball's body z axis and the goal's")] = math.nan


COMMAND_DOC = signal_docs(Command)  # unit and description of each field
PLANT, CONTROLLER = "plant", "controller"  # the instances of the plant and the controller in the built-in scenarios


def wiring() -> list[tuple[str, str]]:
    """The connections between the plant and the controller, "instance.variable" (output, input), as
    their signals declare them: the controller's inputs from what each Reads, the plant's inputs
    (plant.JointSpeeds) from the controller's outputs of the same names."""
    links = [(f"{r.fmu}.{r.name}", f"{CONTROLLER}.{name}") for name, r in sources(Measurement).items()]
    return links + [(f"{CONTROLLER}.{name}", f"{PLANT}.{name}") for name in plant.JointSpeeds._fields]


class LoopStart(NamedTuple):
    """Where an orientation loop started: motor angles q1, q2 (rad), board angle (rad), the ball's
    centre and the board centre E in the world (m)."""

    q1: float
    q2: float
    theta_e: float
    cx: float
    cy: float
    ex: float
    ey: float


@dataclass
class DelayWatch:
    """command_delay -1: which command moved the board since the last sample (timestate._detect_delay)."""

    detected: int = 0  # steps by which the command acts late, as detected (0 until a move tells)
    theta_prev: float | None = None  # board angle at the previous sample, rad (None: no sample yet)
    h_prev: float = 0.0  # the previous step, s
    mu3_sent: tuple[float, float] = (0.0, 0.0)  # mu3 of the last command and of the one before, rad/s
    stalled: bool = False  # the board did not move over the last step although both commands turned it


@dataclass
class Excursion:
    """The excursion being flown (timestate): its outbound direction and design (schedule.py)."""

    direction: int = 1  # +1 tau up first, -1 down first
    design: int = -1  # index in the family, or -1 for the fixed design
    recheck_at: float = 0.0  # outbound progress |tau| at which the plan is checked next, rad


@dataclass
class Budget:
    """What the controller has spent against max_restarts and time_budget, and whether it holds still."""

    excursions: int = 0  # excursions (position and orientation loops) started so far
    elapsed: float = 0.0  # s of steps taken so far
    holding: bool = False  # past max_restarts or time_budget: holding still until reset

    def exhausted(self, p: ControllerParams) -> bool:
        """Whether another excursion would be more than max_restarts after the first."""
        return 0 <= p.max_restarts < self.excursions

    @property
    def restarts(self) -> int:
        """Excursions started after the first."""
        return max(self.excursions - 1, 0)


@dataclass
class LoopFlight:
    """The orientation loops (loops.py): the one being flown, the readings at rest averaged for the
    next decision, and the last one."""

    loop: attitude.Loop | None = None  # the loop being flown, or None
    start: LoopStart | None = None  # where it started
    time: float = 0.0  # s since it started
    loops: int = 0  # loops started so far
    oriented: bool = False  # at the last stop, the orientation was within orientation_tol
    q_sum: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # readings at rest summed (signs aligned)
    q_count: int = 0  # readings in q_sum


@dataclass
class InputWatch:
    """Until the orientation inputs first change: the first reading and how far the ball has rolled since
    (loops.watch, loops.check_live)."""

    q_first: tuple[float, float, float, float] | None = None  # the first orientation reading
    q_moved: bool = False  # the orientation inputs have differed from q_first since
    rolled: float = 0.0  # rad the ball rolled (centre path / ball_radius) while they had not
    centre_prev: tuple[float, float] = (0.0, 0.0)  # the ball centre in the world at the previous sample, m


@dataclass
class ControllerState:
    """Everything that decides the controller's future besides its parameters: the phase machine's own
    fields and one sub-state per concern."""

    phase: int = 0  # +1, -1, 0 stopped, LOOP
    switches: int = 0  # reversals of the direction of tau so far
    started: bool = False  # the first excursion (or the stop) has been decided
    converged: bool = False  # stopped at the goal with |chi| <= eps_stop
    held_start: bool = False  # the first sample was not a plant state (importer without initial values)
    last_q_dot: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the last command's joint speeds, rad/s
    motor_speeds: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the motors' speeds as modelled (motor_lag), rad/s
    delay: DelayWatch = field(default_factory=DelayWatch)
    excursion: Excursion = field(default_factory=Excursion)
    budget: Budget = field(default_factory=Budget)
    loop: LoopFlight = field(default_factory=LoopFlight)
    watch: InputWatch = field(default_factory=InputWatch)

    def to_dict(self) -> dict:
        """A JSON-serialisable copy (the sub-states as dicts, tuples as lists)."""
        return _plain(dataclasses.asdict(self))

    @classmethod
    def from_dict(cls, state: dict) -> ControllerState:
        """The state saved by `to_dict`."""
        d = _tuples(state)
        loop = dict(d["loop"])
        if loop["loop"] is not None:
            loop["loop"] = attitude.Loop(**loop["loop"])
        if loop["start"] is not None:
            loop["start"] = LoopStart(**loop["start"])
        return cls(
            **{k: v for k, v in d.items() if k not in _SUBSTATES},
            delay=DelayWatch(**d["delay"]),
            excursion=Excursion(**d["excursion"]),
            budget=Budget(**d["budget"]),
            loop=LoopFlight(**loop),
            watch=InputWatch(**d["watch"]),
        )


_SUBSTATES = ("delay", "excursion", "budget", "loop", "watch")


def _plain(x):
    """x with NamedTuples as dicts and tuples as lists, recursively (for JSON)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if hasattr(x, "_asdict"):
        return _plain(x._asdict())
    if isinstance(x, (tuple, list)):
        return [_plain(v) for v in x]
    return x


def _tuples(x):
    """x with lists as tuples, recursively (the inverse of _plain but for the NamedTuples)."""
    if isinstance(x, dict):
        return {k: _tuples(v) for k, v in x.items()}
    if isinstance(x, list):
        return tuple(_tuples(v) for v in x)
    return x
