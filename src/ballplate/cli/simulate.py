"""The run commands: simulate (a scenario through the FMUs), reference (the in-process loop), and
what is drawn or written from a run's CSV: plot, animate, report."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

from .args import (
    MAX_STEPS,
    PLOT_SUFFIXES,
    add_build_dir,
    add_fmi,
    add_native,
    animation_file,
    check_steps,
    input_file,
    number,
    output_file,
    text,
    whole,
)
from .exits import NOT_CONVERGED, OK


def add_parsers(sub) -> None:
    """Add simulate, plot, reference, animate and report to the subparsers `sub`, in that order."""
    _add_simulate(sub)
    _add_plot(sub)
    _add_reference(sub)
    _add_animate(sub)
    _add_report(sub)


def _progress_bar() -> Callable[[float], None] | None:
    """A progress callback (of the fraction done, 0 to 1) drawing on stderr when it is a terminal, else None."""
    if not sys.stderr.isatty():
        return None

    def show(fraction: float) -> None:
        n = int(fraction * 40)
        sys.stderr.write(f"\r[{'#' * n}{'.' * (40 - n)}] {fraction * 100:5.1f}%")
        if fraction >= 1.0:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show


def _cmd_simulate(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    import fmpy.fmi2  # noqa: F401  (imported here so that --timings counts it as an import)

    from ..analysis.api import simulate

    t_imports = time.perf_counter()
    run = simulate(
        args.scenario,
        stop_time=args.stop_time,
        step=args.step,
        start=args.set or [],
        fmi=args.fmi,
        native=args.native,
        algorithm=args.algorithm,
        order=args.order,
        every=args.every,
        csv=args.out or True,
        plot=False if args.no_plot else (args.plot or True),
        build_dir=args.build_dir,
        keep=False,
        checkpoint=args.checkpoint,
        resume=args.resume,
        progress=_progress_bar(),
    )
    _print_run(args, run)
    t3 = time.perf_counter()
    t1 = t_imports + run.seconds["setup"]  # the scenario read and the FMUs built if stale
    print(
        f"wall time: {t3 - t0:.2f} s (setup and build check {t1 - t0:.2f} s, run {run.seconds['run']:.2f} s, "
        f"plot {run.seconds['plot']:.2f} s)"
    )
    if args.timings:
        tm, start = run.timings, args.main_start
        print(
            f"timings: main={t3 - start:.3f}s, imports={t_imports - start:.3f}s, "
            f"build_check={t1 - t_imports:.3f}s, load={tm['load'] + tm['init']:.3f}s, run={tm['run']:.3f}s, "
            f"csv={tm['csv']:.3f}s, summary={run.seconds['run'] - sum(tm.values()):.3f}s, "
            f"plot={run.seconds['plot']:.3f}s"
        )
    return OK if run.converged else NOT_CONVERGED


def _print_run(args: argparse.Namespace, run) -> None:
    """Print what a run of `simulate` did: its scenario, summary and files (the animation drawn first)."""
    from ..analysis.animate import animate_csv

    sc = run.scenario
    print(f"{sc.source}: {sc.algorithm}, h = {sc.step:g} s, {run.steps} steps to t = {sc.stop_time:g} s")
    if args.resume:
        print(
            "summary of the whole run (from its checkpoint's summary and the resumed part)"
            if run.whole_run
            else f"summary of the resumed part only ({run.partial})"
        )
    for line in run.summary.lines():
        print(line)
    if run.csv:
        print(f"csv: {run.csv}")
    if run.plot:
        print(f"plot: {run.plot}")
    if args.animate and run.csv:
        out = args.animate if args.animate != "auto" else str(run.csv.with_suffix(".gif"))
        print(f"animation: {animate_csv(run.csv, out, args.fps, args.speed).path}")


def _cmd_plot(args: argparse.Namespace) -> int:
    from ..analysis.plot import draw_csv

    out = args.out or str(Path(args.csv).with_suffix(".png"))
    print(f"plot: {draw_csv(args.csv, out, args.l, args.d, args.x_g, args.y_g, args.board_half_width)}")
    return OK


def _cmd_animate(args: argparse.Namespace) -> int:
    from ..analysis.animate import animate_csv

    out = args.out or str(Path(args.csv).with_suffix(".gif"))
    a = animate_csv(args.csv, out, args.fps, args.speed, args.ball_radius)
    print(f"animation: {a.path} ({a.frames} frames, {a.size[0]} x {a.size[1]} px, {a.seconds:.1f} s)")
    return OK


def _cmd_report(args: argparse.Namespace) -> int:
    from ..analysis.report import write_report

    print(f"report: {write_report(args.csv, args.out)}")
    return OK


def _cmd_reference(args: argparse.Namespace) -> int:
    from ..analysis.runs import reference_run

    check_steps(args.stop_time, args.step)
    run = reference_run(args.step, args.stop_time, Path(args.out) if args.out else None)
    for line in run.summary.lines():
        print(line)
    if args.out:
        print(f"csv: {args.out}")
    print(f"wall time: {run.seconds:.2f} s")
    return OK if run.converged else NOT_CONVERGED


def _add_simulate(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="co-simulate a scenario (default: the paper case) and write CSV and a plot",
        description="Co-simulate the FMUs of a scenario with the fixed-step master, stream the outputs to "
        "CSV and draw the plot. Built-in FMUs are built first when missing or stale. Without "
        "SCENARIO the built-in paper case runs (goal (0, 0.35) m, h = 1 ms, 30 s).",
    )
    p.add_argument("scenario", nargs="?", type=input_file, help="scenario TOML file (default: the built-in paper case)")
    add_fmi(p)
    add_native(p)
    p.add_argument("--stop-time", type=number(0, unit="s"), help="simulated time, s (default from the scenario: 30)")
    p.add_argument(
        "--step", type=number(0, unit="s"), help="communication step h, s (default from the scenario: 0.001)"
    )
    p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], help="coupling (default gauss-seidel)")
    p.add_argument(
        "--order",
        metavar="INST,INST",
        type=text("instance names, e.g. plant,controller"),
        help="Gauss-Seidel stepping order, e.g. plant,controller (default from the scenario: controller,plant)",
    )
    p.add_argument("--every", type=whole(1, MAX_STEPS), help="log every N-th communication point (default 1)")
    _add_simulate_outputs(p)
    p.add_argument(
        "--set",
        action="append",
        metavar="INST.VAR=VALUE",
        type=text("INST.VAR=VALUE"),
        help="override a start value, e.g. --set plant.xb0=0.01 (repeatable)",
    )
    add_build_dir(p)
    _add_simulate_extras(p)
    p.set_defaults(func=_cmd_simulate)


def _add_simulate_outputs(p: argparse.ArgumentParser) -> None:
    """Add simulate's --out, --plot and --no-plot: the CSV and the figure it writes."""
    p.add_argument(
        "--out",
        type=output_file(".csv"),
        help="CSV file (default: the scenario's [output] csv, else "
        "results/NAME.csv, NAME the scenario file's name: results/paper.csv for the paper case)",
    )
    p.add_argument(
        "--plot",
        type=output_file(*PLOT_SUFFIXES),
        help="PNG, PDF or SVG file (default: the scenario's [output] plot, else the CSV's name with .png)",
    )
    p.add_argument("--no-plot", action="store_true", help="do not draw the plot")


def _add_simulate_extras(p: argparse.ArgumentParser) -> None:
    """Add simulate's --timings, --animate (with --fps, --speed), --checkpoint and --resume."""
    p.add_argument(
        "--timings", action="store_true", help="print where the wall time went (imports, load, run, csv, plot)"
    )
    p.add_argument(
        "--animate",
        nargs="?",
        const="auto",
        metavar="FILE",
        type=animation_file,
        help="after the run, write its animation to FILE (.gif or .mp4; default: the CSV's name with .gif)",
    )
    _add_animation_options(p)
    p.add_argument(
        "--checkpoint", metavar="FILE", type=output_file(), help="write the FMU states at the end of the run to FILE"
    )
    p.add_argument(
        "--resume",
        metavar="FILE",
        type=input_file,
        help="continue the run saved in FILE (by --checkpoint) up to the stop time; "
        "the CSV then holds the rows after the checkpoint",
    )


def _add_plot(sub) -> None:
    p = sub.add_parser(
        "plot",
        help="draw the figure of a run from its CSV",
        description="Draw ball and board offsets, theta_e, joint speeds, |chi| and the plane view "
        "with the pantograph at start and end, from a CSV of `simulate` or `reference`.",
    )
    p.add_argument("csv", type=input_file, help="CSV file written by `ballplate simulate` or `ballplate reference`")
    p.add_argument("--out", type=output_file(*PLOT_SUFFIXES), help="PNG file (default: the CSV's name with .png)")
    p.add_argument(
        "--l", type=number(0, 10, unit="m"), help="link length for drawing the pantograph, m (default: the plant's)"
    )
    p.add_argument(
        "--d",
        type=number(0, 10, low_open=False, unit="m"),
        help="distance between the arm roots, m (default: the plant's)",
    )
    p.add_argument("--x-g", type=number(-10, 10, unit="m"), help="goal x, m (default: the controller's)")
    p.add_argument("--y-g", type=number(-10, 10, unit="m"), help="goal y, m (default: the controller's)")
    p.add_argument(
        "--board-half-width", type=number(0, 10, unit="m"), help="board half-width, m (default: the plant's)"
    )
    p.set_defaults(func=_cmd_plot)


def _add_reference(sub) -> None:
    p = sub.add_parser(
        "reference",
        help="run the paper case in the in-process reference loop (no FMI)",
        description="Run the paper case with the pure-Python plant and controller (no FMI).",
    )
    p.add_argument("--stop-time", type=number(0, unit="s"), default=30.0, help="simulated time, s (default 30)")
    p.add_argument("--step", type=number(0, unit="s"), default=1e-3, help="controller sample time h, s (default 0.001)")
    p.add_argument("--out", type=output_file(".csv"), help="write the trajectory to this CSV file")
    p.set_defaults(func=_cmd_reference)


def _add_animation_options(p: argparse.ArgumentParser) -> None:
    """Add --fps and --speed: frames per second, simulated seconds per second of the animation."""
    p.add_argument(
        "--fps",
        type=number(0.01, 100, low_open=False),
        default=20.0,
        help="frames per second of the animation (default 20)",
    )  # a GIF holds a frame 655 s at most
    p.add_argument(
        "--speed",
        type=number(0.001, 1000, low_open=False),
        default=1.0,
        help="simulated seconds per second of the animation (default 1)",
    )


def _add_animate(sub) -> None:
    p = sub.add_parser(
        "animate",
        help="animate a run from its CSV (GIF or MP4)",
        description="Draw the pantograph, the board and the ball to scale in the plane view, with "
        "fading traces, a caption (time, phase, tau, |chi|) and |chi| against time, frame "
        "by frame. Geometry and goal come from the run information beside the CSV "
        "(NAME.run.json, written by `simulate`), else the library defaults. MP4 needs "
        "the video extra: pip install 'ballplate[video]'.",
    )
    p.add_argument(
        "csv",
        type=input_file,
        help="CSV of a run (`simulate`, `reference`, a sweep's kept run; also NAME.partial.csv)",
    )
    p.add_argument("--out", type=animation_file, help="GIF or MP4 file (default: the CSV's name with .gif)")
    _add_animation_options(p)
    p.add_argument("--ball-radius", type=number(0, 1, unit="m"), help="drawn radius of the ball, m (default 0.02)")
    p.set_defaults(func=_cmd_animate)


def _add_report(sub) -> None:
    p = sub.add_parser(
        "report",
        help="write a one-page HTML report of a run (self-contained)",
        description="One HTML file with the images embedded: the summary, the figure, the animation "
        "(10 frames per s at 2 x real time), the scenario and the FMUs used (from "
        "NAME.run.json beside the CSV).",
    )
    p.add_argument("csv", type=input_file, help="CSV of a run")
    p.add_argument("--out", type=output_file(".html", ".htm"), help="HTML file (default: the CSV's name with .html)")
    p.set_defaults(func=_cmd_report)
