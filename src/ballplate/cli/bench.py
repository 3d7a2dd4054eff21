"""The measuring and documentation commands: bench (the co-simulation against the FMI call floor)
and docs-figures (the figures of the documentation, from runs)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .args import add_build_dir, one_of, output_folder, whole
from .exits import OK


def add_parsers(sub) -> None:
    """Add bench and docs-figures to the subparsers `sub`, in that order."""
    _add_bench(sub)
    _add_docs_figures(sub)


def _cmd_bench(args: argparse.Namespace) -> int:
    from ..analysis.bench import run, sweep_memory

    if args.sweep_runs:  # (the sweep builds the FMUs when stale)
        sweep_memory(Path(args.build_dir), runs=args.sweep_runs, every=max(1, args.sweep_runs // 10))
        return OK
    if args.native:
        from ..analysis.bench import run_native

        run_native(Path(args.build_dir), repeats=args.repeats, n_steps=args.steps, callgrind=not args.no_callgrind)
        return OK
    run(
        Path(args.build_dir),
        repeats=args.repeats,
        n_steps=args.steps,
        cold=args.cold,
        plot=not args.no_plot,
        callgrind_pythonfmu=args.callgrind_pythonfmu,
        callgrind=not args.no_callgrind,
        native_sweep=args.native_sweep,
    )
    return OK


def _cmd_docs_figures(args: argparse.Namespace) -> int:
    from ..analysis.figures import DEFAULT_OUT, FIGURES, QUICK_OUT, announcement, make_figures

    names = args.figures or list(FIGURES)
    out = Path(args.out) if args.out else QUICK_OUT if args.quick else DEFAULT_OUT
    print(
        f"docs-figures{' --quick' if args.quick else ''}: {announcement(names, args.workers, args.quick)}",
        file=sys.stderr,
        flush=True,
    )
    make_figures(names, out, Path(args.build_dir), args.workers, quick=args.quick)
    return OK


def _add_bench(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="measure the co-simulation against the FMI call floor and the in-process loop",
        description="Print a table of medians: raw FMI loop on pass-through FMUs (the floor), our "
        "master on them, the in-process loop, the co-simulation of the paper case, "
        "fmpy.simulate_fmu, and the cold start of `ballplate simulate`.",
    )
    p.add_argument("--repeats", type=whole(1, 1000), default=5, help="runs per figure (default 5)")
    p.add_argument(
        "--steps",
        type=whole(5, 10**7),
        default=10000,
        help="steps per run (default 10000, the active 10 s; fmpy.simulate_fmu runs a fifth of them)",
    )
    p.add_argument(
        "--cold", type=whole(0, 100), default=3, help="fresh `ballplate simulate` processes timed (default 3)"
    )
    p.add_argument("--no-plot", action="store_true", help="time the cold start without drawing the plot")
    p.add_argument(
        "--no-callgrind", action="store_true", help="leave out the native pair's instruction counts (line 7)"
    )
    p.add_argument(
        "--native-sweep",
        type=whole(0, 400),
        default=6,
        metavar="N",
        help="robustness runs timed with each kind, one after another (line 9; default 6; 0: none)",
    )
    p.add_argument(
        "--native",
        action="store_true",
        help="only the native kind: its build, its instruction counts and our master on it against its "
        "floor (lines 7 and 8; seconds, not minutes)",
    )
    p.add_argument(
        "--callgrind-pythonfmu",
        action="store_true",
        help="also count the pythonfmu pair's instructions in a C host beside the native pair's (minutes)",
    )
    p.add_argument(
        "--sweep-runs",
        type=whole(0, 100_000),
        default=0,
        metavar="N",
        help="instead: N short runs one after another as one sweep worker runs them, with the worker's "
        "and its runner child's resident memory every N/10 runs (e.g. 1000)",
    )
    add_build_dir(p)
    p.set_defaults(func=_cmd_bench)


def _add_docs_figures(sub) -> None:
    from ..analysis.figures import DEFAULT_OUT, FIGURES, QUICK_OUT  # (no numpy: --help imports it)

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
        type=one_of(FIGURES),
        metavar="FIGURE",
        help=f"which figures ({', '.join(FIGURES)}; default all)",
    )
    p.add_argument(
        "--out", type=output_folder, help=f"folder for the figures (default {DEFAULT_OUT}; with --quick {QUICK_OUT})"
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="fewer runs, for a look: each sweep at the first and last "
        f"value of each grid axis (37 runs in all instead of 997), into {QUICK_OUT} unless --out",
    )
    p.add_argument("--workers", type=whole(1, 256), default=2, help="worker processes for the sweeps (default 2)")
    add_build_dir(p)
    p.set_defaults(func=_cmd_docs_figures)
