"""In-process reference loop: the plant and the time-state controller stepped together in Python.

At each t_k = k h the controller reads the plant outputs at t_k and its command is held over
[t_k, t_k + h]. This is what a Gauss-Seidel co-simulation (controller first, then plant) must
reproduce, and what the benchmarks compare against.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import plant
from .plant import PlantParams, PlantState
from .timestate import Command, ControllerParams, TimeStateController

# Nominal start of the paper case: board centre, board angle, ball offset from E
NOMINAL_START = dict(xe0=0.10, ye0=0.28, theta_e0=0.0, xb0=0.03, yb0=-0.02)

COLUMNS = (
    "time", "q1", "q2", "q3", "xe", "ye", "theta_e", "xb", "yb", "x_ball", "y_ball", "on_board",
    "singularity_margin", "q1_dot", "q2_dot", "q3_dot", "mu1", "mu2", "mu3", "phase", "switches",
    "chi_norm", "converged",
)


@dataclass
class Trajectory:
    """Samples of the closed loop at t_k: plant outputs at t_k and the command held over [t_k, t_k+h]."""

    columns: tuple[str, ...]
    data: np.ndarray  # shape (n, len(columns))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def time_to(self, eps: float) -> float:
        """First time (s) from which |chi| stays <= eps to the end, or nan if it never does."""
        from .results import time_to

        return time_to(self["time"], self["chi_norm"], eps)


@dataclass
class ReferenceResult:
    trajectory: Trajectory
    converged: bool
    t_converged: float  # s, time of the first sample with the controller stopped; nan if never
    final_state: PlantState = field(repr=False)


def run(
    plant_params: PlantParams | None = None,
    controller_params: ControllerParams | None = None,
    start: dict | None = None,
    h: float = 1e-3,
    t_stop: float = 30.0,
    stop_when_converged: bool = False,
) -> ReferenceResult:
    """Run the closed loop from `start` (keys of NOMINAL_START, SI) with step h (s) up to t_stop (s)."""
    plant_params = plant_params or PlantParams()
    controller = TimeStateController(controller_params)
    state = plant.initial_state(plant_params, **(start or NOMINAL_START))
    n_steps = int(round(t_stop / h))
    rows = []
    t_conv = math.nan
    for k in range(n_steps + 1):
        t = k * h
        y = plant.outputs(plant_params, state)
        cmd: Command = controller.step(y.xb, y.yb, y.xe, y.ye, y.theta_e, y.q1, y.q2, h)
        rows.append((t, *y, *cmd))
        if cmd.converged and math.isnan(t_conv):
            t_conv = t
            if stop_when_converged:
                break
        if k < n_steps:
            state = plant.step(plant_params, state, cmd.q1_dot, cmd.q2_dot, cmd.q3_dot, h)
    traj = Trajectory(COLUMNS, np.array(rows, dtype=float))
    return ReferenceResult(traj, not math.isnan(t_conv), t_conv, state)
