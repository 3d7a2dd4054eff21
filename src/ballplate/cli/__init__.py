"""Command-line interface: `ballplate COMMAND ...` (also `python -m ballplate`).

Each command parses its arguments and makes one call into ballplate.analysis (or fmu.build);
what it prints on stdout is the result. Every bad argument or file ends in one line on stderr,
`ballplate COMMAND: error: ...`, never a traceback (`--debug` or BALLPLATE_DEBUG=1 shows it for
an unexpected error). What a command says before a long wait is one line on stderr too, after the
command's name (`sweep: 400 runs ...`, `simulate: building BallPlatePlant.fmu and ...`). Exit codes
(exits.py): 0 success (and, for runs, converged), 1 error, 2 a bad command line (an unknown option,
a value out of range), 3 a run that completed but did not converge.

The commands, each parser beside its handler: simulate.py (simulate, plot, reference, animate,
report), export.py (build, export-ssp, export-crosscheck, validate), sweep.py (sweep, sweep-plot,
compare), bench.py (bench, docs-figures); args.py holds the argument types they share.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
import time
import traceback
import warnings

from .. import __version__
from . import bench, export, simulate, sweep
from .args import Parser, show_range
from .exits import BAD_COMMAND_LINE, ERROR, EXIT_CODES, INTERRUPTED, epilog

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The parser of `ballplate` and of every command, each --help ending in its exit codes."""
    parser = Parser(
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
    for commands in (simulate, export, sweep, bench):
        commands.add_parsers(sub)
    for name, p in sub.choices.items():
        p.epilog = epilog(name)
        for action in p._actions:
            show_range(action)
    return parser


def _debug(args: argparse.Namespace | None) -> bool:
    """Whether to show the traceback of an unexpected error: --debug, or BALLPLATE_DEBUG set and not 0."""
    return bool(getattr(args, "debug", False)) or os.environ.get("BALLPLATE_DEBUG", "") not in ("", "0")


@contextlib.contextmanager
def _say_builds(command: str):
    """While a command runs: the build's "building ..." line (fmu.build logs it) as one line on stderr,
    `COMMAND: building ...`, before the FMUs are built."""
    log = logging.getLogger("ballplate.fmu.build")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"{command}: %(message)s"))
    level, propagate = log.level, log.propagate
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
    try:
        yield
    finally:
        log.removeHandler(handler)
        log.setLevel(level)
        log.propagate = propagate


def main(argv: list[str] | None = None) -> int:
    """Run one command; its exit code. Never raises (but for KeyboardInterrupt, as 130)."""
    started = time.perf_counter()  # s, for simulate --timings
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a bad command line (2), already printed
        return exc.code if isinstance(exc.code, int) else BAD_COMMAND_LINE
    args.main_start = started
    from ..cosim.system import MasterError
    from ..fmu.build import BuildError
    from ..model.pantograph import KinematicsError

    warnings.formatwarning = lambda message, category, *_, **__: f"ballplate: warning: {message}\n"  # one line

    try:
        with _say_builds(args.command):
            return args.func(args)
    except (
        MasterError,
        KinematicsError,
        BuildError,
        ValueError,
        OSError,
    ) as exc:  # Sweep-, Scenario-, AnimationError: ValueErrors
        print(f"ballplate {args.command}: error: {exc}", file=sys.stderr)
        return ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return INTERRUPTED
    except Exception as exc:  # a bug: still one line, with the traceback only on request
        if _debug(args):
            traceback.print_exc()
        where = "" if _debug(args) else " (--debug or BALLPLATE_DEBUG=1 shows the traceback)"
        print(f"ballplate {args.command}: error: unexpected {type(exc).__name__}: {exc}{where}", file=sys.stderr)
        return ERROR
