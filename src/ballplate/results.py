"""Writing results: trajectories to CSV (FMI cross-check rules: quoted names, `time` first, commas)."""
from __future__ import annotations

from pathlib import Path

from .reference import Trajectory


def write_trajectory_csv(trajectory: Trajectory, path: Path) -> None:
    """Write a Trajectory to CSV at path (parent folders created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        f.write(",".join(f'"{c}"' for c in trajectory.columns) + "\n")
        for row in trajectory.data:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
