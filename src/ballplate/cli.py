"""Command-line interface: `ballplate COMMAND ...` (also `python -m ballplate`)."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

DEFAULT_BUILD = Path("build")


def _cmd_reference(args: argparse.Namespace) -> int:
    from . import reference
    from .results import write_trajectory_csv

    t0 = time.perf_counter()
    result = reference.run(h=args.step, t_stop=args.stop_time)
    wall = time.perf_counter() - t0
    if args.out:
        write_trajectory_csv(result.trajectory, Path(args.out))
    tr = result.trajectory
    print(f"converged: {result.converged}  t(|chi|<=1e-6) = {tr.time_to(1e-6):.3f} s  "
          f"switches = {int(tr['switches'][-1])}  wall = {wall:.2f} s")
    return 0 if result.converged else 1


def _cmd_build(args: argparse.Namespace) -> int:
    from .build import build_fmus

    for model, path in build_fmus(args.dest, force=args.force, quiet=False).items():
        print(f"{model}: {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ballplate",
        description="Time-state control of a ball between a floor and a board: models, FMUs and co-simulation.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("reference", help="run the paper case in the in-process reference loop (no FMI)",
                       description="Run the paper case with the pure-Python plant and controller (no FMI).")
    p.add_argument("--stop-time", type=float, default=30.0, help="simulated time, s (default 30)")
    p.add_argument("--step", type=float, default=1e-3, help="controller sample time h, s (default 0.001)")
    p.add_argument("--out", help="write the trajectory to this CSV file")
    p.set_defaults(func=_cmd_reference)

    p = sub.add_parser("build", help="build BallPlatePlant.fmu and TimeStateController.fmu (only when stale)",
                       description="Build both FMUs with pythonfmu, bundling the ballplate package in each. "
                                   "An FMU is rebuilt only when its adapter, the package or pythonfmu changed.")
    p.add_argument("--dest", default=str(DEFAULT_BUILD), help=f"output folder (default {DEFAULT_BUILD})")
    p.add_argument("--force", action="store_true", help="rebuild even when up to date")
    p.set_defaults(func=_cmd_build)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
