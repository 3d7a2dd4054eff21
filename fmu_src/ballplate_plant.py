"""FMU adapter: the ball-plate plant (five-bar pantograph, board, rolling ball), ballplate.model.plant,
and its ball sensor, ballplate.model.sensor.

Joint speeds q1_dot, q2_dot, q3_dot are held over each communication step. Every start value is
the library's default (PlantParams, InitialPose, SensorParams: the ideal plant and sensor); the
outputs start at the default initial pose. The true state is in the plant outputs; the ball as
the sensor reports it is in xb_sensed, yb_sensed (the controller's xb, yb are connected to them).
"""

from dataclasses import asdict
from typing import NamedTuple

from ...model import plant, sensor
from ...model.pantograph import Geometry
from ..slave import DefaultExperiment, SafeSlave  # the base every ballplate FMU shares

DEFAULTS = plant.PlantParams()
START = plant.InitialPose()
SENSOR = sensor.SensorParams()
SPEED_LIMIT_MODES = plant.SPEED_LIMIT_MODES  # the Integer parameter speed_limit_mode indexes these


class JointSpeeds(NamedTuple):
    q1_dot: float = 0.0
    q2_dot: float = 0.0
    q3_dot: float = 0.0


INPUT_DOC = {
    "q1_dot": ("rad/s", "Motor 1 speed (link 1 of Arm 1)"),
    "q2_dot": ("rad/s", "Motor 2 speed (link 1 of Arm 2)"),
    "q3_dot": ("rad/s", "Motor 3 speed (board relative to Arm 1's distal link)"),
}


# the parameters each output's initial value is calculated from (exitInitializationMode)
_POSE = ("l", "d", "xe0", "ye0")
INITIAL_DEPENDENCIES = {
    "q1": _POSE,
    "q2": _POSE,
    "q3": (*_POSE, "theta_e0"),
    "xe": _POSE,
    "ye": _POSE,
    "theta_e": (*_POSE, "theta_e0"),
    "xb": ("xb0",),
    "yb": ("yb0",),
    "x_ball": (*_POSE, "xb0"),
    "y_ball": (*_POSE, "yb0"),
    "on_board": (*_POSE, "theta_e0", "xb0", "yb0", "board_half_width"),
    "singularity_margin": _POSE,
    "xb_sensed": ("xb0", "sensor_noise", "sensor_seed"),
    "yb_sensed": ("yb0", "sensor_noise", "sensor_seed"),
    **{f"ball_q{c}_sensed": ("orientation_noise", "sensor_seed") for c in "wxyz"},
}


class BallPlatePlant(SafeSlave):
    ARRAYS = {
        "ball_q": ("ball_qw", "ball_qx", "ball_qy", "ball_qz"),  # one Float64 array each in FMI 3.0
        "ball_q_sensed": ("ball_qw_sensed", "ball_qx_sensed", "ball_qy_sensed", "ball_qz_sensed"),
    }
    description = (
        "Ball rolling without slipping between a fixed floor and a board carried by a five-bar "
        "pantograph (Motors 1, 2) and turned by Motor 3; joint speeds held over each step"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = "parameter"
        self.declare("l", P, DEFAULTS.geometry.l, "m", "length of every pantograph link")
        self.declare("d", P, DEFAULTS.geometry.d, "m", "distance between the roots of Arm 1 (at the origin) and Arm 2")
        self.declare(
            "board_half_width", P, DEFAULTS.board_half_width, "m", "half-width of the square board centred on E"
        )
        self.declare(
            "max_joint_speed",
            P,
            DEFAULTS.max_joint_speed,
            "rad/s",
            "largest |q_dot| a motor accepts; a faster command is refused",
        )
        self.declare("xe0", P, START.xe0, "m", "initial board centre E, x")
        self.declare("ye0", P, START.ye0, "m", "initial board centre E, y")
        self.declare("theta_e0", P, START.theta_e0, "rad", "initial board angle")
        self.declare("xb0", P, START.xb0, "m", "initial ball centre relative to E, world x")
        self.declare("yb0", P, START.yb0, "m", "initial ball centre relative to E, world y")
        self.declare(
            "speed_limit_mode",
            P,
            SPEED_LIMIT_MODES.index(DEFAULTS.speed_limit_mode),
            None,
            "a joint speed beyond max_joint_speed: 0 refuses the step, 1 saturates the speed",
        )
        self.declare("ball_radius", P, DEFAULTS.ball_radius, "m", "ball radius (its orientation only)")
        self.declare(
            "rolling_ratio",
            P,
            DEFAULTS.rolling_ratio,
            "1",
            "ball centre velocity over the board velocity at the contact (0.5: no slip)",
        )
        self.declare(
            "motor_lag",
            P,
            DEFAULTS.motor_lag,
            "s",
            "time constant of each motor's first-order lag behind its commanded speed (0: none)",
        )
        self.declare(
            "sensor_noise", P, SENSOR.noise_std, "m", "standard deviation of the ball sensor's noise, each axis"
        )
        self.declare("sensor_seed", P, SENSOR.seed, None, "seed of the ball sensor's noise", unsigned=True)
        self.declare("sensor_delay", P, SENSOR.delay_steps, None, "latency of the ball sensor, communication steps")
        self.declare(
            "orientation_noise",
            P,
            SENSOR.orientation_noise,
            "deg",
            "standard deviation of the sensed orientation's error about each world axis",
        )
        self.declare_inputs(JointSpeeds(), INPUT_DOC)
        start = plant.initial_state(DEFAULTS, **asdict(START))
        self.declare_outputs(plant.outputs(DEFAULTS, start), plant.OUTPUT_DOC, depends_on=INITIAL_DEPENDENCIES)
        self.declare_outputs(
            sensor.SensorOutputs(start.xb, start.yb, *_quaternion(start)),
            sensor.SENSOR_DOC,
            depends_on=INITIAL_DEPENDENCIES,
        )
        self._params = None
        self._state = None
        self._sensor = None

    def _initialize(self):
        self._params = self._plant_params()
        self._sensor = sensor.Sensor(self._sensor_params())
        self._state = plant.initial_state(self._params, self.xe0, self.ye0, self.theta_e0, self.xb0, self.yb0)
        self._publish(plant.outputs(self._params, self._state))
        self._publish(self._sensor.read(self._state.xb, self._state.yb, _quaternion(self._state)))

    def _step(self, t, h):
        moved = False
        try:
            self._state = plant.step(self._params, self._state, self.q1_dot, self.q2_dot, self.q3_dot, h)
            moved = True
        except plant.BallLeftBoard as exc:  # the step completes, and is reported as refused
            self._state, moved = exc.state, True
            raise
        finally:
            self._publish(plant.outputs(self._params, self._state))
            if moved:  # a refused step takes no time, so no reading
                self._publish(self._sensor.read(self._state.xb, self._state.yb, _quaternion(self._state)))

    def _model_state(self):
        return {"state": list(self._state), "sensor": self._sensor.to_dict()}

    def _restore_model_state(self, state):
        self._params = self._plant_params()
        self._state = plant.PlantState(*state["state"])
        self._sensor = sensor.Sensor(self._sensor_params())
        self._sensor.restore(state["sensor"])

    def _plant_params(self):
        if self.speed_limit_mode not in range(len(SPEED_LIMIT_MODES)):
            raise ValueError(f"speed_limit_mode = {self.speed_limit_mode!r}: must be 0 (refuse) or 1 (saturate)")
        return plant.PlantParams(
            Geometry(self.l, self.d),
            self.board_half_width,
            max_joint_speed=self.max_joint_speed,
            speed_limit_mode=SPEED_LIMIT_MODES[self.speed_limit_mode],
            ball_radius=self.ball_radius,
            rolling_ratio=self.rolling_ratio,
            motor_lag=self.motor_lag,
        )

    def _sensor_params(self):
        return sensor.SensorParams(self.sensor_noise, self.sensor_seed, self.sensor_delay, self.orientation_noise)


def _quaternion(state):
    return state.qw, state.qx, state.qy, state.qz
