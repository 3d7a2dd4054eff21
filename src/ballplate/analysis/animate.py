"""Animation of a run: the pantograph, board and ball to scale in the plane view, |chi| below.

Drawn from any CSV our master or `ballplate reference` writes (columns `instance.variable` or
plain names), also a partial one of a failed run. The arms come from the logged motor angles
through the library's forward kinematics, the board is its square turned by theta_e, the ball a
circle of its radius (with an orientation marker when the run has the quaternion outputs
ball_qw..ball_qz, and an inset that draws the ball's body axes in an oblique view, beside the
goal orientation's as dashed lines when there is one). Frames are taken every `speed / fps` s of
simulated time and drawn by updating artists over a cached background (blitting on matplotlib's
Agg canvas). GIF through Pillow, MP4 through imageio-ffmpeg's bundled ffmpeg (the `video` extra).
Lengths in m, angles in rad.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model import orientation
from ..model.pantograph import Geometry, forward
from .plot import column, read_run_csv

BALL_RADIUS = 0.02  # m, drawn size of the ball by default (animate_csv draws the plant's ball_radius)
TRACE_SECONDS = 3.0  # s of simulated time shown as fading traces
TRACE_POINTS = 150  # at most, per trace
SIZE = (768, 672)  # px, a multiple of 16 each (video encoders work on 16 x 16 blocks)
DPI = 96
# the attitude inset's view: from azimuth -60 deg, elevation 25 deg; screen right and up in world axes
_AZ, _EL = math.radians(-60.0), math.radians(25.0)
VIEW = np.array(
    [
        [-math.sin(_AZ), math.cos(_AZ), 0.0],
        [-math.sin(_EL) * math.cos(_AZ), -math.sin(_EL) * math.sin(_AZ), math.cos(_EL)],
    ]
)
AXIS_COLOURS = ("C3", "C2", "C0")  # body x, y, z


MAX_FRAMES = 20_000  # frames in one animation (about 1.3 GB of RGB at 768 x 672 px, if a writer held them)


class AnimationError(ValueError):
    """An animation that cannot be made (missing columns, missing video extra, bad settings)."""


def board_corners(xe: float, ye: float, theta_e: float, half_width: float) -> np.ndarray:
    """Corners (5 x 2, closed) of the square board of half-width w (m) centred on E, turned by theta_e."""
    c, s = math.cos(theta_e), math.sin(theta_e)
    local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=float) * half_width
    return np.column_stack([xe + c * local[:, 0] - s * local[:, 1], ye + s * local[:, 0] + c * local[:, 1]])


def arm_points(geometry: Geometry, q1: float, q2: float) -> tuple[np.ndarray, np.ndarray]:
    """(root, elbow, E) of Arm 1 and of Arm 2 (3 x 2 each) at motor angles q1, q2, by forward kinematics."""
    pose = forward(geometry, q1, q2)
    l, d = geometry.l, geometry.d
    arm1 = np.array([[0.0, 0.0], [l * math.cos(q1), l * math.sin(q1)], [pose.xe, pose.ye]])
    arm2 = np.array([[d, 0.0], [d + l * math.cos(q2), l * math.sin(q2)], [pose.xe, pose.ye]])
    return arm1, arm2


def body_axes(q) -> np.ndarray:
    """The ball's body x, y, z axes in world axes (rows), for the orientation q (w, x, y, z)."""
    return np.array([orientation.rotate(q, e) for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))])


def body_x_in_world(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float]:
    """Horizontal components of the ball's body x axis in world axes, x_world = q x_body q* (scalar first)."""
    return 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy + qw * qz)


@dataclass
class Run:
    """The columns of a run that an animation needs, as arrays over its rows (SI units)."""

    t: np.ndarray
    q1: np.ndarray
    q2: np.ndarray
    theta_e: np.ndarray
    xb: np.ndarray
    yb: np.ndarray
    xe: np.ndarray
    ye: np.ndarray
    phase: np.ndarray | None
    quaternion: np.ndarray | None  # rows x 4 (w, x, y, z), or None

    @classmethod
    def of(cls, names: list[str], data: np.ndarray) -> Run:
        needed = ("q1", "q2", "theta_e", "xb", "yb", "xe", "ye")
        cols = {v: column(data, names, v) for v in (*needed, "phase", "ball_qw", "ball_qx", "ball_qy", "ball_qz")}
        missing = [v for v in needed if cols[v] is None] + ([] if "time" in names else ["time"])
        if missing:
            raise AnimationError(f"no column for {', '.join(missing)} (need time and the plant outputs)")
        if len(data) == 0:
            raise AnimationError("no rows to animate")
        quat = [cols[f"ball_q{k}"] for k in "wxyz"]
        return cls(
            data[:, names.index("time")],
            *(cols[v] for v in needed),
            cols["phase"],
            np.column_stack(quat) if all(q is not None for q in quat) else None,
        )

    def chi(self, goal: tuple[float, float]) -> np.ndarray:
        """|chi| of eq. 10 from the plant outputs and the goal (m)."""
        return np.sqrt(self.xb**2 + self.yb**2 + (self.xe - goal[0]) ** 2 + (self.ye - goal[1]) ** 2 + self.theta_e**2)


def frame_rows(t: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """Row index of each frame: the last row at or before t0 + k speed / fps, k = 0, 1, ..."""
    if not (fps > 0 and math.isfinite(fps) and speed > 0 and math.isfinite(speed)):
        raise AnimationError(f"fps = {fps!r}, speed = {speed!r}: both must be finite and > 0")
    n = int(math.floor((t[-1] - t[0]) / speed * fps + 1e-9)) + 1
    if n > MAX_FRAMES:
        raise AnimationError(
            f"{t[-1] - t[0]:g} s at fps = {fps:g} and speed = {speed:g} makes {n} frames, more than "
            f"{MAX_FRAMES}: raise the speed or lower the frame rate"
        )
    times = t[0] + np.arange(n) * (speed / fps)
    return np.maximum(np.searchsorted(t, times + 1e-12, side="right") - 1, 0)


class Scene:
    """The figure of a run with its moving artists; `render(row)` draws one frame as RGB pixels."""

    def __init__(
        self,
        run: Run,
        geometry: Geometry,
        goal: tuple[float, float],
        board_half_width: float,
        ball_radius: float = BALL_RADIUS,
        title: str = "",
        attitude_goal: tuple | None = None,
    ):
        """attitude_goal: the goal orientation (w, x, y, z) to draw beside the ball's, or None."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.run, self.geometry, self.goal = run, geometry, goal
        self.attitude_goal = None if attitude_goal is None or run.quaternion is None else tuple(attitude_goal)
        self.half_width, self.ball_radius = board_half_width, ball_radius
        self.chi = run.chi(goal)
        self.fig = Figure(figsize=(SIZE[0] / DPI, SIZE[1] / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        gs = self.fig.add_gridspec(
            2, 1, height_ratios=[4.2, 1], left=0.1, right=0.97, bottom=0.08, top=0.93, hspace=0.25
        )
        self.plane, self.strip = self.fig.add_subplot(gs[0]), self.fig.add_subplot(gs[1])
        self._static(title)
        self._moving()
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def _static(self, title: str) -> None:
        ax, run = self.plane, self.run
        ax.set_aspect("equal")
        ax.set_xlim(*self._limits(0))
        ax.set_ylim(*self._limits(1))
        ax.plot(*self.goal, "*", color="r", ms=12, label="goal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
        ax.set_title(title, fontsize=10)
        s = self.strip
        s.semilogy(run.t, np.maximum(self.chi, 1e-12), color="k", lw=0.8)
        for eps in (1e-3, 1e-6):
            s.axhline(eps, color="gray", ls=":", lw=0.8)
        s.set_xlim(run.t[0], max(run.t[-1], run.t[0] + 1e-9))
        s.set_ylabel(r"$\|\chi\|$")
        s.set_xlabel("time [s]")
        s.grid(alpha=0.3, which="both")
        if run.quaternion is not None:
            self._attitude_inset()

    def _attitude_inset(self) -> None:
        """A small oblique view of the ball's body axes (x red, y green, z blue), the goal's dashed."""
        from matplotlib.patches import Circle

        inset = self.inset = self.plane.inset_axes([0.74, 0.7, 0.25, 0.29])
        inset.set_xlim(-1.25, 1.25)
        inset.set_ylim(-1.25, 1.25)
        inset.set_aspect("equal")
        inset.set_xticks([])
        inset.set_yticks([])
        inset.set_facecolor((1.0, 1.0, 1.0, 0.85))
        inset.add_patch(Circle((0.0, 0.0), 1.0, fill=False, edgecolor="0.6", lw=0.8))
        inset.set_title("ball axes" + (" (goal dashed)" if self.attitude_goal else ""), fontsize=8, pad=2)
        if self.attitude_goal is not None:
            for tip, colour in zip(body_axes(self.attitude_goal) @ VIEW.T, AXIS_COLOURS):
                inset.plot([0.0, tip[0]], [0.0, tip[1]], "--", color=colour, lw=1.2, alpha=0.8)

    def _limits(self, axis: int) -> tuple[float, float]:
        """Plane-view range over the whole run: roots, elbows, board corners (m)."""
        l, d, w = self.geometry.l, self.geometry.d, self.half_width * math.sqrt(2)
        run = self.run
        elbows = (l * np.cos(run.q1), d + l * np.cos(run.q2)) if axis == 0 else (l * np.sin(run.q1), l * np.sin(run.q2))
        centre = run.xe if axis == 0 else run.ye
        lo = min(0.0, d, *(e.min() for e in elbows), centre.min() - w, self.goal[axis])
        hi = max(0.0, d, *(e.max() for e in elbows), centre.max() + w, self.goal[axis])
        pad = 0.05 * (hi - lo)
        return lo - pad, hi + pad

    def _moving(self) -> None:
        from matplotlib.collections import LineCollection
        from matplotlib.patches import Circle, Polygon

        ax = self.plane
        self.trace_board = LineCollection([], colors="C1", linewidths=1.6)
        self.trace_ball = LineCollection([], colors="C0", linewidths=1.6)
        self.board = Polygon(
            np.zeros((5, 2)), closed=True, fill=True, facecolor=(0.8, 0.8, 0.85, 0.5), edgecolor="k", lw=1.2
        )
        (self.arm1,) = ax.plot([], [], "-o", color="0.2", lw=2.5, ms=4)
        (self.arm2,) = ax.plot([], [], "-o", color="0.2", lw=2.5, ms=4)
        self.ball = Circle((0.0, 0.0), self.ball_radius, facecolor="C0", edgecolor="k", lw=0.8)
        (self.marker,) = ax.plot([], [], "-", color="w", lw=2)
        self.axes_lines = (
            []
            if self.run.quaternion is None
            else [self.inset.plot([], [], "-", color=colour, lw=2.2)[0] for colour in AXIS_COLOURS]
        )
        self.caption = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=9)
        self.cursor = self.strip.axvline(self.run.t[0], color="r", lw=1)
        for artist in (self.trace_board, self.trace_ball, self.board, self.ball):
            ax.add_artist(artist)
        self.artists = [
            self.trace_board,
            self.trace_ball,
            self.board,
            self.arm1,
            self.arm2,
            self.ball,
            self.marker,
            self.caption,
            self.cursor,
            *self.axes_lines,
        ]
        for artist in self.artists:
            artist.set_animated(True)

    def update(self, k: int) -> None:
        """Set every moving artist to row k of the run."""
        run = self.run
        arm1, arm2 = arm_points(self.geometry, run.q1[k], run.q2[k])
        self.arm1.set_data(arm1[:, 0], arm1[:, 1])
        self.arm2.set_data(arm2[:, 0], arm2[:, 1])
        xe, ye = arm1[2]
        self.board.set_xy(board_corners(xe, ye, run.theta_e[k], self.half_width))
        xball, yball = run.xe[k] + run.xb[k], run.ye[k] + run.yb[k]
        self.ball.center = (xball, yball)
        if run.quaternion is not None:
            ux, uy = body_x_in_world(*run.quaternion[k])
            self.marker.set_data([xball, xball + self.ball_radius * ux], [yball, yball + self.ball_radius * uy])
            for line, tip in zip(self.axes_lines, body_axes(run.quaternion[k]) @ VIEW.T):
                line.set_data([0.0, tip[0]], [0.0, tip[1]])
        self._traces(k)
        phase = "" if run.phase is None else f"   phase {int(run.phase[k]):+d}"
        error = (
            ""
            if self.attitude_goal is None
            else (
                f"\norientation error "
                f"{math.degrees(orientation.angle_between(run.quaternion[k], self.attitude_goal)):.3g} deg"
            )
        )
        self.caption.set_text(
            f"t = {run.t[k]:7.3f} s{phase}\ntau = {run.theta_e[k]:+8.4f} rad   |chi| = {self.chi[k]:.2e}{error}"
        )
        self.cursor.set_xdata([run.t[k], run.t[k]])

    def _traces(self, k: int) -> None:
        run = self.run
        first = int(np.searchsorted(run.t, run.t[k] - TRACE_SECONDS))
        idx = np.unique(np.r_[np.arange(first, k + 1, max(1, (k + 1 - first) // TRACE_POINTS)), k])
        fade = np.linspace(0.2, 1.0, max(len(idx) - 1, 1))
        for trace, x, y, rgb in (
            (self.trace_board, run.xe, run.ye, (1.0, 0.5, 0.05)),
            (self.trace_ball, run.xe + run.xb, run.ye + run.yb, (0.12, 0.47, 0.71)),
        ):
            pts = np.column_stack([x[idx], y[idx]])
            trace.set_segments(np.stack([pts[:-1], pts[1:]], axis=1) if len(pts) > 1 else [])
            trace.set_color([(*rgb, a) for a in fade[: len(pts) - 1]])

    def render(self, k: int) -> np.ndarray:
        """Frame of row k as an (H, W, 4) uint8 RGBA array: a view of the canvas, valid until the next render."""
        self.update(k)
        self.canvas.restore_region(self.background)
        for artist in self.artists:
            artist.axes.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())


@dataclass
class Animation:
    """What `animate` wrote: the file, its frame count and size (px), and the wall time (s)."""

    path: Path
    frames: int
    size: tuple[int, int]
    seconds: float


def animate(
    csv: str | Path,
    out: str | Path,
    geometry: Geometry,
    goal: tuple[float, float],
    board_half_width: float,
    fps: float = 20.0,
    speed: float = 1.0,
    ball_radius: float = BALL_RADIUS,
    attitude_goal: tuple | None = None,
) -> Animation:
    """Write the animation of the run in `csv` to `out` (.gif or .mp4), `fps` frames per second of
    video at `speed` times real time; attitude_goal: the goal orientation to draw (w, x, y, z), or None."""
    out = Path(out)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise AnimationError(f"{out}: the animation is written as .gif or .mp4")
    t0 = time.perf_counter()
    names, data = read_run_csv(csv)
    run = Run.of(names, data)
    rows = frame_rows(run.t, fps, speed)
    scene = Scene(
        run,
        geometry,
        goal,
        board_half_width,
        ball_radius,
        title=f"{Path(csv).name} ({speed:g} x real time)",
        attitude_goal=attitude_goal,
    )
    frames = (scene.render(k) for k in rows)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        _write_gif(out, frames, fps, scene.render(rows[len(rows) // 10]).copy())
    else:
        _write_mp4(out, frames, fps)
    return Animation(out, len(rows), SIZE, time.perf_counter() - t0)


def animate_csv(
    csv: str | Path, out: str | Path, fps: float, speed: float, ball_radius: float | None = None
) -> Animation:
    """Animate the run in a CSV (`ballplate animate`): geometry, ball radius and goal from its run
    information, else the library defaults."""
    from . import roles
    from .runinfo import read_run_info, scenario_of

    sc = scenario_of(read_run_info(csv))
    geometry, half_width = roles.plant_drawing(sc)
    attitude = roles.attitude_goal(sc)
    return animate(
        csv,
        out,
        geometry,
        roles.goal(sc),
        half_width,
        fps,
        speed,
        roles.ball_radius(sc) if ball_radius is None else ball_radius,
        attitude[0] if attitude is not None and attitude[1] != 0 else None,
    )


def _write_gif(out: Path, frames, fps: float, sample: np.ndarray) -> None:
    """One palette for every frame, from the first frame and a sample frame with traces in it."""
    from PIL import Image

    def rgb(frame):
        return Image.fromarray(frame, "RGBA").convert("RGB")

    first = np.asarray(rgb(next(frames)))
    palette = Image.fromarray(np.vstack([first, np.asarray(rgb(sample))])).quantize(
        colors=255, method=Image.Quantize.MEDIANCUT
    )
    head = Image.fromarray(first).quantize(palette=palette, dither=Image.Dither.NONE)
    rest = (rgb(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames)
    head.save(out, save_all=True, append_images=rest, duration=round(1000 / fps), loop=0)


def _write_mp4(out: Path, frames, fps: float) -> None:
    try:
        import imageio_ffmpeg
    except ImportError:
        raise AnimationError("MP4 needs imageio-ffmpeg: pip install 'ballplate[video]' (or write a .gif)") from None
    writer = imageio_ffmpeg.write_frames(
        str(out),
        SIZE,
        fps=fps,
        codec="libx264",
        pix_fmt_in="rgba",
        pix_fmt_out="yuv420p",
        macro_block_size=16,
        quality=7,
        output_params=["-preset", "veryfast"],
    )
    writer.send(None)
    try:
        for frame in frames:
            writer.send(frame.tobytes())
    finally:
        writer.close()
