"""The three turn rules side by side (`ballplate compare`): the nominal start and the robustness
box in the in-process loop, as a Markdown table and a figure.

For each rule (paper, predictive, scheduled: TurnRule, see model/contract.py) with the library
defaults otherwise: the nominal start's time to converge and switches, and over the starts of
the built-in robustness sweep: how many converge, median and worst time, most switches, peak
|tau|, peak board and joint speeds, smallest singularity margin and largest ball offset from E.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model import reference
from ..model.timestate import ControllerParams, TurnRule

T_STOP = 30.0  # s, at most per run
H = 1e-3  # s
QUICK_STARTS = 20  # starts of the box that `compare --quick` runs
# What it costs, for the estimate announced before it starts. Measured (2026-12, 2 shared cores, CPU time): a
# run of the in-process loop until it converges takes 0.63 s on average over the rules and every 25th start of
# the box (the paper rule's 0.90 s: its runs simulate about 21 s; predictive's 0.46 s, 12 s; scheduled's 0.55 s,
# 9 s), and the figure's run of the nominal start to T_STOP 0.8 s.
RUN_S = 0.6  # s of a worker's wall time per run
FIGURE_RUN_S = 0.8  # s per rule, in this process
POOL_START_S = 1.0  # s to start the worker processes


@dataclass
class Outcome:
    """One run of one rule from one start (SI units; nan where it did not converge)."""

    converged: bool
    time: float
    switches: int
    peak_tau: float
    peak_board_speed: float
    peak_joint_speed: float
    min_margin: float
    max_ball_offset: float
    error: str = ""


def run_rule(rule: TurnRule, start: dict) -> Outcome:
    """The in-process loop under one rule from one start, until it converges or T_STOP."""
    try:
        r = reference.run(
            controller_params=ControllerParams(turn_rule=rule),
            start=start,
            h=H,
            t_stop=T_STOP,
            stop_when_converged=True,
        )
    except Exception as exc:  # a refused step is an outcome, not a crash of the comparison
        return Outcome(
            False, math.nan, -1, math.nan, math.nan, math.nan, math.nan, math.nan, f"{type(exc).__name__}: {exc}"
        )
    tr = r.trajectory
    speed = np.hypot(np.diff(tr["xe"]), np.diff(tr["ye"])) / H
    joints = np.abs(np.column_stack([tr["q1_dot"], tr["q2_dot"], tr["q3_dot"]]))
    return Outcome(
        r.converged,
        r.t_converged,
        int(tr["switches"][-1]),
        float(np.abs(tr["theta_e"]).max()),
        float(speed.max()) if len(speed) else 0.0,
        float(joints.max()),
        float(tr["singularity_margin"].min()),
        float(np.hypot(tr["xb"], tr["yb"]).max()),
    )


def box_starts(n: int | None = None) -> list[dict]:
    """The starts of the built-in robustness sweep (the first n), as plant start keyword arguments."""
    from .sweep import load

    runs = load("robustness").runs()[:n]
    return [{k.split(".", 1)[1]: v for k, v in r.items() if k != "run"} for r in runs]


def n_runs(n_starts: int | None = None) -> int:
    """Runs of a comparison of the first n_starts starts of the box (all when None): each rule on each, and
    on the nominal start."""
    return len(TurnRule) * (1 + len(box_starts(n_starts)))


def estimate_seconds(n_starts: int | None = None, workers: int = 2) -> float:
    """Estimated wall time of `write(..., n_starts, workers)`, s."""
    return POOL_START_S + math.ceil(n_runs(n_starts) / workers) * RUN_S + len(TurnRule) * FIGURE_RUN_S


def announcement(n_starts: int | None = None, workers: int = 2) -> str:
    """One line saying what a comparison does and roughly how long it takes (and with --quick, when that is
    shorter), to print before it starts."""
    from .sweep import about, count

    n = len(box_starts(n_starts))
    starts = f"the first {n} starts" if n_starts and n > 1 else "the first start" if n_starts else f"all {n} starts"
    line = (
        f"{n_runs(n_starts)} runs of the in-process loop ({len(TurnRule)} turn rules from the nominal start "
        f"and {starts} of the robustness box), {about(estimate_seconds(n_starts, workers))} on "
        f"{count(workers, 'worker')}"
    )
    if n > QUICK_STARTS:
        line += f" (--quick: {n_runs(QUICK_STARTS)} runs, {about(estimate_seconds(QUICK_STARTS, workers))})"
    return line


def _run(args):
    return run_rule(*args)


def compare(n_starts: int | None = None, workers: int = 2) -> dict[str, dict]:
    """Outcomes per rule: {"nominal": Outcome, "box": [Outcome, ...]}."""
    starts = box_starts(n_starts)
    jobs = [(rule, reference.NOMINAL_START) for rule in TurnRule] + [(rule, s) for rule in TurnRule for s in starts]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        outcomes = list(pool.map(_run, jobs, chunksize=8))
    n = len(starts)
    return {
        rule.name.lower(): dict(nominal=outcomes[i], box=outcomes[len(TurnRule) + i * n : len(TurnRule) + (i + 1) * n])
        for i, rule in enumerate(TurnRule)
    }


def table(results: dict[str, dict]) -> str:
    """The Markdown table of a comparison."""
    head = (
        "| rule | nominal: time to 1e-6, s (switches) | box: converged | median, s | worst, s | most switches* "
        "| peak \\|tau\\|, rad | peak board speed, m/s | peak joint speed, rad/s | smallest margin "
        "| largest ball offset, m |"
    )
    lines = [head, "|" + "---|" * 11]
    for rule, r in results.items():
        nom, box = r["nominal"], r["box"]
        ok = [o for o in box if o.converged]
        times = np.array([o.time for o in ok]) if ok else np.array([math.nan])
        every = [nom] + [o for o in box if not o.error]
        lines.append(
            f"| {rule} | {nom.time:.3f} ({nom.switches}) | {len(ok)}/{len(box)} | {np.median(times):.2f} "
            f"| {times.max():.2f} | {max(o.switches for o in every)} | {max(o.peak_tau for o in every):.2f} "
            f"| {max(o.peak_board_speed for o in every):.3f} | {max(o.peak_joint_speed for o in every):.2f} "
            f"| {min(o.min_margin for o in every):.3f} | {max(o.max_ball_offset for o in every):.3f} |"
        )
    return "\n".join(lines) + "\n\n*: this and the columns after it over the nominal start and the whole box.\n"


def figure(results: dict[str, dict], png: Path) -> Path:
    """|chi| against time for the nominal start (one line per rule) and the distribution of times over the box."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 4.8))
    FigureCanvasAgg(fig)
    left, right = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for rule in results:
        tr = reference.run(
            controller_params=ControllerParams(turn_rule=TurnRule[rule.upper()]), h=H, t_stop=T_STOP
        ).trajectory
        left.semilogy(tr["time"], np.maximum(tr["chi_norm"], 1e-12), lw=1, label=rule)
        times = [o.time for o in results[rule]["box"] if o.converged]
        right.hist(times, bins=40, alpha=0.6, label=f"{rule} ({len(times)}/{len(results[rule]['box'])})")
    left.axhline(1e-6, color="gray", ls=":", lw=0.8)
    left.set_xlabel("time [s]")
    left.set_ylabel(r"$\|\chi\|$, nominal start")
    left.legend()
    left.grid(alpha=0.3, which="both")
    right.set_xlabel("time to |chi| <= 1e-6 [s], robustness box")
    right.set_ylabel("starts")
    right.legend()
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100)
    return png


def write(out_dir: Path, n_starts: int | None = None, workers: int = 2) -> tuple[Path, Path, str]:
    """Run the comparison; write out_dir/compare.md and compare.png; return both paths and the table."""
    results = compare(n_starts, workers)
    text = table(results)
    out_dir.mkdir(parents=True, exist_ok=True)
    md = out_dir / "compare.md"
    md.write_text(
        f"# Turn rules compared ({len(next(iter(results.values()))['box'])} starts of the robustness box)\n\n" + text
    )
    return md, figure(results, out_dir / "compare.png"), text
