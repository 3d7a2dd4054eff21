"""Command-line interface: `ballplate COMMAND ...` (also `python -m ballplate`).

Each command parses its arguments and makes one call into ballplate.analysis (or fmu.build);
what it prints is the result. Every bad argument or file ends in one line on stderr,
`ballplate COMMAND: error: ...`, never a traceback (`--debug` or BALLPLATE_DEBUG=1 shows it for
an unexpected error). Exit codes: 0 success (and, for runs, converged), 1 error, 2 a bad command
line (an unknown option, a value out of range), 3 a run that completed but did not converge.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import tempfile
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from . import __version__

DEFAULT_BUILD = Path("build")
MAX_STEPS = 10**9  # communication steps in one run (a day of wall time at 50 us a step)
EXIT_CODES = "Exit codes: 0 success, 1 error, 2 bad command line, 3 a run that completed but did not converge."
# (each command's own in its --help: _EXITS, below)
_MAIN_START = time.perf_counter()


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line: `ballplate COMMAND: error: MESSAGE`, exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args=None, namespace=None):
        ns, extras = super().parse_known_args(args, namespace)
        for action in self._actions:  # argparse drops a lone "--" value (--stop-time=--) and keeps a list
            if (
                action.nargs is None
                and action.type is not None
                and not isinstance(action, argparse._AppendAction)
                and isinstance(getattr(ns, action.dest, None), list)
            ):
                self.error(f"argument {'/'.join(action.option_strings)}: expected one value")
        return ns, extras


def _describe(low: float | None, high: float | None, low_open: bool, unit: str) -> str:
    """The range of a number as an error message states it, e.g. "a finite number > 0 s"."""
    parts = [f"> {low:g}" if low_open else f">= {low:g}"] if low is not None else []
    parts += [f"<= {high:g}"] if high is not None else []
    return "a finite number" + (" " + " and ".join(parts) if parts else "") + (f" {unit}" if unit else "")


@dataclass(frozen=True)
class _Number:
    """argparse type: a finite float in the range (low, high] (or [low, high] with low_open False), in `unit`."""

    low: float | None = None
    high: float | None = None
    low_open: bool = True
    unit: str = ""

    def __call__(self, text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: not a number; must be {self.describe()}") from None
        if not (math.isfinite(value) and self.contains(value)):
            raise argparse.ArgumentTypeError(f"{text}: must be {self.describe()}")
        return value

    def contains(self, value: float) -> bool:
        """Whether a finite value is in the range."""
        return (self.low is None or value > self.low or (not self.low_open and value == self.low)) and (
            self.high is None or value <= self.high
        )

    def describe(self) -> str:
        """The range as an error message states it, e.g. "a finite number > 0 s"."""
        return _describe(self.low, self.high, self.low_open, self.unit)

    def allowed(self) -> str:
        """The range as --help shows it, e.g. "> 0 s" or "0.01 to 100"."""
        unit = f" {self.unit}" if self.unit else ""
        if self.low is not None and self.high is not None and not self.low_open:
            return f"{self.low:g} to {self.high:g}{unit}"
        return self.describe().removeprefix("a finite number ")


def _number(low: float | None = None, high: float | None = None, low_open: bool = True, unit: str = "") -> _Number:
    """argparse type: a finite float in the range (low, high] (or [low, high] with low_open False)."""
    return _Number(low, high, low_open, unit)


@dataclass(frozen=True)
class _Whole:
    """argparse type: a whole number from low to high."""

    low: int
    high: int

    def __call__(self, text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: not a whole number; must be {self.allowed()}") from None
        if not self.low <= value <= self.high:
            raise argparse.ArgumentTypeError(f"{text}: must be a whole number from {self.allowed()}")
        return value

    def allowed(self) -> str:
        """The range as --help shows it, e.g. "1 to 256"."""
        return f"{self.low} to {self.high}"


def _whole(low: int, high: int) -> _Whole:
    """argparse type: a whole number from low to high."""
    return _Whole(low, high)


def _text(what: str):
    """argparse type: any text but an empty one (`what` names what it is, for the message)."""

    def text(value: str) -> str:
        if not value.strip():
            raise argparse.ArgumentTypeError(f"{value!r}: empty; give {what}")
        return value

    return text


# a scheduler's address: tcp://host:8786, tls://10.0.0.1:8786, tcp://[::1]:8786, host:8786
_ADDRESS = re.compile(r"(?:[a-z][a-z0-9+.-]*://)?(?:\[[0-9a-fA-F:.]+\]|[^\s/:\[\]]+):\d{1,5}")


def _scheduler_address(text: str) -> str:
    """argparse type: a Dask scheduler's address, [SCHEME://]HOST:PORT."""
    if not _ADDRESS.fullmatch(text):
        raise argparse.ArgumentTypeError(
            f"{text!r}: not a scheduler address; expected [SCHEME://]HOST:PORT, e.g. tcp://host:8786 or tls://host:8786"
        )
    return text


def _input_file(text: str) -> str:
    """argparse type: an existing file (not a folder)."""
    path = Path(text)
    if not text:
        raise argparse.ArgumentTypeError("'': empty; give a file")
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text}: no such file")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{text}: a folder, not a file")
    return text


def _writable_folder(path: Path, text: str) -> None:
    """Raise ArgumentTypeError unless files can be made in path (created with its parents if need be)."""
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: cannot be made, {existing} is a file")
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{text}: cannot write in {existing} ({exc.strerror or exc})") from None


def _output_file(*suffixes: str):
    """argparse type: a file that can be written, with one of the suffixes (any if none given)."""

    def output_file(text: str) -> str:
        path = Path(text)
        if not text:
            raise argparse.ArgumentTypeError("'': empty; give a file name")
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r}: a folder; give a file name")
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: must end in {' or '.join(suffixes)}")
        _writable_folder(path.parent, text)
        return text

    return output_file


def _output_folder(text: str) -> str:
    """argparse type: a folder that exists or can be made, and can be written in."""
    path = Path(text)
    if not text:
        raise argparse.ArgumentTypeError("'': empty; give a folder")
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: a file, not a folder")
    _writable_folder(path, text)
    return text


def _sweep_file(text: str) -> str:
    """argparse type: a sweep file, or the name of a built-in sweep."""
    from .analysis.sweep import BUILTIN

    if text and not Path(text).suffix and (BUILTIN / f"{text}.toml").is_file():
        return text
    try:
        return _input_file(text)
    except argparse.ArgumentTypeError:
        names = ", ".join(sorted(p.stem for p in BUILTIN.glob("*.toml")))
        raise argparse.ArgumentTypeError(f"{text!r}: no such file nor built-in sweep ({names})") from None


PLOT_SUFFIXES = (".png", ".pdf", ".svg")  # what the figures can be written as


def _animation_file(text: str) -> str:
    """argparse type of --animate and animate --out: a .gif or .mp4 file ("auto" for --animate's default)."""
    return text if text == "auto" else _output_file(".gif", ".mp4")(text)


def _check_steps(stop_time: float, step: float, start_time: float = 0.0) -> None:
    """A run of at least one and at most MAX_STEPS steps (ValueError naming both options)."""
    n = (stop_time - start_time) / step
    if not 0.5 <= n <= MAX_STEPS:
        raise ValueError(
            f"--stop-time {stop_time:g} s with --step {step:g} s gives {n:.3g} steps; must be 1 to {MAX_STEPS:.0e}"
        )


def _progress_bar():
    """A progress callback drawing on stderr when it is a terminal, else None."""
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

    from .analysis.api import simulate
    from .analysis.case import animate_csv

    t_imports = time.perf_counter()
    run = simulate(
        args.scenario,
        stop_time=args.stop_time,
        step=args.step,
        start=args.set or [],
        fmi=args.fmi,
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
    t3 = time.perf_counter()
    t1 = t_imports + run.seconds["setup"]  # the scenario read and the FMUs built if stale
    print(
        f"wall time: {t3 - t0:.2f} s (setup and build check {t1 - t0:.2f} s, run {run.seconds['run']:.2f} s, "
        f"plot {run.seconds['plot']:.2f} s)"
    )
    if args.timings:
        tm = run.timings
        print(
            f"timings: main={t3 - _MAIN_START:.3f}s, imports={t_imports - _MAIN_START:.3f}s, "
            f"build_check={t1 - t_imports:.3f}s, load={tm['load'] + tm['init']:.3f}s, run={tm['run']:.3f}s, "
            f"csv={tm['csv']:.3f}s, summary={run.seconds['run'] - sum(tm.values()):.3f}s, "
            f"plot={run.seconds['plot']:.3f}s"
        )
    return 0 if run.converged else 3


def _cmd_plot(args: argparse.Namespace) -> int:
    from .analysis.case import draw_csv

    out = args.out or str(Path(args.csv).with_suffix(".png"))
    print(f"plot: {draw_csv(args.csv, out, args.l, args.d, args.x_g, args.y_g, args.board_half_width)}")
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from .analysis.case import animate_csv

    out = args.out or str(Path(args.csv).with_suffix(".gif"))
    a = animate_csv(args.csv, out, args.fps, args.speed, args.ball_radius)
    print(f"animation: {a.path} ({a.frames} frames, {a.size[0]} x {a.size[1]} px, {a.seconds:.1f} s)")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from .analysis.report import write_report

    print(f"report: {write_report(args.csv, args.out)}")
    return 0


def _cmd_reference(args: argparse.Namespace) -> int:
    from .analysis.case import reference_run

    _check_steps(args.stop_time, args.step)
    run = reference_run(args.step, args.stop_time, Path(args.out) if args.out else None)
    for line in run.summary.lines():
        print(line)
    if args.out:
        print(f"csv: {args.out}")
    print(f"wall time: {run.seconds:.2f} s")
    return 0 if run.converged else 3


def _cmd_build(args: argparse.Namespace) -> int:
    from .analysis.case import fmu_folder
    from .fmu.build import build_fmus

    for model, path in build_fmus(
        fmu_folder(args.build_dir, args.fmi),
        force=args.force,
        quiet=False,
        fmi=args.fmi,
        host_python=True if args.host_python else None,
    ).items():
        print(f"{model}: {path}")
    return 0


def _cmd_export_ssp(args: argparse.Namespace) -> int:
    from .analysis.case import fmu_folder
    from .analysis.interop import export_scenario_ssp, left_out

    out = Path(args.out) if args.out else None
    if out is None and args.scenario:  # named after its scenario, beside the FMUs: a copied scenario has its own
        out = fmu_folder(Path(args.build_dir), args.fmi) / f"{Path(args.scenario).stem}.ssp"
    ssp = export_scenario_ssp(args.scenario, Path(args.build_dir), out, args.fmi)
    print(f"ssp: {ssp}")
    note = left_out(ssp)
    if note:  # FMI 3.0 arrays: those inputs keep their start values in an SSP tool
        print(f"note: {note}", file=sys.stderr)
    return 0


def _cmd_export_crosscheck(args: argparse.Namespace) -> int:
    from .analysis.case import fmu_folder
    from .analysis.crosscheck import export_crosscheck
    from .fmu.build import build_fmus

    fmus = build_fmus(fmu_folder(Path(args.build_dir), args.fmi), fmi=args.fmi)
    length = {} if args.stop_time is None else {"stop_time": args.stop_time}
    for model, folder in export_crosscheck(args.dir, fmus, fmi=args.fmi, **length).items():
        print(f"{model}: {folder}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from .analysis.case import fmu_folder
    from .analysis.interop import export_scenario_ssp, validate
    from .fmu.build import build_fmus

    build_dir = Path(args.build_dir)
    fmus = [Path(f) for f in args.fmus] if args.fmus else []
    ssps = [Path(f) for f in args.ssp] if args.ssp else []
    if not args.fmus and not args.ssp:  # nothing named: our FMUs (built when stale) and the SSP of them
        fmus = list(build_fmus(fmu_folder(build_dir, args.fmi), fmi=args.fmi).values())
        ssps = [export_scenario_ssp(None, build_dir, fmi=args.fmi)]
    n_problems = 0
    for path, problems in validate(fmus, ssps):
        print(f"{path}: {'ok' if not problems else f'{len(problems)} problem(s)'}")
        for p in problems:
            print(f"  {p}")
        n_problems += len(problems)
    return 0 if n_problems == 0 else 1


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .analysis import sweep as sweeps

    sw = sweeps.load(args.sweep)
    out = Path(args.out) if args.out else Path("results") / f"{sw.name}.parquet"
    tls = (args.tls_ca, args.tls_cert, args.tls_key)
    if any(tls) and not all(tls):
        raise ValueError("--tls-ca, --tls-cert and --tls-key go together (the client's CA, certificate and key)")
    if any(tls) and not args.scheduler:
        raise ValueError(
            "--tls-ca, --tls-cert and --tls-key are for a running scheduler: give --scheduler tls://HOST:PORT"
        )
    done = len(sweeps.read_rows(out.with_suffix(".csv"))) if args.resume else 0
    long = sweeps.announcement(sw, args.workers, args.scheduler, done)
    if long:
        print(f"sweep: {long}", file=sys.stderr, flush=True)
    where = args.scheduler or f"a local cluster of {args.workers} worker process(es)"
    print(f"{sw.source}: {len(sw.runs())} runs on {where}; rows to {out.with_suffix('.csv')} as they finish")
    t0 = time.perf_counter()
    rows = sweeps.run_sweep(
        sw,
        Path(args.build_dir),
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        resume=args.resume,
        progress=sys.stderr.isatty(),
        keep_runs=Path(args.keep_runs).resolve() if args.keep_runs else None,
        run_timeout=args.run_timeout,
        tls=tls if all(tls) else None,
    )
    for line in sweeps.summary_lines(rows) + (sweeps.table_lines(rows) if args.table else []):
        print(line)
    print(f"results: {out} and {out.with_suffix('.csv')}   wall time: {time.perf_counter() - t0:.1f} s")
    return 0


def _cmd_sweep_plot(args: argparse.Namespace) -> int:
    from .analysis.sweep import plot_results

    out = args.out or str(Path(args.results).with_suffix(".png"))
    maps = [tuple(m.split(",")) for m in args.map] if args.map else None
    if maps and any(len(m) != 2 for m in maps):
        raise ValueError(f"--map takes two columns, X,Y (got {args.map})")
    print(f"plot: {plot_results(args.results, out, args.x, args.y, maps)}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from .analysis import compare

    starts = compare.QUICK_STARTS if args.quick else args.starts
    print(
        f"compare{' --quick' if args.quick else ''}: {compare.announcement(starts, args.workers)}",
        file=sys.stderr,
        flush=True,
    )
    md, png, text = compare.write(Path(args.out), starts, args.workers)
    print(text, end="")
    print(f"table: {md}\nfigure: {png}")
    return 0


def _one_of(names) -> Callable[[str], str]:
    """An argument type: one of `names` (nargs="*" with choices refuses an empty list on Python 3.11)."""

    def check(text: str) -> str:
        if text not in names:
            raise argparse.ArgumentTypeError(f"{text!r}: not one of {', '.join(names)}")
        return text

    return check


def _cmd_docs_figures(args: argparse.Namespace) -> int:
    from .analysis.figures import DEFAULT_OUT, FIGURES, QUICK_OUT, announcement, make_figures

    names = args.figures or list(FIGURES)
    out = Path(args.out) if args.out else QUICK_OUT if args.quick else DEFAULT_OUT
    print(
        f"docs-figures{' --quick' if args.quick else ''}: {announcement(names, args.workers, args.quick)}",
        file=sys.stderr,
        flush=True,
    )
    make_figures(names, out, Path(args.build_dir), args.workers, quick=args.quick)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .analysis.bench import run, sweep_memory

    if args.sweep_runs:
        from .fmu.build import build_fmus

        build_fmus(Path(args.build_dir))
        sweep_memory(Path(args.build_dir), runs=args.sweep_runs, every=max(1, args.sweep_runs // 10))
        return 0
    run(Path(args.build_dir), repeats=args.repeats, n_steps=args.steps, cold=args.cold, plot=not args.no_plot)
    return 0


def _add_fmi(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--fmi",
        type=int,
        choices=[2, 3],
        default=2,
        help="FMI version of the built-in FMUs: 2 "
        "(pythonfmu, in BUILD_DIR) or 3 (pythonfmu3, in BUILD_DIR/fmi3); default 2",
    )


def _add_build_dir(p: argparse.ArgumentParser, *aliases: str) -> None:
    p.add_argument(
        "--build-dir",
        *aliases,
        type=_output_folder,
        default=str(DEFAULT_BUILD),
        help=f"where the FMUs are built (default {DEFAULT_BUILD})",
    )


def _add_simulate(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="co-simulate a scenario (default: the paper case) and write CSV and a plot",
        description="Co-simulate the FMUs of a scenario with the fixed-step master, stream the outputs to "
        "CSV and draw the plot. Built-in FMUs are built first when missing or stale. Without "
        "SCENARIO the built-in paper case runs (goal (0, 0.35) m, h = 1 ms, 30 s).",
    )
    p.add_argument(
        "scenario", nargs="?", type=_input_file, help="scenario TOML file (default: the built-in paper case)"
    )
    _add_fmi(p)
    p.add_argument("--stop-time", type=_number(0, unit="s"), help="simulated time, s (default from the scenario: 30)")
    p.add_argument(
        "--step", type=_number(0, unit="s"), help="communication step h, s (default from the scenario: 0.001)"
    )
    p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], help="coupling (default gauss-seidel)")
    p.add_argument(
        "--order",
        metavar="INST,INST",
        type=_text("instance names, e.g. plant,controller"),
        help="Gauss-Seidel stepping order, e.g. plant,controller (default from the scenario: controller,plant)",
    )
    p.add_argument("--every", type=_whole(1, MAX_STEPS), help="log every N-th communication point (default 1)")
    p.add_argument(
        "--out",
        type=_output_file(".csv"),
        help="CSV file (default: the scenario's [output] csv, else "
        "results/NAME.csv, NAME the scenario file's name: results/paper.csv for the paper case)",
    )
    p.add_argument(
        "--plot",
        type=_output_file(*PLOT_SUFFIXES),
        help="PNG, PDF or SVG file (default: the scenario's [output] plot, else the CSV's name with .png)",
    )
    p.add_argument("--no-plot", action="store_true", help="do not draw the plot")
    p.add_argument(
        "--set",
        action="append",
        metavar="INST.VAR=VALUE",
        type=_text("INST.VAR=VALUE"),
        help="override a start value, e.g. --set plant.xb0=0.01 (repeatable)",
    )
    _add_build_dir(p)
    p.add_argument(
        "--timings", action="store_true", help="print where the wall time went (imports, load, run, csv, plot)"
    )
    p.add_argument(
        "--animate",
        nargs="?",
        const="auto",
        metavar="FILE",
        type=_animation_file,
        help="after the run, write its animation to FILE (.gif or .mp4; default: the CSV's name with .gif)",
    )
    _add_animation_options(p)
    p.add_argument(
        "--checkpoint", metavar="FILE", type=_output_file(), help="write the FMU states at the end of the run to FILE"
    )
    p.add_argument(
        "--resume",
        metavar="FILE",
        type=_input_file,
        help="continue the run saved in FILE (by --checkpoint) up to the stop time; "
        "the CSV then holds the rows after the checkpoint",
    )
    p.set_defaults(func=_cmd_simulate)


def _add_plot_and_reference(sub) -> None:
    p = sub.add_parser(
        "plot",
        help="draw the figure of a run from its CSV",
        description="Draw ball and board offsets, theta_e, joint speeds, |chi| and the plane view "
        "with the pantograph at start and end, from a CSV of `simulate` or `reference`.",
    )
    p.add_argument("csv", type=_input_file, help="CSV file written by `ballplate simulate` or `ballplate reference`")
    p.add_argument("--out", type=_output_file(*PLOT_SUFFIXES), help="PNG file (default: the CSV's name with .png)")
    p.add_argument(
        "--l", type=_number(0, 10, unit="m"), help="link length for drawing the pantograph, m (default: the plant's)"
    )
    p.add_argument(
        "--d",
        type=_number(0, 10, low_open=False, unit="m"),
        help="distance between the arm roots, m (default: the plant's)",
    )
    p.add_argument("--x-g", type=_number(-10, 10, unit="m"), help="goal x, m (default: the controller's)")
    p.add_argument("--y-g", type=_number(-10, 10, unit="m"), help="goal y, m (default: the controller's)")
    p.add_argument(
        "--board-half-width", type=_number(0, 10, unit="m"), help="board half-width, m (default: the plant's)"
    )
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser(
        "reference",
        help="run the paper case in the in-process reference loop (no FMI)",
        description="Run the paper case with the pure-Python plant and controller (no FMI).",
    )
    p.add_argument("--stop-time", type=_number(0, unit="s"), default=30.0, help="simulated time, s (default 30)")
    p.add_argument(
        "--step", type=_number(0, unit="s"), default=1e-3, help="controller sample time h, s (default 0.001)"
    )
    p.add_argument("--out", type=_output_file(".csv"), help="write the trajectory to this CSV file")
    p.set_defaults(func=_cmd_reference)


def _add_animation_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--fps",
        type=_number(0.01, 100, low_open=False),
        default=20.0,
        help="frames per second of the animation (default 20)",
    )  # a GIF holds a frame 655 s at most
    p.add_argument(
        "--speed",
        type=_number(0.001, 1000, low_open=False),
        default=1.0,
        help="simulated seconds per second of the animation (default 1)",
    )


def _add_animate_and_report(sub) -> None:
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
        type=_input_file,
        help="CSV of a run (`simulate`, `reference`, a sweep's kept run; also NAME.partial.csv)",
    )
    p.add_argument("--out", type=_animation_file, help="GIF or MP4 file (default: the CSV's name with .gif)")
    _add_animation_options(p)
    p.add_argument("--ball-radius", type=_number(0, 1, unit="m"), help="drawn radius of the ball, m (default 0.02)")
    p.set_defaults(func=_cmd_animate)

    p = sub.add_parser(
        "report",
        help="write a one-page HTML report of a run (self-contained)",
        description="One HTML file with the images embedded: the summary, the figure, the animation "
        "(10 frames per s at 2 x real time), the scenario and the FMUs used (from "
        "NAME.run.json beside the CSV).",
    )
    p.add_argument("csv", type=_input_file, help="CSV of a run")
    p.add_argument("--out", type=_output_file(".html", ".htm"), help="HTML file (default: the CSV's name with .html)")
    p.set_defaults(func=_cmd_report)


def _add_fmu_commands(sub) -> None:
    p = sub.add_parser(
        "build",
        help="build BallPlatePlant.fmu and TimeStateController.fmu (only when stale)",
        description="Build both FMUs with pythonfmu, bundling what runs inside them (ballplate.model "
        "and the adapter base). By default they are self-contained: each carries its "
        "Python runtime and needs no Python on the host (x86_64 Linux with the glibc "
        "named in its documentation/externalDependencies.txt). An FMU is rebuilt only "
        "when what goes into it changed; other commands keep the kind that is built.",
    )
    _add_build_dir(p, "--dest")  # --dest: the older spelling
    _add_fmi(p)
    p.add_argument("--force", action="store_true", help="rebuild even when up to date")
    p.add_argument(
        "--host-python",
        action="store_true",
        help="make FMUs that run in a Python 3.11+ of the host instead (smaller; needsExecutionTool=true); "
        "also what the build makes, with a warning, when its Python has no shared libpython",
    )
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser(
        "export-ssp",
        help="write an SSP 1.0 package of the coupled system (both FMUs inside)",
        description="Write SystemStructure.ssd (components, connectors with units, connections, "
        "the scenario's start values, default experiment with the step) and both FMUs "
        "into one .ssp, for SSP importers such as libcosim and fmpy.ssp (these step "
        "Jacobi-style; the controller detects that its command acts one step late).",
    )
    p.add_argument(
        "scenario", nargs="?", type=_input_file, help="scenario TOML file (default: the built-in paper case)"
    )
    p.add_argument(
        "--out",
        type=_output_file(".ssp"),
        help="SSP file (default beside the FMUs, BUILD_DIR/ or "
        "BUILD_DIR/fmi3/ with --fmi 3: BallPlate.ssp for the paper case, NAME.ssp for a scenario file "
        "NAME.toml)",
    )
    _add_fmi(p)
    _add_build_dir(p)
    p.set_defaults(func=_cmd_export_ssp)

    p = sub.add_parser(
        "export-crosscheck",
        help="write FMI cross-check artefacts (_in.csv, _ref.csv, _ref.opt) per FMU",
        description="Write DIR/fmus/{2.0|3.0}/cs/{platform}/ballplate/{version}/{Model}/ with "
        "{Model}.fmu, {Model}_in.csv, {Model}_ref.csv, {Model}_ref.opt and ReadMe.md for "
        "both FMUs, per the FMI cross-check rules (every file but the FMU under 1 MB; "
        "python -m fmpy.cross_check.validate_vendor_repo DIR finds no problem). The "
        "signals come from the paper case run by the library at the FMUs' step of 1 ms; "
        "the references hold a row every 10 ms or more, at most 1000.",
    )
    p.add_argument("dir", type=_output_folder, help="output folder")
    _add_fmi(p)
    p.add_argument(
        "--stop-time",
        type=_number(0, 1000, unit="s"),
        default=None,
        help="length of the signals, s (default 12: the paper case settles at 9.524 s)",
    )
    _add_build_dir(p)
    p.set_defaults(func=_cmd_export_crosscheck)

    p = sub.add_parser(
        "validate",
        help="run fmpy's validation on the FMUs and the SSP schema check on the SSP",
        description="Validate FMUs with fmpy.validation.validate_fmu and SSPs against the SSP 1.0 "
        "schema (fmpy.ssp); print every problem. Default: both built-in FMUs and "
        "BUILD_DIR/BallPlate.ssp (written first from those FMUs). Exit 1 if any problem.",
    )
    p.add_argument("--fmu", dest="fmus", action="append", type=_input_file, help="an FMU to validate (repeatable)")
    p.add_argument("--ssp", action="append", type=_input_file, help="an SSP to validate (repeatable)")
    _add_fmi(p)
    _add_build_dir(p)
    p.set_defaults(func=_cmd_validate)


BUILTIN_SWEEPS = ", ".join(
    sorted(p.stem for p in (Path(__file__).resolve().parent / "analysis" / "sweeps").glob("*.toml"))
)


def _add_sweeps_and_bench(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help=f"run a sweep of co-simulations on Dask (built-in: {BUILTIN_SWEEPS})",
        description="Run every run of a sweep file (grids and seeded random samples over start "
        "values of either FMU and the step) as a full co-simulation in Dask worker "
        "processes, one row of metrics per run. Rows go to NAME.csv as they finish "
        "and to NAME.parquet at the end; --resume skips runs already in the CSV. A sweep "
        "of more than about 30 s prints how many runs and about how long they take on "
        "stderr before it starts.",
    )
    p.add_argument(
        "sweep", type=_sweep_file, help=f"sweep TOML file, or the name of a built-in sweep ({BUILTIN_SWEEPS})"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        type=_scheduler_address,
        help="a running Dask scheduler, e.g. tcp://host:8786 or tls://host:8786 (default: a local cluster)",
    )
    p.add_argument("--tls-ca", metavar="FILE", type=_input_file, help="the CA certificate of a tls:// scheduler")
    p.add_argument(
        "--tls-cert", metavar="FILE", type=_input_file, help="this client's certificate for a tls:// scheduler"
    )
    p.add_argument("--tls-key", metavar="FILE", type=_input_file, help="the key of that certificate")
    p.add_argument(
        "--run-timeout",
        metavar="SECONDS",
        type=_number(0, low_open=False, unit="s"),
        help="wall-time limit of each run; a run past it is stopped and is a row with the error "
        "'timed out after N s' (default: 10 x the run's simulated time, at least 60 s; 0: none)",
    )
    p.add_argument(
        "--workers", type=_whole(1, 256), default=2, help="worker processes of the local cluster (default 2)"
    )
    p.add_argument(
        "--out",
        type=_output_file(".parquet"),
        help="Parquet file (default results/NAME.parquet; the CSV is next to it)",
    )
    p.add_argument("--resume", action="store_true", help="keep the rows already in the CSV and run only the others")
    p.add_argument("--table", action="store_true", help="also print a Markdown table of every run")
    p.add_argument(
        "--keep-runs",
        metavar="DIR",
        type=_output_folder,
        help="also write each run's CSV (run-N.csv, or run-N.partial.csv for "
        "a failed run) and its run information to DIR, to replay or animate it (DIR must be on a disk the "
        "workers share)",
    )
    _add_build_dir(p)
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser(
        "sweep-plot",
        help="draw the maps or the distributions of a sweep's results",
        description="From a sweep's Parquet or CSV. A gridded sweep (e.g. imperfections): maps of the "
        "worst final |chi| over pairs of grid axes, failed runs marked. Otherwise: time to "
        "converge over two swept start values (failures marked with x) and histograms.",
    )
    p.add_argument("results", type=_input_file, help="results of `ballplate sweep` (.parquet or .csv)")
    p.add_argument(
        "--x", type=_text("a column name"), help="column for the horizontal axis (default: the first swept one)"
    )
    p.add_argument(
        "--y", type=_text("a column name"), help="column for the vertical axis (default: the second swept one)"
    )
    p.add_argument(
        "--map",
        action="append",
        metavar="X,Y",
        type=_text("two column names, X,Y"),
        help="draw a map of the worst final |chi| over columns X and Y (repeat for more maps; default for "
        "a gridded sweep: consecutive pairs of its grid axes)",
    )
    p.add_argument("--out", type=_output_file(*PLOT_SUFFIXES), help="PNG file (default: next to the results)")
    p.set_defaults(func=_cmd_sweep_plot)

    p = sub.add_parser(
        "compare",
        help="the three turn rules side by side: nominal start and robustness box",
        description="Run the nominal start and the starts of the robustness sweep in the in-process "
        "loop under each turn rule (paper, predictive, scheduled); write a Markdown table "
        "(times, switches, peak tau and speeds, smallest margin, ball offset) and a figure. "
        "Before it starts, it prints how many runs and about how long they take on stderr.",
    )
    starts = p.add_mutually_exclusive_group()
    starts.add_argument(
        "--starts",
        type=_whole(1, 400),
        help="how many starts of the robustness box (default: all 400: 1203 runs, minutes)",
    )
    starts.add_argument(
        "--quick",
        action="store_true",
        help="the first 20 starts of the box only: 63 runs instead of 1203, seconds (the same as --starts 20)",
    )
    p.add_argument("--workers", type=_whole(1, 256), default=2, help="worker processes (default 2)")
    p.add_argument(
        "--out", type=_output_folder, default="results", help="folder for compare.md and compare.png (default results)"
    )
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser(
        "bench",
        help="measure the co-simulation against the FMI call floor and the in-process loop",
        description="Print a table of medians: raw FMI loop on pass-through FMUs (the floor), our "
        "master on them, the in-process loop, the co-simulation of the paper case, "
        "fmpy.simulate_fmu, and the cold start of `ballplate simulate`.",
    )
    p.add_argument("--repeats", type=_whole(1, 1000), default=5, help="runs per figure (default 5)")
    p.add_argument(
        "--steps",
        type=_whole(5, 10**7),
        default=10000,
        help="steps per run (default 10000, the active 10 s; fmpy.simulate_fmu runs a fifth of them)",
    )
    p.add_argument(
        "--cold", type=_whole(0, 100), default=3, help="fresh `ballplate simulate` processes timed (default 3)"
    )
    p.add_argument("--no-plot", action="store_true", help="time the cold start without drawing the plot")
    p.add_argument(
        "--sweep-runs",
        type=_whole(0, 100_000),
        default=0,
        metavar="N",
        help="instead: N short runs one after another as one sweep worker runs them, with the worker's "
        "and its runner child's resident memory every N/10 runs (e.g. 1000)",
    )
    _add_build_dir(p)
    p.set_defaults(func=_cmd_bench)

    from .analysis.figures import DEFAULT_OUT, FIGURES, QUICK_OUT

    p = sub.add_parser(
        "docs-figures",
        help="make the figures of the documentation and the README from runs",
        description="Run what each figure shows through the FMUs and our master and draw it: "
        "paper (the paper case, seconds), imperfections (960 sweep runs, minutes), "
        "lag-mismatch (36 runs). Default: all of them. Before it starts, "
        "it prints how many runs and about how long they take on stderr.",
    )
    p.add_argument(
        "figures",
        nargs="*",
        type=_one_of(FIGURES),
        metavar="FIGURE",
        help=f"which figures ({', '.join(FIGURES)}; default all)",
    )
    p.add_argument(
        "--out", type=_output_folder, help=f"folder for the figures (default {DEFAULT_OUT}; with --quick {QUICK_OUT})"
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="fewer runs, for a look: each sweep at the first and last "
        f"value of each grid axis (37 runs in all instead of 997), into {QUICK_OUT} unless --out",
    )
    p.add_argument("--workers", type=_whole(1, 256), default=2, help="worker processes for the sweeps (default 2)")
    _add_build_dir(p)
    p.set_defaults(func=_cmd_docs_figures)


# exit codes each command can give, shown in its --help (the default: _EXITS_OF_ANY)
_RUN_EXITS = "0 converged, 1 error, 2 bad command line, 3 completed without converging"
_EXITS = {
    "simulate": _RUN_EXITS,
    "reference": _RUN_EXITS,
    "validate": "0 no problem, 1 a problem found (each printed) or an error, 2 bad command line",
}
_EXITS_OF_ANY = "0 success, 1 error, 2 bad command line"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="ballplate",
        description="Time-state control of a ball between a floor and a board: FMI 2.0 and 3.0 co-simulation "
        "components (plant, controller), a fixed-step master, plots.",
        epilog=f"{EXIT_CODES} Every error is one line on stderr; --debug (or BALLPLATE_DEBUG=1) adds the "
        "traceback of an unexpected one.",
    )
    parser.add_argument("--version", action="version", version=f"ballplate {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an unexpected error (also BALLPLATE_DEBUG=1)"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_simulate(sub)
    _add_plot_and_reference(sub)
    _add_animate_and_report(sub)
    _add_fmu_commands(sub)
    _add_sweeps_and_bench(sub)
    for name, p in sub.choices.items():
        p.epilog = f"Exit codes: {_EXITS.get(name, _EXITS_OF_ANY)}."
        for action in p._actions:
            _show_range(action)
    return parser


def _show_range(action: argparse.Action) -> None:
    """Add the range a number option allows to its help: "(default 2)" becomes "(default 2; 1 to 256)"."""
    if not isinstance(action.type, (_Number, _Whole)) or not action.help:
        return
    allowed = action.type.allowed()
    action.help = f"{action.help[:-1]}; {allowed})" if action.help.endswith(")") else f"{action.help} ({allowed})"


def _debug(args: argparse.Namespace | None) -> bool:
    return bool(getattr(args, "debug", False)) or os.environ.get("BALLPLATE_DEBUG", "") not in ("", "0")


def main(argv: list[str] | None = None) -> int:
    """Run one command; its exit code. Never raises (but for KeyboardInterrupt, as 130)."""
    global _MAIN_START
    _MAIN_START = time.perf_counter()
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a bad command line (2), already printed
        return exc.code if isinstance(exc.code, int) else 2
    from .cosim.system import MasterError
    from .fmu.build import BuildError
    from .model.pantograph import KinematicsError

    warnings.formatwarning = lambda message, category, *_, **__: f"ballplate: warning: {message}\n"  # one line

    try:
        return args.func(args)
    except (
        MasterError,
        KinematicsError,
        BuildError,
        ValueError,
        OSError,
    ) as exc:  # Sweep-, Scenario-, AnimationError: ValueErrors
        print(f"ballplate {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: still one line, with the traceback only on request
        if _debug(args):
            traceback.print_exc()
        where = "" if _debug(args) else " (--debug or BALLPLATE_DEBUG=1 shows the traceback)"
        print(f"ballplate {args.command}: error: unexpected {type(exc).__name__}: {exc}{where}", file=sys.stderr)
        return 1
