"""Writing and summarising results: trajectories to CSV, figures of merit of a run."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np


def write_trajectory_csv(trajectory, path: Path) -> None:
    """Write a reference.Trajectory to CSV at path (cross-check rules; parent folders created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        f.write(",".join(f'"{c}"' for c in trajectory.columns) + "\n")
        np.savetxt(f, trajectory.data, fmt="%.17g", delimiter=",")


@dataclass
class Summary:
    """Figures of merit of a closed-loop run (SI units)."""

    converged: bool
    t_1e3: float  # s, from when |chi| stays <= 1e-3; nan if never
    t_1e6: float
    switches: int
    peak_board_speed: float  # m/s
    peak_joint_speeds: tuple[float, float, float]  # rad/s
    final_chi: float

    def lines(self) -> list[str]:
        return [
            f"converged: {'yes' if self.converged else 'NO'}   final |chi| = {self.final_chi:.3g}",
            f"time to |chi| <= 1e-3: {self.t_1e3:.3f} s   to 1e-6: {self.t_1e6:.3f} s   phase switches: {self.switches}",
            f"peak board speed: {self.peak_board_speed:.3f} m/s   peak joint speeds: "
            + ", ".join(f"{v:.3f}" for v in self.peak_joint_speeds) + " rad/s",
        ]


def _find(columns: list[str], var: str) -> int | None:
    for i, c in enumerate(columns):
        if c == var or c.endswith("." + var):
            return i
    return None


def time_to(t: np.ndarray, chi: np.ndarray, eps: float) -> float:
    """First time from which chi stays <= eps to the end; nan if it never does."""
    above = np.nonzero(chi > eps)[0]
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(chi) - 1:
        return math.nan
    return float(t[above[-1] + 1])


def summarise(columns: list[str], data: np.ndarray, goal=(0.0, 0.35)) -> Summary:
    """Summary of a run from its logged columns (`instance.variable` or plain names)."""
    get = {v: data[:, _find(columns, v)] for v in ("xb", "yb", "xe", "ye", "theta_e")}
    t = data[:, 0]
    chi = np.sqrt(get["xb"] ** 2 + get["yb"] ** 2 + (get["xe"] - goal[0]) ** 2 + (get["ye"] - goal[1]) ** 2
                  + get["theta_e"] ** 2)
    dt = np.diff(t)
    speed = np.hypot(np.diff(get["xe"]), np.diff(get["ye"])) / dt if len(dt) else np.zeros(1)
    joints = []
    for k in (1, 2, 3):
        i = _find(columns, f"q{k}_dot")
        joints.append(float(np.abs(data[:, i]).max()) if i is not None else math.nan)
    i_conv, i_sw = _find(columns, "converged"), _find(columns, "switches")
    converged = bool(data[-1, i_conv]) if i_conv is not None else bool(chi[-1] <= 1e-6)
    return Summary(
        converged, time_to(t, chi, 1e-3), time_to(t, chi, 1e-6),
        int(data[-1, i_sw]) if i_sw is not None else -1,
        float(speed.max()), tuple(joints), float(chi[-1]),
    )
