"""Controller inputs of the paper case, from the library."""

from ballplate.model import plant
from ballplate.model.plant import InitialPose, PlantParams
from ballplate.model.timestate import Measurement


def nominal_inputs() -> dict:
    """The plant outputs at the nominal start, as controller inputs by name."""
    params = PlantParams()
    start = InitialPose()
    y = plant.outputs(params, plant.initial_state(params, start.xe0, start.ye0, start.theta_e0, start.xb0, start.yb0))
    return Measurement.of(y)._asdict()
