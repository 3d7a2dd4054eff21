"""What a sweep's rows say: summary lines, a Markdown table of the runs, and the figure of its results.

The figure of a gridded sweep is maps of the worst final |chi| over two swept axes, failures marked.
Each cell of a map gathers every run with that pair of values (all values of the other axes and
every start) and shows the largest final |chi| of those that did not fail; a failed run (an
error, the ball off the board, not converged, or holding still, out of restarts or time) marks its cell
with a red cross, the count and the largest final |chi| those reached. The figure of another sweep
is the time to converge over two swept axes and the distributions of the metrics.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .results import read_results
from .spec import METRICS

TABLE_METRICS = (
    "converged",
    "final_chi",
    "band",
    "t_band",
    "switches",
    "restarts",
    "holding",
    "min_margin",
    "left_board",
)
MAX_LEVELS = 12  # a column with more distinct values is not a grid axis
_HISTOGRAMS = (("t_1e6", "time to 1e-6 [s]"), ("switches", "phase switches"))  # beside the time to converge


def _settings(columns) -> list[str]:
    """The columns of a sweep's results that are settings of its runs (not "run", not a metric)."""
    return [c for c in columns if c not in METRICS and c != "run"]


# -- text ------------------------------------------------------------------------------------------
def summary_lines(rows: list[dict]) -> list[str]:
    """Lines that sum up a sweep's rows: how many converged and failed, the times (s) and counts of the
    converged runs, each orientation mode's runs and the first few errors."""
    n = len(rows)
    ok = [r for r in rows if r["converged"]]
    failed = [r for r in rows if r["error"]]
    t = np.array([r["t_1e6"] for r in ok])
    t = t[np.isfinite(t)]
    lines = [
        f"runs: {n}   converged: {len(ok)} ({100 * len(ok) / max(n, 1):.1f} %)   failed with an error: {len(failed)}"
    ]
    if len(t):
        lines.append(
            f"time to |chi| <= 1e-6 ({len(t)} runs): median {np.median(t):.2f} s, worst {t.max():.2f} s, "
            f"best {t.min():.2f} s"
        )
    if ok:
        band = np.array([r.get("band", math.nan) for r in ok], dtype=float)
        lines.append(
            f"switches: median {np.median([r['switches'] for r in ok]):.0f}, worst {max(r['switches'] for r in ok)}"
            f"   smallest singularity margin: {min(r['min_margin'] for r in ok):.3f}"
        )
        if np.isfinite(band).any():
            lines.append(
                f"band reached: median {np.nanmedian(band):.0e}, worst {np.nanmax(band):.0e}   most restarts: "
                f"{max(int(r.get('restarts', -1)) for r in ok)}   holding: {sum(bool(r.get('holding')) for r in rows)}"
                f"   ball left the board: {sum(bool(r['left_board']) for r in rows)}"
            )
    lines += _orientation_lines(rows)
    for r in failed[:5]:
        lines.append(f"  run {r['run']}: {r['error'][:160]}")
    return lines


def _orientation_lines(rows: list[dict]) -> list[str]:
    """A line for the runs of each orientation mode (attitude, tilt) among the rows: how many converged,
    their final orientation errors (deg) and from when they converged (s)."""
    lines = []
    for mode, name, key in ((2, "attitude", "orientation_error"), (1, "tilt", "tilt_error")):
        runs = [r for r in rows if _whole(r.get("orientation_mode")) == mode]
        if runs:
            done = [r for r in runs if r["converged"]]
            err = np.array([r[key] for r in runs], dtype=float)
            t_conv = np.array([r["t_converged"] for r in done], dtype=float)
            lines.append(
                f"orientation_mode {mode} ({name}): {len(done)}/{len(runs)} converged   final {key.replace('_', ' ')}: "
                f"median {np.nanmedian(err):.2g} deg, worst {np.nanmax(err):.2g} deg"
                + (
                    f"   converged from: median {np.median(t_conv):.2f} s, worst {t_conv.max():.2f} s"
                    if len(t_conv)
                    else ""
                )
            )
    return lines


def _whole(value) -> int | None:
    """A whole number from a row's cell (int, float or text), None when it holds none (a failed run's NaN)."""
    try:
        return int(float(value))
    except (TypeError, ValueError, OverflowError):
        return None


def table_lines(rows: list[dict]) -> list[str]:
    """A Markdown table of the runs: the settings that differ between them and the main metrics."""
    settings = [c for c in _settings(rows[0]) if len({repr(r[c]) for r in rows}) > 1] if rows else []

    def cell(v):
        if isinstance(v, bool) or isinstance(v, (int, np.integer)):
            return str(v)
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    head = ["run", *settings, *TABLE_METRICS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in sorted(rows, key=lambda r: int(r["run"])):
        lines.append("| " + " | ".join(cell(r.get(c)) for c in head) + " |")
    return lines


# -- figures ---------------------------------------------------------------------------------------
def plot_results(
    path: Path | str,
    png: Path | str,
    x: str | None = None,
    y: str | None = None,
    maps: list[tuple[str, str]] | None = None,
) -> Path:
    """The figure of a sweep's results. A gridded sweep (two or more grid axes, or `maps` given):
    maps of the worst final |chi| over pairs of axes (plot_maps). Otherwise: the time to converge
    over two swept axes (failures marked) and distributions of the metrics."""
    r = read_results(path)
    if maps is None and x is None and y is None:
        maps = default_maps(r, _settings(r))
    if maps:
        return plot_maps(r, png, maps, f"sweep {Path(path).stem}")
    return _plot_convergence(r, png, x, y, path)


def _plot_convergence(r: dict[str, np.ndarray], png: Path | str, x: str | None, y: str | None, path) -> Path:
    """The time to converge of each run over the columns x and y (by default the two swept settings with
    the most distinct values), failures marked, and histograms of _HISTOGRAMS; writes png."""
    swept = [c for c in _settings(r) if np.ptp(np.asarray(r[c], dtype=float)) > 0]
    axes = sorted(swept, key=lambda c: -len(np.unique(r[c])))  # default: the axes with the most distinct values
    x = x or (axes[0] if axes else None)
    y = y or (axes[1] if len(axes) > 1 else None)
    for name in (x, y):
        if name is None or name not in r:
            raise ValueError(f"{path}: need two swept columns for the map, got {x!r}, {y!r} (columns: {list(r)})")
    ok = np.asarray(r["converged"], dtype=bool)
    t = np.asarray(r["t_1e6"], dtype=float)
    fig = _figure((13, 8))
    gs = fig.add_gridspec(2, 3, left=0.06, right=0.97, bottom=0.08, top=0.9, wspace=0.3, hspace=0.35)
    ax = fig.add_subplot(gs[:, :2])
    xs, ys = np.asarray(r[x], dtype=float), np.asarray(r[y], dtype=float)
    sc = ax.scatter(xs[ok], ys[ok], c=t[ok], cmap="viridis", s=28)
    fig.colorbar(sc, ax=ax, label="time to |chi| <= 1e-6 [s]")
    if (~ok).any():
        ax.scatter(xs[~ok], ys[~ok], marker="x", color="r", s=50, label=f"not converged ({(~ok).sum()})")
        ax.legend(loc="upper right")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"{len(t)} runs, {ok.sum()} converged")
    ax.grid(alpha=0.3)
    for k, (name, label) in enumerate(_HISTOGRAMS):
        a = fig.add_subplot(gs[k, 2])
        v = np.asarray(r[name], dtype=float)[ok]
        a.hist(
            v[np.isfinite(v)], bins=30 if name != "switches" else np.arange(-0.5, v.max() + 1.5 if len(v) else 1.5, 1)
        )
        a.set_xlabel(label)
        a.set_ylabel("runs")
    fig.suptitle(f"sweep {Path(path).stem}")
    return _save(fig, png)


def failed(r: dict[str, np.ndarray]) -> np.ndarray:
    """Per run: error, ball off the board, not converged, or holding."""
    bad = ~np.asarray(r["converged"], dtype=bool) | np.asarray(r["left_board"], dtype=bool)
    if "holding" in r:
        bad |= np.asarray(r["holding"], dtype=bool)
    return bad | np.array([bool(e) for e in r["error"]])


def grid_axes(r: dict[str, np.ndarray], settings: list[str]) -> list[str]:
    """The swept grid columns that are not set alongside an earlier one (a `with` of the sweep file)."""
    out = []
    for name in settings:
        v = np.asarray(r[name], dtype=float)
        levels = np.unique(v)
        if not 1 < len(levels) <= min(MAX_LEVELS, len(v) - 1):  # uniform draws: every value distinct
            continue
        if any(_determined_by(np.asarray(r[a], dtype=float), v) for a in out):
            continue
        out.append(name)
    return out


def _determined_by(a: np.ndarray, b: np.ndarray) -> bool:
    return all(len(np.unique(b[a == x])) == 1 for x in np.unique(a))


def default_maps(r: dict[str, np.ndarray], settings: list[str]) -> list[tuple[str, str]]:
    """Consecutive pairs of the grid axes (in the sweep's order), or none when there are fewer than two."""
    axes = grid_axes(r, settings)
    return [(axes[k], axes[k + 1]) for k in range(0, len(axes) - 1, 2)]


def plot_maps(r: dict[str, np.ndarray], png: Path | str, maps: list[tuple[str, str]], title: str) -> Path:
    """One panel per (x, y) pair of columns; writes png."""
    from matplotlib.colors import LogNorm

    bad = failed(r)
    chi = np.asarray(r["final_chi"], dtype=float)
    good = chi[~bad & np.isfinite(chi)]
    norm = LogNorm(vmin=max(good.min(), 1e-9) if len(good) else 1e-7, vmax=max(good.max(), 1e-6) if len(good) else 1.0)
    fig = _figure((max(6.5 * len(maps), 8.0), 6.0))
    image = None
    for k, (x, y) in enumerate(maps):
        for name in (x, y):
            if name not in r:
                raise ValueError(f"no column {name!r} to map (columns: {list(r)})")
        image = _map(fig.add_subplot(1, len(maps), k + 1), r, x, y, bad, chi, norm)
    if image is not None:
        fig.colorbar(image, ax=fig.axes, label="final |chi| (runs that did not fail)", shrink=0.9)
    fig.suptitle(
        f"{title}: {int(bad.sum())} of {len(bad)} runs failed\n(red x: failed/runs in the cell, "
        f"and the worst final |chi| they reached)",
        fontsize=11,
    )
    return _save(fig, png)


def _map(ax, r: dict[str, np.ndarray], x: str, y: str, bad: np.ndarray, chi: np.ndarray, norm):
    """Draw on ax the map of the worst final |chi| (of the runs that did not fail) over the columns x and y,
    each cell's failed runs marked; its image."""
    xs, ys = np.asarray(r[x], dtype=float), np.asarray(r[y], dtype=float)
    xv, yv = np.unique(xs), np.unique(ys)
    worst = np.full((len(yv), len(xv)), np.nan)
    for i, yy in enumerate(yv):
        for j, xx in enumerate(xv):
            cell = (xs == xx) & (ys == yy)
            ok = cell & ~bad & np.isfinite(chi)
            if ok.any():
                worst[i, j] = chi[ok].max()
            _mark_cell(ax, i, j, worst[i, j], chi[cell & bad], int(cell.sum()))
    image = ax.imshow(worst, origin="lower", cmap="viridis", norm=norm, aspect="auto")
    ax.set_xticks(range(len(xv)), [_label(v) for v in xv])
    ax.set_yticks(range(len(yv)), [_label(v) for v in yv])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"worst final |chi| over the other axes ({len(xs)} runs)", fontsize=10)
    return image


def _mark_cell(ax, i: int, j: int, worst: float, failed_chi: np.ndarray, n: int) -> None:
    """Write in the cell (row i, column j) of a map its worst final |chi|, and when some of its n runs
    failed (their final |chi|: failed_chi), a red cross, the count and the worst final |chi| those reached."""
    if not math.isnan(worst):
        ax.text(j, i + 0.18, f"{worst:.0e}", ha="center", va="center", fontsize=7, color="w")
    n_bad = len(failed_chi)
    if n_bad:
        reached = failed_chi[np.isfinite(failed_chi)]
        ax.plot(j, i - 0.05, "x", color="r", ms=12, mew=2.5)
        ax.text(
            j,
            i - 0.3,
            f"{n_bad}/{n}" + (f" ({reached.max():.0e})" if len(reached) else ""),
            ha="center",
            va="center",
            fontsize=7,
            color="r",
        )


def _label(value: float) -> str:
    return f"{value:g}"


def _figure(size: tuple[float, float]):
    """A matplotlib Figure of this size (inches) on the Agg canvas: drawn to files only, no window."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, png: Path | str) -> Path:
    """Write the figure to png (100 dpi), its folder made if need be; the file's path."""
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100)
    return png
