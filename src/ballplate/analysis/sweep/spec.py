"""Sweep files: reading and checking them, the runs they make, and the columns of a sweep's rows.

A sweep file (TOML) names a base scenario and the axes:

    [sweep]
    name = "robustness"          # results/NAME.parquet and results/NAME.csv by default
    scenario = "paper"           # the built-in paper case, or a scenario file (relative to this file)
    samples = 400                # seeded random draws of the `uniform`, `integers` and `normal` axes (per grid point)
    seed = 20261213
    stop_time = 30.0             # s, at most: a run ends when the controller reports converged
    settle = 0.0                 # s the run goes on after that (a lagging plant coasts on)
    step = 0.001                 # s, the default step (an axis "experiment.step" overrides it)

    [axes]
    "plant.xb0" = { uniform = [-0.03, 0.03] }        # m
    "controller.q_goal_w" = { normal = [0.0, 1.0] }  # mean, standard deviation (four of them, normalised by
                                                     # the controller: a goal orientation uniform on SO(3))
    "plant.sensor_seed" = { integers = [1, 1000] }   # whole numbers, both ends included (Integer variables)
    "controller.q_psi" = { grid = [1.0, 10.0] }      # every value, crossed with the other grids
    "experiment.step" = { grid = [0.001, 0.002] }
    "plant.sensor_noise" = { grid = [0.0, 1e-4], with = { "controller.eps_stop" = [1e-6, 5e-4] } }
                                                     # `with`: set alongside, value by value (not crossed)

A row of a sweep's results is a run's settings (its axes' values and its number, "run") and the
metrics of METRICS.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import builtin_sweeps

if TYPE_CHECKING:
    from ..results import Summary

METRICS = (
    "converged",
    "t_1e3",
    "t_1e6",
    "switches",
    "peak_board_speed",
    "peak_q1_dot",
    "peak_q2_dot",
    "peak_q3_dot",
    "min_margin",
    "left_board",
    "final_chi",
    "band",
    "t_band",
    "restarts",
    "holding",
    "t_converged",
    "orientation_error",
    "tilt_error",
    "orientation_mode",
    "sim_time",
    "wall_time",
    "error",
)
RUN_METRICS = ("sim_time", "wall_time", "error")  # of the run itself; the others are its Summary's
_JOINTS = ("peak_q1_dot", "peak_q2_dot", "peak_q3_dot")  # Summary.peak_joint_speeds, one metric each


def summary_metrics(s: Summary) -> dict:
    """The metrics of METRICS that a run's Summary gives, by name, in METRICS' order."""
    joints = dict(zip(_JOINTS, s.peak_joint_speeds))
    return {m: joints[m] if m in joints else getattr(s, m) for m in METRICS if m not in RUN_METRICS}


_SWEEP_KEYS = {"name", "scenario", "samples", "seed", "stop_time", "settle", "step"}


class SweepError(ValueError):
    """A sweep file that cannot be run (names the file and the key)."""


@dataclass
class Sweep:
    """A sweep file, read: its base scenario, the length and step of its runs (s) and its axes."""

    name: str
    scenario: str | None  # None: the built-in paper case
    stop_time: float
    step: float
    samples: int
    seed: int
    grids: dict[str, list] = field(default_factory=dict)
    uniforms: dict[str, tuple[float, float]] = field(default_factory=dict)
    normals: dict[str, tuple[float, float]] = field(default_factory=dict)
    integers: dict[str, tuple[int, int]] = field(default_factory=dict)  # seeded whole numbers, low to high inclusive
    source: str = "<sweep>"
    settle: float = 0.0
    linked: dict[str, dict[str, list]] = field(default_factory=dict)  # grid axis -> axes set alongside it

    def runs(self) -> list[dict]:
        """Every run's settings, {"run": id, axis: value, ...}, in a fixed order."""
        rng = np.random.default_rng(self.seed)
        names = list(self.grids)
        out = []
        for point in itertools.product(*(range(len(self.grids[n])) for n in names)) if names else [()]:
            draws = max(1, self.samples) if self.uniforms or self.normals or self.integers else 1
            for _ in range(draws):
                run = {n: self.grids[n][j] for n, j in zip(names, point)}
                for n, j in zip(names, point):
                    run.update({other: values[j] for other, values in self.linked.get(n, {}).items()})
                for axis, (lo, hi) in self.uniforms.items():
                    run[axis] = float(rng.uniform(lo, hi))
                for axis, (lo, hi) in self.integers.items():
                    run[axis] = int(rng.integers(lo, hi, endpoint=True))
                for axis, (mean, std) in self.normals.items():
                    run[axis] = float(rng.normal(mean, std))
                run["run"] = len(out)
                out.append(run)
        return out


def load(path: Path | str) -> Sweep:
    """Read a sweep file, or a built-in sweep by name (e.g. "robustness"). Raises SweepError."""
    path = Path(path)
    if not path.suffix and (builtin_sweeps.FOLDER / f"{path.name}.toml").exists():
        path = builtin_sweeps.FOLDER / f"{path.name}.toml"
    data = _tables(path)
    sweep = _sweep_table(path, data.get("sweep", {}))
    for axis, spec in data.get("axes", {}).items():
        _add_axis(sweep, path, axis, spec)
    return sweep


def _tables(path: Path) -> dict:
    """The sweep file's tables, [sweep] and [axes] (SweepError when it cannot be read or has another)."""
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SweepError(f"{path}: {exc}") from None
    unknown = set(data) - {"sweep", "axes"}
    if unknown:
        raise SweepError(f"{path}: unknown table(s) {sorted(unknown)}; allowed: [sweep], [axes]")
    return data


def _sweep_table(path: Path, sw: dict) -> Sweep:
    """The Sweep that the [sweep] table describes, with no axes yet (SweepError on an unknown key)."""
    bad = set(sw) - _SWEEP_KEYS
    if bad:
        raise SweepError(f"{path}: unknown key(s) {sorted(bad)} in [sweep]; allowed: {sorted(_SWEEP_KEYS)}")
    scen = sw.get("scenario", "paper")
    return Sweep(
        name=str(sw.get("name", path.stem)),
        scenario=None if scen == "paper" else str((path.parent / scen).resolve()),
        stop_time=float(sw.get("stop_time", 30.0)),
        step=float(sw.get("step", 1e-3)),
        samples=int(sw.get("samples", 1)),
        seed=int(sw.get("seed", 0)),
        source=str(path),
        settle=float(sw.get("settle", 0.0)),
    )


def _add_axis(sweep: Sweep, path: Path, axis: str, spec: object) -> None:
    """Add the axis of [axes] to the sweep (SweepError saying what it must be)."""
    if "." not in axis:
        raise SweepError(f"{path}: axis {axis!r}: expected 'instance.variable' or 'experiment.step'")
    if not isinstance(spec, dict) or not (
        {"grid"} <= set(spec) <= {"grid", "with"} or set(spec) in ({"uniform"}, {"normal"}, {"integers"})
    ):
        raise SweepError(
            f"{path}: axis {axis!r}: expected {{ grid = [...] }}, {{ grid = [...], with = {{ ... }} }}, "
            f"{{ uniform = [low, high] }}, {{ integers = [low, high] }} or "
            f"{{ normal = [mean, standard deviation] }}"
        )
    if "grid" in spec:
        _add_grid(sweep, path, axis, spec["grid"], spec.get("with", {}))
    elif "uniform" in spec:
        sweep.uniforms[axis] = tuple(float(v) for v in _pair(path, axis, "uniform", spec["uniform"]))
    elif "integers" in spec:
        sweep.integers[axis] = tuple(_pair(path, axis, "integers", spec["integers"]))
    else:
        sweep.normals[axis] = tuple(float(v) for v in _pair(path, axis, "normal", spec["normal"]))


def _add_grid(sweep: Sweep, path: Path, axis: str, values: object, linked: dict) -> None:
    """Add a grid axis and the axes set alongside it, value by value (SweepError when a list does not fit)."""
    if not isinstance(values, list) or not values:
        raise SweepError(f"{path}: axis {axis!r}: grid must be a non-empty list")
    sweep.grids[axis] = values
    for other, other_values in linked.items():
        if "." not in other or not isinstance(other_values, list) or len(other_values) != len(values):
            raise SweepError(
                f"{path}: axis {axis!r}: with {other!r} needs a list of {len(values)} values for an 'instance.variable'"
            )
    if linked:
        sweep.linked[axis] = dict(linked)


# the random axes' [a, b]: one rule, two numbers (whole for integers, else finite) that keep the relation
_PAIRS = {
    "uniform": ("[low, high], finite, low <= high", False, lambda a, b: a <= b),
    "integers": ("[low, high], whole numbers, low <= high", True, lambda a, b: a <= b),
    "normal": ("[mean, standard deviation], finite, the deviation >= 0", False, lambda a, b: b >= 0),
}


def _pair(path: Path, axis: str, kind: str, values: object) -> list:
    """The [a, b] of a random axis of this kind, or SweepError saying what it must be."""
    what, whole, keeps = _PAIRS[kind]

    def number(v: object) -> bool:
        if whole:
            return type(v) is int
        return type(v) in (int, float) and math.isfinite(v)

    if not (isinstance(values, list) and len(values) == 2 and all(map(number, values)) and keeps(*values)):
        raise SweepError(f"{path}: axis {axis!r}: {kind} must be {what}")
    return values
