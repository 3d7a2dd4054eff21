"""FMU adapter: the time-state controller of the ball-plate system, ballplate.model.timestate.

In doStep(t, h) it reads its inputs (the plant at t) and sets the joint speeds to hold over
[t, t + h]: step it before the plant (Gauss-Seidel) to reproduce the in-process loop exactly.
Its parameters are ControllerParams' FMU variables (model/declared.py), each start value the
library's default.
"""

from dataclasses import asdict
from operator import attrgetter

from ...model import declared, plant, timestate
from ..slave import DefaultExperiment, SafeSlave  # the base every ballplate FMU shares

# the inputs start at the plant's initial outputs for its default pose, so that a tool running the
# controller alone (unconnected, as a checker does) steps from a plant state
_PLANT = plant.PlantParams()
START_INPUTS = timestate.Measurement.of(
    plant.outputs(_PLANT, plant.initial_state(_PLANT, **asdict(plant.InitialPose())))
)


PARTS = declared.Parts(  # what the FMU is made of, each field as the model declares it
    parameters=(timestate.ControllerParams,), inputs=(timestate.Measurement,), outputs=(timestate.Command,)
)


class TimeStateController(SafeSlave):
    description = (
        "Time-state controller (board angle as time axis, LQ feedback for tau increasing and "
        "decreasing) commanding the joint speeds of the ball-plate pantograph"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for params in PARTS.parameters:
            self.declare_parameters(params)
        self.declare_inputs(START_INPUTS, timestate.MEASUREMENT_DOC)
        self.declare_outputs(timestate.Command(orientation_error=0.0, tilt_error=0.0), timestate.COMMAND_DOC)
        self._controller = None
        self._read_inputs = attrgetter(*timestate.Measurement._fields)

    def _initialize(self):
        self._controller = timestate.TimeStateController(self.parameters(timestate.ControllerParams))

    def _step(self, t, h):
        st = self._controller.state
        held, holding, stalled = st.held_start, st.budget.holding, st.delay.stalled
        self._publish(self._controller.step(timestate.Measurement._make(self._read_inputs(self)), h))
        if st.delay.stalled and not stalled:
            self._warning(
                f"t = {t!r} s: the board angle theta_e has not moved over the last step although the "
                "commands turned it: the plant does not follow (are the inputs connected to the plant's "
                "outputs?)"
            )
        if st.held_start and not held:
            self._warning(
                f"the inputs at t = {t!r} s are not a plant state (did the importer pass the plant's "
                "initial outputs on?); holding still for this first step"
            )
        if st.budget.holding and not holding:
            why = (
                f"time_budget = {self.time_budget} s ran out"
                if st.budget.elapsed > self._controller.params.budget
                else f"max_restarts = {self.max_restarts} excursions after the first did not reach |chi| <= eps_stop"
                + (" and the orientation within orientation_tol" if self.orientation_mode else "")
            )
            self._warning(f"t = {t!r} s: {why} (|chi| = {self.chi_norm:.3g}); holding still (output holding)")

    def _model_state(self):
        return self._controller.state.to_dict()

    def _restore_model_state(self, state):
        if self._controller is None:
            self._controller = timestate.TimeStateController(self.parameters(timestate.ControllerParams))
        self._controller.state = timestate.ControllerState.from_dict(state)
