"""Maps of a gridded sweep: the worst final |chi| over two swept axes, failures marked.

Each cell of a map gathers every run with that pair of values (all values of the other axes and
every start) and shows the largest final |chi| of those that did not fail; a failed run (an
error, the ball off the board, not converged, or holding still, out of restarts or time) marks its cell
with a red cross, the count and the largest final |chi| those reached.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

MAX_LEVELS = 12  # a column with more distinct values is not a grid axis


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


def _label(value: float) -> str:
    return f"{value:g}"


def plot_maps(r: dict[str, np.ndarray], png: Path | str, maps: list[tuple[str, str]], title: str) -> Path:
    """One panel per (x, y) pair of columns; writes png."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    bad = failed(r)
    chi = np.asarray(r["final_chi"], dtype=float)
    good = chi[~bad & np.isfinite(chi)]
    norm = LogNorm(vmin=max(good.min(), 1e-9) if len(good) else 1e-7, vmax=max(good.max(), 1e-6) if len(good) else 1.0)
    fig = Figure(figsize=(max(6.5 * len(maps), 8.0), 6.0))
    FigureCanvasAgg(fig)
    image = None
    for k, (x, y) in enumerate(maps):
        for name in (x, y):
            if name not in r:
                raise ValueError(f"no column {name!r} to map (columns: {list(r)})")
        ax = fig.add_subplot(1, len(maps), k + 1)
        xs, ys = np.asarray(r[x], dtype=float), np.asarray(r[y], dtype=float)
        xv, yv = np.unique(xs), np.unique(ys)
        worst = np.full((len(yv), len(xv)), np.nan)
        for i, yy in enumerate(yv):
            for j, xx in enumerate(xv):
                cell = (xs == xx) & (ys == yy)
                ok = cell & ~bad & np.isfinite(chi)
                if ok.any():
                    worst[i, j] = chi[ok].max()
                n_bad, n = int((cell & bad).sum()), int(cell.sum())
                if not math.isnan(worst[i, j]):
                    ax.text(j, i + 0.18, f"{worst[i, j]:.0e}", ha="center", va="center", fontsize=7, color="w")
                if n_bad:
                    reached = chi[cell & bad]
                    reached = reached[np.isfinite(reached)]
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
        image = ax.imshow(worst, origin="lower", cmap="viridis", norm=norm, aspect="auto")
        ax.set_xticks(range(len(xv)), [_label(v) for v in xv])
        ax.set_yticks(range(len(yv)), [_label(v) for v in yv])
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.set_title(f"worst final |chi| over the other axes ({len(xs)} runs)", fontsize=10)
    if image is not None:
        fig.colorbar(image, ax=fig.axes, label="final |chi| (runs that did not fail)", shrink=0.9)
    fig.suptitle(
        f"{title}: {int(bad.sum())} of {len(bad)} runs failed\n(red x: failed/runs in the cell, "
        f"and the worst final |chi| they reached)",
        fontsize=11,
    )
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100)
    return png
