"""FMU adapter: the ball-plate plant (five-bar pantograph, board, rolling ball), ballplate.plant.

Joint speeds q1_dot, q2_dot, q3_dot are held over each communication step.
"""
from pythonfmu import DefaultExperiment

from ballplate import plant
from ballplate.fmu_adapter import FmuError
from ballplate.fmu_adapter import SafeSlave as Fmi2Slave  # the base every ballplate FMU shares
from ballplate.pantograph import Geometry


class BallPlatePlant(Fmi2Slave):
    description = ("Ball rolling without slipping between a fixed floor and a board carried by a five-bar "
                   "pantograph (Motors 1, 2) and turned by Motor 3; joint speeds held over each step")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P, I, O = "parameter", "input", "output"
        self.declare("l", P, 0.238, "m", "length of every pantograph link")
        self.declare("d", P, 0.05, "m", "distance between the roots of Arm 1 (at the origin) and Arm 2")
        self.declare("board_half_width", P, 0.15, "m", "half-width of the square board centred on E")
        self.declare("max_joint_speed", P, 50.0, "rad/s", "largest |q_dot| a motor accepts; a faster command is refused")
        self.declare("xe0", P, 0.10, "m", "initial board centre E, x")
        self.declare("ye0", P, 0.28, "m", "initial board centre E, y")
        self.declare("theta_e0", P, 0.0, "rad", "initial board angle")
        self.declare("xb0", P, 0.03, "m", "initial ball centre relative to E, world x")
        self.declare("yb0", P, -0.02, "m", "initial ball centre relative to E, world y")
        self.declare("q1_dot", I, 0.0, "rad/s", "Motor 1 speed (link 1 of Arm 1)")
        self.declare("q2_dot", I, 0.0, "rad/s", "Motor 2 speed (link 1 of Arm 2)")
        self.declare("q3_dot", I, 0.0, "rad/s", "Motor 3 speed (board relative to Arm 1's distal link)")
        self.declare("q1", O, 0.0, "rad", "absolute angle of link 1 of Arm 1")
        self.declare("q2", O, 0.0, "rad", "absolute angle of link 1 of Arm 2")
        self.declare("q3", O, 0.0, "rad", "board angle relative to Arm 1's distal link")
        self.declare("xe", O, 0.0, "m", "board centre E, x")
        self.declare("ye", O, 0.0, "m", "board centre E, y")
        self.declare("theta_e", O, 0.0, "rad", "board angle, phi1 + q3")
        self.declare("xb", O, 0.0, "m", "ball centre relative to E, world x")
        self.declare("yb", O, 0.0, "m", "ball centre relative to E, world y")
        self.declare("x_ball", O, 0.0, "m", "ball centre, world x")
        self.declare("y_ball", O, 0.0, "m", "ball centre, world y")
        self.declare("on_board", O, True, None, "ball centre within the board")
        self.declare("singularity_margin", O, 1.0, "1", "smallest pantograph singularity measure (0 = singular)")
        self._params = None
        self._state = None

    def _initialize(self):
        self._params = self._plant_params()
        self._state = plant.initial_state(self._params, self.xe0, self.ye0, self.theta_e0, self.xb0, self.yb0)
        self._publish(plant.outputs(self._params, self._state))

    def _step(self, t, h):
        if not self.on_board:
            raise FmuError(f"the ball has left the board (ball at ({self.xb:.4g}, {self.yb:.4g}) m from E, "
                           f"board half-width {self.board_half_width} m)")
        self._state = plant.step(self._params, self._state, self.q1_dot, self.q2_dot, self.q3_dot, h)
        self._publish(plant.outputs(self._params, self._state))
        if not self.on_board:
            raise FmuError(f"the ball left the board during this step (ball at ({self.xb:.4g}, {self.yb:.4g}) m "
                           f"from E, board half-width {self.board_half_width} m)")

    def _model_state(self):
        return {"state": list(self._state)}

    def _restore_model_state(self, state):
        self._params = self._plant_params()
        self._state = plant.PlantState(*state["state"])

    def _plant_params(self):
        return plant.PlantParams(Geometry(self.l, self.d), self.board_half_width, max_joint_speed=self.max_joint_speed)
