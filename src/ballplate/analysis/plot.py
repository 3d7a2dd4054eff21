"""The figure of a run: ball and board against time, joint speeds, |chi|, and the plane view.

Takes the rows of a run in memory or reads a CSV written by the master (columns
`instance.variable`) or by `ballplate reference` (plain variable names). Written to PNG without a
display (matplotlib's Agg canvas, no pyplot).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ..model.pantograph import Geometry

# the FMI 3.0 plant logs the quaternion as one array: ball_qw is its first value, ball_q[1]
_FMI3_NAMES = {f"ball_q{c}": f"ball_q[{i}]" for i, c in enumerate("wxyz", start=1)}


def column(data: np.ndarray, names: list[str], var: str) -> np.ndarray | None:
    """The column of variable `var` (named `var` or `instance.var`, or as the FMI 3.0 plant names
    it), or None."""
    for candidate in (var, _FMI3_NAMES.get(var)):
        for i, n in enumerate(names):
            if candidate and (n == candidate or n.endswith("." + candidate)):
                return data[:, i]
    return None


def read_run_csv(csv: Path | str) -> tuple[list[str], np.ndarray]:
    """Column names and a float array (rows x columns) of a CSV written by `simulate` or `reference`.
    Raises ValueError naming the file for anything else (not text, no rows, rows cut short)."""
    try:
        with open(csv, encoding="utf-8") as f:
            names = [n.strip().strip('"') for n in f.readline().strip().split(",")]
            with warnings.catch_warnings():  # no rows: said below, not warned about
                warnings.simplefilter("ignore", UserWarning)
                data = np.loadtxt(f, delimiter=",", ndmin=2)
    except UnicodeDecodeError:
        raise ValueError(f"{csv}: not a CSV of a run (not text)") from None
    except ValueError as exc:
        raise ValueError(f"{csv}: not a CSV of a run ({exc})") from None
    if data.size == 0:
        raise ValueError(f"{csv}: not a CSV of a run (no rows)")
    if data.shape[1] != len(names):
        raise ValueError(f"{csv}: {len(names)} column names but {data.shape[1]} values per row")
    return names, data


def plot_csv(
    csv: Path | str,
    png: Path | str,
    geometry: Geometry,
    goal: tuple[float, float],
    board_half_width: float,
    title: str | None = None,
) -> Path:
    """Draw the run in `csv` to `png`; returns the PNG path. Raises ValueError if columns are missing."""
    names, data = read_run_csv(csv)
    return plot_run(
        names, data, png, geometry, goal, board_half_width, title or f"ball between floor and board: {Path(csv).name}"
    )


def draw_csv(
    csv: str | Path,
    png: str | Path,
    l: float | None = None,
    d: float | None = None,
    x_g: float | None = None,
    y_g: float | None = None,
    board_half_width: float | None = None,
) -> Path:
    """Draw the run in a CSV to png (`ballplate plot`); lengths and goal (m) not given are the library
    defaults."""
    from ..model.plant import PlantParams
    from ..model.timestate import ControllerParams

    p, c = PlantParams(), ControllerParams()
    geometry = Geometry(p.geometry.l if l is None else l, p.geometry.d if d is None else d)
    target = (c.x_g if x_g is None else x_g, c.y_g if y_g is None else y_g)
    return plot_csv(csv, png, geometry, target, p.board_half_width if board_half_width is None else board_half_width)


def plot_run(
    names: list[str],
    data: np.ndarray,
    png: Path | str,
    geometry: Geometry,
    goal: tuple[float, float],
    board_half_width: float,
    title: str = "ball between floor and board",
) -> Path:
    """Draw a run given as column names and rows (SI units) to `png`. Raises ValueError if columns are missing."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    col = _columns(data, names)
    t = data[:, names.index("time")]
    fig = Figure(figsize=(13, 9))
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(
        4, 2, width_ratios=[1.3, 1], left=0.07, right=0.97, bottom=0.06, top=0.93, wspace=0.22, hspace=0.12
    )
    _time_panels([fig.add_subplot(gs[i, 0]) for i in range(4)], t, col, goal)
    _plane_view(fig.add_subplot(gs[:, 1]), col, geometry, goal, board_half_width)
    fig.suptitle(title)
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    return png


# the variables drawn (None where a run has no column for one), and those a figure cannot do without
_DRAWN = ("xb", "yb", "xe", "ye", "theta_e", "q1", "q2", "q1_dot", "q2_dot", "q3_dot", "x_ball", "y_ball", "phase")
_NEEDED = ("xb", "yb", "xe", "ye", "theta_e", "q1", "q2")


def _columns(data: np.ndarray, names: list[str]) -> dict[str, np.ndarray | None]:
    """The column of each variable drawn, None where there is none; ValueError if time or a needed
    plant output has none."""
    col = {v: column(data, names, v) for v in _DRAWN}
    missing = [v for v in _NEEDED if col[v] is None]
    if missing or "time" not in names:
        raise ValueError(f"no column for {', '.join(missing or ['time'])} (need time and the plant outputs)")
    return col


def _time_panels(ax: list, t: np.ndarray, col: dict, goal: tuple[float, float]) -> None:
    """The four panels against time t (s): ball offset from E and board offset from the goal (cm), with
    theta_e (rad) on a twin axis, the joint speeds (rad/s) and |chi| (log scale)."""
    for a in ax[1:]:
        a.sharex(ax[0])
    xg, yg = goal
    chi = np.sqrt(col["xb"] ** 2 + col["yb"] ** 2 + (col["xe"] - xg) ** 2 + (col["ye"] - yg) ** 2 + col["theta_e"] ** 2)
    ax[0].plot(t, col["xb"] * 100, label="$x_b$")
    ax[0].plot(t, col["yb"] * 100, label="$y_b$")
    ax[0].set_ylabel("ball offset\nfrom E [cm]")
    ax[1].plot(t, (col["xe"] - xg) * 100, label="$x_e - x_g$")
    ax[1].plot(t, (col["ye"] - yg) * 100, label="$y_e - y_g$")
    ax[1].set_ylabel("board offset\nfrom goal [cm]")
    twin = ax[1].twinx()
    twin.plot(t, col["theta_e"], color="C2", lw=1, label=r"$\theta_e = \tau$")
    twin.set_ylabel(r"$\theta_e$ [rad]", color="C2")
    lines = ax[1].get_lines() + twin.get_lines()
    ax[1].legend(lines, [l.get_label() for l in lines], loc="upper right", fontsize=8)
    if col["q1_dot"] is not None:
        for k in (1, 2, 3):
            ax[2].plot(t, col[f"q{k}_dot"], lw=1, label=rf"$\dot q_{k}$")
    ax[2].set_ylabel("joint speeds\n[rad/s]")
    ax[3].semilogy(t, np.maximum(chi, 1e-12), color="k", lw=1)
    for eps in (1e-3, 1e-6):
        ax[3].axhline(eps, color="gray", ls=":", lw=0.8)
    ax[3].set_ylabel(r"$\|\chi\|$")
    ax[3].set_xlabel("time [s]")
    for a in ax[:3]:
        a.tick_params(labelbottom=False)
        a.legend(loc="upper right", fontsize=8)
        a.grid(alpha=0.3)
    ax[3].grid(alpha=0.3, which="both")


def _plane_view(plane, col: dict, geometry: Geometry, goal: tuple[float, float], board_half_width: float) -> None:
    """Board centre and ball paths, the pantograph and board at start and end, the goal (m)."""
    xg, yg = goal
    xball = col["x_ball"] if col["x_ball"] is not None else col["xe"] + col["xb"]
    yball = col["y_ball"] if col["y_ball"] is not None else col["ye"] + col["yb"]
    plane.plot(col["xe"], col["ye"], color="C1", lw=1, label="board centre E")
    plane.plot(xball, yball, color="C0", lw=1, label="ball centre")
    l, d = geometry.l, geometry.d
    for k, style, label in ((0, dict(color="0.6", ls="--"), "start"), (-1, dict(color="k", ls="-"), "end")):
        q1, q2, xe, ye, th = col["q1"][k], col["q2"][k], col["xe"][k], col["ye"][k], col["theta_e"][k]
        a1 = (l * math.cos(q1), l * math.sin(q1))
        a2 = (d + l * math.cos(q2), l * math.sin(q2))
        plane.plot([0, a1[0], xe], [0, a1[1], ye], marker="o", ms=3, lw=2, **style, label=f"pantograph at {label}")
        plane.plot([d, a2[0], xe], [0, a2[1], ye], marker="o", ms=3, lw=2, **style)
        w = board_half_width
        corners = np.array([[-w, -w], [w, -w], [w, w], [-w, w], [-w, -w]])
        c, s = math.cos(th), math.sin(th)
        rot = corners @ np.array([[c, s], [-s, c]])
        plane.plot(xe + rot[:, 0], ye + rot[:, 1], lw=0.8, **style)
    plane.plot(xball[0], yball[0], "o", color="C0", ms=5)
    plane.plot(xg, yg, "*", color="r", ms=12, label="goal")
    plane.set_aspect("equal")
    plane.set_xlabel("x [m]")
    plane.set_ylabel("y [m]")
    plane.grid(alpha=0.3)
    plane.legend(loc="lower right", fontsize=8)
    plane.set_title("plane view (board drawn as its square outline)", fontsize=10)
