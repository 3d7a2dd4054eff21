"""The sweep commands: sweep (many co-simulations on Dask), sweep-plot (its maps and
distributions) and compare (the three turn rules over the robustness box)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..analysis import builtin_sweeps
from .args import (
    PLOT_SUFFIXES,
    add_build_dir,
    add_native,
    input_file,
    number,
    output_file,
    output_folder,
    scheduler_address,
    sweep_file,
    text,
    whole,
)
from .exits import OK


def add_parsers(sub) -> None:
    """Add sweep, sweep-plot and compare to the subparsers `sub`, in that order."""
    _add_sweep(sub)
    _add_sweep_plot(sub)
    _add_compare(sub)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..analysis import sweep as sweeps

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
        native=args.native,
    )
    for line in sweeps.summary_lines(rows) + (sweeps.table_lines(rows) if args.table else []):
        print(line)
    print(f"results: {out} and {out.with_suffix('.csv')}   wall time: {time.perf_counter() - t0:.1f} s")
    return OK


def _cmd_sweep_plot(args: argparse.Namespace) -> int:
    from ..analysis.sweep import plot_results

    out = args.out or str(Path(args.results).with_suffix(".png"))
    maps = [tuple(m.split(",")) for m in args.map] if args.map else None
    if maps and any(len(m) != 2 for m in maps):
        raise ValueError(f"--map takes two columns, X,Y (got {args.map})")
    print(f"plot: {plot_results(args.results, out, args.x, args.y, maps)}")
    return OK


def _cmd_compare(args: argparse.Namespace) -> int:
    from ..analysis import compare

    starts = compare.QUICK_STARTS if args.quick else args.starts
    print(
        f"compare{' --quick' if args.quick else ''}: {compare.announcement(starts, args.workers)}",
        file=sys.stderr,
        flush=True,
    )
    md, png, lines = compare.write(Path(args.out), starts, args.workers)
    print(lines, end="")
    print(f"table: {md}\nfigure: {png}")
    return OK


def _add_sweep(sub) -> None:
    names = ", ".join(builtin_sweeps.names())
    p = sub.add_parser(
        "sweep",
        help=f"run a sweep of co-simulations on Dask (built-in: {names})",
        description="Run every run of a sweep file (grids and seeded random samples over start "
        "values of either FMU and the step) as a full co-simulation in Dask worker "
        "processes, one row of metrics per run. Rows go to NAME.csv as they finish "
        "and to NAME.parquet at the end; --resume skips runs already in the CSV. A sweep "
        "of more than about 30 s prints how many runs and about how long they take on "
        "stderr before it starts.",
    )
    p.add_argument("sweep", type=sweep_file, help=f"sweep TOML file, or the name of a built-in sweep ({names})")
    _add_scheduler(p)
    p.add_argument(
        "--run-timeout",
        metavar="SECONDS",
        type=number(0, low_open=False, unit="s"),
        help="wall-time limit of each run; a run past it is stopped and is a row with the error "
        "'timed out after N s' (default: 10 x the run's simulated time, at least 60 s; 0: none)",
    )
    p.add_argument("--workers", type=whole(1, 256), default=2, help="worker processes of the local cluster (default 2)")
    p.add_argument(
        "--out",
        type=output_file(".parquet"),
        help="Parquet file (default results/NAME.parquet; the CSV is next to it)",
    )
    p.add_argument("--resume", action="store_true", help="keep the rows already in the CSV and run only the others")
    p.add_argument("--table", action="store_true", help="also print a Markdown table of every run")
    p.add_argument(
        "--keep-runs",
        metavar="DIR",
        type=output_folder,
        help="also write each run's CSV (run-N.csv, or run-N.partial.csv for "
        "a failed run) and its run information to DIR, to replay or animate it (DIR must be on a disk the "
        "workers share)",
    )
    add_native(p)
    add_build_dir(p)
    p.set_defaults(func=_cmd_sweep)


def _add_scheduler(p: argparse.ArgumentParser) -> None:
    """Add sweep's --scheduler and the --tls-ca, --tls-cert and --tls-key of a tls:// one."""
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        type=scheduler_address,
        help="a running Dask scheduler, e.g. tcp://host:8786 or tls://host:8786 (default: a local cluster)",
    )
    p.add_argument("--tls-ca", metavar="FILE", type=input_file, help="the CA certificate of a tls:// scheduler")
    p.add_argument(
        "--tls-cert", metavar="FILE", type=input_file, help="this client's certificate for a tls:// scheduler"
    )
    p.add_argument("--tls-key", metavar="FILE", type=input_file, help="the key of that certificate")


def _add_sweep_plot(sub) -> None:
    p = sub.add_parser(
        "sweep-plot",
        help="draw the maps or the distributions of a sweep's results",
        description="From a sweep's Parquet or CSV. A gridded sweep (e.g. imperfections): maps of the "
        "worst final |chi| over pairs of grid axes, failed runs marked. Otherwise: time to "
        "converge over two swept start values (failures marked with x) and histograms.",
    )
    p.add_argument("results", type=input_file, help="results of `ballplate sweep` (.parquet or .csv)")
    p.add_argument(
        "--x", type=text("a column name"), help="column for the horizontal axis (default: the first swept one)"
    )
    p.add_argument(
        "--y", type=text("a column name"), help="column for the vertical axis (default: the second swept one)"
    )
    p.add_argument(
        "--map",
        action="append",
        metavar="X,Y",
        type=text("two column names, X,Y"),
        help="draw a map of the worst final |chi| over columns X and Y (repeat for more maps; default for "
        "a gridded sweep: consecutive pairs of its grid axes)",
    )
    p.add_argument("--out", type=output_file(*PLOT_SUFFIXES), help="PNG file (default: next to the results)")
    p.set_defaults(func=_cmd_sweep_plot)


def _add_compare(sub) -> None:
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
        type=whole(1, 400),
        help="how many starts of the robustness box (default: all 400: 1203 runs, minutes)",
    )
    starts.add_argument(
        "--quick",
        action="store_true",
        help="the first 20 starts of the box only: 63 runs instead of 1203, seconds (the same as --starts 20)",
    )
    p.add_argument("--workers", type=whole(1, 256), default=2, help="worker processes (default 2)")
    p.add_argument(
        "--out", type=output_folder, default="results", help="folder for compare.md and compare.png (default results)"
    )
    p.set_defaults(func=_cmd_compare)
