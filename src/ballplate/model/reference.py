"""In-process reference loop: the plant and the time-state controller stepped together in Python.

At each t_k = k h the controller reads the plant outputs at t_k and its command is held over
[t_k, t_k + h]. This is what a Gauss-Seidel co-simulation (controller first, then plant) must
reproduce, and what the benchmarks compare against. Like a co-simulation whose plant discards the
step, the loop ends when the ball leaves the board.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from . import plant
from .plant import BallLeftBoard, InitialPose, PlantOutputs, PlantParams, PlantState
from .sensor import Sensor, SensorOutputs, SensorParams
from .timestate import Command, ControllerParams, Measurement, TimeStateController

# Nominal start of the paper case: board centre, board angle, ball offset from E
NOMINAL_START = asdict(InitialPose())

COLUMNS = ("time", *PlantOutputs._fields, *SensorOutputs._fields, *Command._fields)


def time_to(t: np.ndarray, chi: np.ndarray, eps: float) -> float:
    """First time (s) from which chi stays <= eps to the end; nan if it never does."""
    above = np.nonzero(chi > eps)[0]
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(chi) - 1:
        return math.nan
    return float(t[above[-1] + 1])


@dataclass
class Trajectory:
    """Samples of the closed loop at t_k: plant outputs at t_k and the command held over [t_k, t_k+h]."""

    columns: tuple[str, ...]
    data: np.ndarray  # shape (n, len(columns))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def time_to(self, eps: float) -> float:
        """First time (s) from which |chi| stays <= eps to the end, or nan if it never does."""
        return time_to(self["time"], self["chi_norm"], eps)


@dataclass
class ReferenceResult:
    trajectory: Trajectory
    converged: bool
    t_converged: float  # s, time of the first sample with the controller stopped; nan if never
    final_state: PlantState = field(repr=False)
    stopped: str | None = None  # why the loop ended before t_stop (the ball left the board), else None


def run(
    plant_params: PlantParams | None = None,
    controller_params: ControllerParams | None = None,
    start: dict | None = None,
    h: float = 1e-3,
    t_stop: float = 30.0,
    stop_when_converged: bool = False,
    sensor_params: SensorParams | None = None,
) -> ReferenceResult:
    """Run the closed loop from `start` (keys of NOMINAL_START, SI) with step h (s) up to t_stop (s);
    the controller reads the ball through the sensor (ideal by default)."""
    plant_params = plant_params or PlantParams()
    controller = TimeStateController(controller_params)
    sensor = Sensor(sensor_params)
    state = plant.initial_state(plant_params, **(start or NOMINAL_START))
    n_steps = int(round(t_stop / h))
    rows = []
    t_conv = math.nan
    stopped = None
    for k in range(n_steps + 1):
        t = k * h
        y = plant.outputs(plant_params, state)
        seen = sensor.read(y.xb, y.yb, (y.ball_qw, y.ball_qx, y.ball_qy, y.ball_qz))
        cmd = controller.step(Measurement.of(y, seen), h)
        rows.append((t, *y, *seen, *cmd))
        if cmd.converged and math.isnan(t_conv):
            t_conv = t
            if stop_when_converged:
                break
        if k < n_steps:
            try:
                state = plant.step(plant_params, state, cmd.q1_dot, cmd.q2_dot, cmd.q3_dot, h)
            except BallLeftBoard as exc:
                state, stopped = exc.state, f"t = {t!r} s: {exc}"
                break
    traj = Trajectory(COLUMNS, np.array(rows, dtype=float))
    return ReferenceResult(traj, not math.isnan(t_conv), t_conv, state, stopped)
