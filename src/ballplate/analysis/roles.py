"""The roles of the built-in FMUs in a scenario: which instance is the plant and which the controller,
and what the scenario gives them (the goal, the goal orientation, the geometry, the flag that ends a
run), each from the instance's start values, else the library's defaults."""

from __future__ import annotations

import math
from pathlib import Path

from ..cosim.scenario import Scenario
from ..cosim.system import Component
from ..model import declared, orientation
from ..model.pantograph import Geometry
from ..model.plant import PlantParams
from ..model.timestate import ControllerParams

PLANT, CONTROLLER = "BallPlatePlant", "TimeStateController"  # model identifiers of the built-in FMUs


def component(sc: Scenario, model: str) -> Component | None:
    """The instance of the built-in FMU `model` (by name, or by the file name Model.fmu), if any."""
    return next((c for c in sc.components if c.fmu == model or Path(str(c.fmu)).stem == model), None)


def goal(sc: Scenario) -> tuple[float, float]:
    """The controller's goal (x_g, y_g) in m: its start values, else the library default."""
    ctrl = component(sc, CONTROLLER)
    start = ctrl.start if ctrl else {}
    defaults = ControllerParams()
    return float(start.get("x_g", defaults.x_g)), float(start.get("y_g", defaults.y_g))


def attitude_goal(sc: Scenario) -> tuple[tuple[float, float, float, float], int] | None:
    """The controller's goal orientation (normalised; body to world, scalar first) and its
    orientation_mode (0 position, 1 tilt, 2 attitude): its start values, else the library
    defaults; None without a controller or for a goal that is no rotation."""
    ctrl = component(sc, CONTROLLER)
    if ctrl is None:
        return None
    defaults = {v.name: v.start for v in declared.variables(ControllerParams)}
    q = tuple(float(ctrl.start.get(f"q_goal_{c}", defaults[f"q_goal_{c}"])) for c in "wxyz")
    if not (all(math.isfinite(c) for c in q) and math.hypot(*q) > 1e-6):
        return None
    return tuple(orientation.normalised(q)), int(ctrl.start.get("orientation_mode", defaults["orientation_mode"]))


def plant_drawing(sc: Scenario) -> tuple[Geometry, float]:
    """The plant's geometry and board half-width (m): its start values, else the library defaults."""
    p = component(sc, PLANT)
    start = p.start if p else {}
    defaults = PlantParams()
    geometry = Geometry(float(start.get("l", defaults.geometry.l)), float(start.get("d", defaults.geometry.d)))
    return geometry, float(start.get("board_half_width", defaults.board_half_width))


def ball_radius(sc: Scenario) -> float:
    """The plant's ball radius (m): its start value, else the library default."""
    p = component(sc, PLANT)
    return float((p.start if p else {}).get("ball_radius", PlantParams().ball_radius))


def stop_when_converged(sc: Scenario) -> str | None:
    """The output that ends a run once the controller has stopped at the goal, if there is a controller."""
    ctrl = component(sc, CONTROLLER)
    return f"{ctrl.name}.converged" if ctrl else None
