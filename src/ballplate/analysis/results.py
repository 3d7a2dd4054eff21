"""Writing and summarising results: trajectories to CSV, figures of merit of a run.

|chi| is computed from the plant outputs of each row and the goal: the controller's own output
chi_norm describes the sample it last stepped on, which in a co-simulation's row at t is t - h.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..cosim.csvout import format_rows, header_line
from ..model import orientation
from ..model.reference import time_to

__all__ = ["Decimated", "RunStats", "Summary", "summarise", "time_to", "write_trajectory_csv"]


def write_trajectory_csv(trajectory, path: Path) -> None:
    """Write a reference.Trajectory to CSV at path (cross-check rules; parent folders created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        f.write(header_line(list(trajectory.columns)))
        f.write(format_rows(trajectory.data.ravel().tolist(), trajectory.data.shape[1]))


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
    min_margin: float = math.nan  # smallest pantograph singularity measure, 1
    left_board: bool = False  # the ball was off the board at some sample
    band: float = math.nan  # the narrowest band of BANDS that |chi| stays within to the end; nan if none
    t_band: float = math.nan  # s, from when |chi| stays within `band`
    restarts: int = -1  # excursions after the first (-1: no controller column)
    holding: bool = False  # the controller holds still: out of restarts (max_restarts) or of time (time_budget)
    t_converged: float = math.nan  # s, from when the controller's `converged` stays true; nan if it does not
    orientation_error: float = math.nan  # deg, the ball's final orientation from the goal's (nan: not logged)
    tilt_error: float = math.nan  # deg, its body z axis from the goal's
    orientation_mode: int = -1  # the controller's (0 position, 1 tilt, 2 attitude; -1 not known)

    def differences(self, other: Summary) -> list[str]:
        """The fields in which two summaries differ, as "name: mine != theirs". NaN equals NaN here (a
        time that was never reached, a margin not logged), unlike in ==, which since Python 3.13
        compares dataclass fields one by one."""
        return [
            f"{name}: {mine!r} != {theirs!r}"
            for name, mine, theirs in ((f.name, getattr(self, f.name), getattr(other, f.name)) for f in fields(self))
            if not _same(mine, theirs)
        ]

    def lines(self) -> list[str]:
        settled = (
            "did not settle (|chi| never stayed within 1 to the end)"
            if math.isnan(self.band)
            else f"settled within |chi| <= {self.band:.0e} from {self.t_band:.3f} s"
        )
        return [
            f"converged: {'yes' if self.converged else 'NO'}   final |chi| = {self.final_chi:.3g}",
            f"time to |chi| <= 1e-3: {_when(self.t_1e3)}   to 1e-6: {_when(self.t_1e6)}   "
            f"phase switches: {self.switches}",
            f"peak board speed: {self.peak_board_speed:.3f} m/s   peak joint speeds: "
            + ", ".join(f"{v:.3f}" for v in self.peak_joint_speeds)
            + " rad/s",
            f"smallest singularity margin: {self.min_margin:.3f}   "
            f"ball left the board: {'YES' if self.left_board else 'no'}",
            f"{settled}   restarts: {self.restarts}"
            + ("   HOLDING (max_restarts or time_budget ran out)" if self.holding else ""),
        ] + (
            []
            if math.isnan(self.orientation_error)
            else [
                f"ball orientation: {self.orientation_error:.3g} deg from the goal, tilt {self.tilt_error:.3g} deg"
                + (
                    "   (not controlled: orientation_mode 0)"
                    if self.orientation_mode == 0
                    else f"   converged from: {_when(self.t_converged)}"
                )
            ]
        )


def _when(t: float) -> str:
    return "never (not to the end)" if math.isnan(t) else f"{t:.3f} s"


def _same(a, b) -> bool:
    """a == b, with NaN equal to NaN, element by element through tuples."""
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


# FMI 3.0 names the plant's orientation outputs as the elements of its array ball_q
_FMI3_NAMES = {f"ball_q{c}": f"ball_q[{i}]" for i, c in enumerate("wxyz", 1)}


def _find(columns: list[str], var: str) -> int | None:
    """The index of the column `var` or `instance.var` (or var's FMI 3.0 name), None if there is none."""
    for name in (var, _FMI3_NAMES.get(var)):
        for i, c in enumerate(columns):
            if name is not None and (c == name or c.endswith("." + name)):
                return i
    return None


# |chi| thresholds tracked for every run: 1-2-5 steps from 1e-7 to 1 (t_1e3, t_1e6 and the band reached)
BANDS = tuple(float(f"{m}e{e}") for e in range(-7, 0) for m in (1, 2, 5)) + (1.0,)


class RunStats:
    """Summary of a run accumulated over chunks of rows, in constant memory.

    Columns are `instance.variable` or plain names; |chi| (eq. 10) is recomputed from the plant
    outputs and the goal (m).
    """

    EPS = BANDS

    def __init__(self, columns: list[str], goal: tuple[float, float], attitude: tuple | None = None):
        """attitude: (q_goal, orientation_mode) of the controller, for the orientation's figures (from
        the plant's true ball_q columns; from the controller's error outputs without them)."""
        self.i = {
            v: _find(columns, v)
            for v in (
                "xb",
                "yb",
                "xe",
                "ye",
                "theta_e",
                "q1_dot",
                "q2_dot",
                "q3_dot",
                "converged",
                "switches",
                "singularity_margin",
                "on_board",
                "restarts",
                "holding",
                "ball_qw",
                "ball_qx",
                "ball_qy",
                "ball_qz",
                "orientation_error",
                "tilt_error",
            )
        }
        self.attitude = None if attitude is None else (tuple(map(float, attitude[0])), int(attitude[1]))
        self.converged_after = None  # time of the row after the last one not converged
        self.converged_pending = False  # the last row seen was not converged
        missing = [v for v in ("xb", "yb", "xe", "ye", "theta_e") if self.i[v] is None]
        if missing:
            raise ValueError(f"no column for {', '.join(missing)} (need the plant outputs)")
        self.columns = list(columns)
        self.goal = goal
        self.t0 = math.nan
        self.after_above = {eps: None for eps in self.EPS}  # time of the row after the last one above eps
        self.pending = {eps: False for eps in self.EPS}  # the last row seen was above eps
        self.peak_speed = 0.0
        self.peak_joints = [0.0, 0.0, 0.0]
        self.min_margin = math.inf
        self.left_board = False
        self.last = None  # the last row seen
        self.final_chi = math.nan

    def update(self, rows: np.ndarray) -> RunStats:
        if len(rows) == 0:
            return self
        i = self.i
        t = rows[:, 0]
        if self.last is None:
            self.t0 = float(t[0])
        xe, ye = rows[:, i["xe"]], rows[:, i["ye"]]
        chi = np.sqrt(
            rows[:, i["xb"]] ** 2
            + rows[:, i["yb"]] ** 2
            + (xe - self.goal[0]) ** 2
            + (ye - self.goal[1]) ** 2
            + rows[:, i["theta_e"]] ** 2
        )
        for eps in self.EPS:
            if self.pending[eps]:
                self.after_above[eps], self.pending[eps] = float(t[0]), False
            above = np.nonzero(chi > eps)[0]
            if len(above):
                if above[-1] + 1 < len(t):
                    self.after_above[eps] = float(t[above[-1] + 1])
                else:
                    self.pending[eps] = True
        if self.last is not None:
            t, xe, ye = np.r_[self.last[0], t], np.r_[self.last[i["xe"]], xe], np.r_[self.last[i["ye"]], ye]
        if len(t) > 1:
            self.peak_speed = max(self.peak_speed, float((np.hypot(np.diff(xe), np.diff(ye)) / np.diff(t)).max()))
        for k, name in enumerate(("q1_dot", "q2_dot", "q3_dot")):
            if i[name] is not None:
                self.peak_joints[k] = max(self.peak_joints[k], float(np.abs(rows[:, i[name]]).max()))
        if i["singularity_margin"] is not None:
            self.min_margin = min(self.min_margin, float(rows[:, i["singularity_margin"]].min()))
        if i["on_board"] is not None:
            self.left_board = self.left_board or bool((rows[:, i["on_board"]] == 0).any())
        if i["converged"] is not None:
            if self.converged_pending:
                self.converged_after, self.converged_pending = float(rows[0, 0]), False
            off = np.nonzero(rows[:, i["converged"]] == 0)[0]
            if len(off):
                if off[-1] + 1 < len(rows):
                    self.converged_after = float(rows[off[-1] + 1, 0])
                else:
                    self.converged_pending = True
        self.last = rows[-1].copy()
        self.final_chi = float(chi[-1])
        return self

    def _orientation(self) -> tuple[float, float]:
        """The final orientation and tilt error (deg): from the plant's ball_q and the goal, else the
        controller's outputs, else nan."""
        i, last = self.i, self.last
        names = ("ball_qw", "ball_qx", "ball_qy", "ball_qz")
        if self.attitude is not None and all(i[n] is not None for n in names):
            q, goal = orientation.normalised(tuple(float(last[i[n]]) for n in names)), self.attitude[0]
            return (math.degrees(orientation.angle_between(q, goal)), math.degrees(orientation.tilt_between(q, goal)))
        return tuple(float(last[i[n]]) if i[n] is not None else math.nan for n in ("orientation_error", "tilt_error"))

    def to_dict(self) -> dict:
        """The accumulated state, JSON-serialisable (NaN and infinities as JSON extensions), to go on
        with the same run later (a resumed run's summary is the whole run's)."""
        return dict(
            columns=self.columns,
            goal=list(self.goal),
            t0=self.t0,
            after_above=[self.after_above[e] for e in self.EPS],
            pending=[self.pending[e] for e in self.EPS],
            peak_speed=self.peak_speed,
            peak_joints=list(self.peak_joints),
            min_margin=self.min_margin,
            left_board=self.left_board,
            last=None if self.last is None else self.last.tolist(),
            final_chi=self.final_chi,
            attitude=None if self.attitude is None else [list(self.attitude[0]), self.attitude[1]],
            converged_after=self.converged_after,
            converged_pending=self.converged_pending,
        )

    @classmethod
    def from_dict(cls, d: dict) -> RunStats:
        """The state saved by to_dict (ValueError if it is not one)."""
        try:
            stats = cls(list(d["columns"]), tuple(d["goal"]), d.get("attitude"))
            stats.converged_after, stats.converged_pending = d.get("converged_after"), bool(d.get("converged_pending"))
            stats.t0, stats.peak_speed, stats.min_margin = (
                float(d["t0"]),
                float(d["peak_speed"]),
                float(d["min_margin"]),
            )
            stats.after_above = dict(zip(cls.EPS, d["after_above"], strict=True))
            stats.pending = dict(zip(cls.EPS, map(bool, d["pending"]), strict=True))
            stats.peak_joints = [float(v) for v in d["peak_joints"]]
            stats.left_board, stats.final_chi = bool(d["left_board"]), float(d["final_chi"])
            stats.last = None if d["last"] is None else np.asarray(d["last"], dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"not the summary state of a run ({exc})") from None
        return stats

    def summary(self) -> Summary:
        if self.last is None:
            raise ValueError("no rows")
        i = self.i

        def time_to_eps(eps):
            if self.pending[eps]:
                return math.nan
            return self.t0 if self.after_above[eps] is None else self.after_above[eps]

        converged = bool(self.last[i["converged"]]) if i["converged"] is not None else self.final_chi <= 1e-6
        band = next((eps for eps in self.EPS if not math.isnan(time_to_eps(eps))), math.nan)
        return Summary(
            converged,
            time_to_eps(1e-3),
            time_to_eps(1e-6),
            int(self.last[i["switches"]]) if i["switches"] is not None else -1,
            self.peak_speed,
            tuple(
                v if i[n] is not None else math.nan for v, n in zip(self.peak_joints, ("q1_dot", "q2_dot", "q3_dot"))
            ),
            self.final_chi,
            self.min_margin if i["singularity_margin"] is not None else math.nan,
            self.left_board,
            band,
            math.nan if math.isnan(band) else time_to_eps(band),
            int(self.last[i["restarts"]]) if i["restarts"] is not None else -1,
            bool(self.last[i["holding"]]) if i["holding"] is not None else False,
            math.nan
            if self.converged_pending or i["converged"] is None
            else (self.t0 if self.converged_after is None else self.converged_after),
            *self._orientation(),
            -1 if self.attitude is None else self.attitude[1],
        )


def summarise(
    columns: list[str], data: np.ndarray, goal: tuple[float, float], attitude: tuple | None = None
) -> Summary:
    """Summary of a run from its logged columns (`instance.variable` or plain names); attitude: see RunStats."""
    return RunStats(columns, goal, attitude).update(data).summary()


class Decimated:
    """Every k-th row of a run (and its last), k chosen so that at most max_rows are kept."""

    def __init__(self, n_rows: int, max_rows: int):
        self.k = max(1, -(-n_rows // max_rows))
        self.parts, self.seen, self.last = [], 0, None

    def add(self, rows: np.ndarray) -> None:
        first = (-self.seen) % self.k
        self.parts.append(rows[first :: self.k])
        self.seen += len(rows)
        self.last = rows[-1:]

    def data(self) -> np.ndarray:
        data = np.concatenate(self.parts)
        if self.last is not None and (self.seen - 1) % self.k:
            data = np.concatenate([data, self.last])
        return data
