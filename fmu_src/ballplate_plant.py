"""FMU adapter: the ball-plate plant (five-bar pantograph, board, rolling ball), ballplate.model.plant,
and its ball sensor, ballplate.model.sensor.

Joint speeds q1_dot, q2_dot, q3_dot are held over each communication step. The parameters are the
FMU variables of PlantParams, InitialPose and SensorParams (model/declared.py), in this order, each
start value the library's default (the ideal plant and sensor); the outputs start at the default
initial pose. The true state is in the plant outputs; the ball as the sensor reports it is in
xb_sensed, yb_sensed (the controller's xb, yb are connected to them).
"""

from dataclasses import asdict

from ...model import declared, plant, sensor
from ..slave import DefaultExperiment, SafeSlave  # the base every ballplate FMU shares

DEFAULTS = plant.PlantParams()
START = plant.InitialPose()
PARTS = declared.Parts(  # what the FMU is made of, in this order, each field as the model declares it
    parameters=(plant.PlantParams, plant.InitialPose, sensor.SensorParams),
    inputs=(plant.JointSpeeds,),
    outputs=(plant.PlantOutputs, sensor.SensorOutputs),
)


class BallPlatePlant(SafeSlave):
    ARRAYS = declared.arrays(*PARTS.outputs)  # ball_q, ball_q_sensed: one Float64 array each in FMI 3.0
    description = (
        "Ball rolling without slipping between a fixed floor and a board carried by a five-bar "
        "pantograph (Motors 1, 2) and turned by Motor 3; joint speeds held over each step"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for params in PARTS.parameters:
            self.declare_parameters(params)
        self.declare_inputs(plant.JointSpeeds(), declared.signal_docs(plant.JointSpeeds))
        start = plant.initial_state(DEFAULTS, **asdict(START))
        initial = declared.initial_dependencies(*PARTS.outputs)
        self.declare_outputs(plant.outputs(DEFAULTS, start), plant.OUTPUT_DOC, depends_on=initial)
        self.declare_outputs(
            sensor.SensorOutputs(start.xb, start.yb, *_quaternion(start)), sensor.SENSOR_DOC, depends_on=initial
        )
        self._params = None
        self._state = None
        self._sensor = None

    def _initialize(self):
        self._params = self.parameters(plant.PlantParams)
        self._sensor = sensor.Sensor(self.parameters(sensor.SensorParams))
        self._state = plant.initial_state(self._params, **asdict(self.parameters(plant.InitialPose)))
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
        self._params = self.parameters(plant.PlantParams)
        self._state = plant.PlantState(*state["state"])
        self._sensor = sensor.Sensor(self.parameters(sensor.SensorParams))
        self._sensor.restore(state["sensor"])


def _quaternion(state):
    return state.qw, state.qx, state.qy, state.qz
