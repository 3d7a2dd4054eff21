"""The figures of the documentation and the README, each made from runs by one command
(`ballplate docs-figures`), never by hand: the paper case's plot and the robustness maps of the
built-in sweeps `imperfections` and `lag-mismatch`. `quick` makes each with fewer runs (a look at
them, not the documentation's figures): the sweeps at the first and last value of each grid axis.

Importing it imports no numpy (the command line's --help names the figures): the functions that make
them import the runs and the sweeps."""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

if TYPE_CHECKING:
    from .sweep import Sweep

DEFAULT_OUT = Path("docs") / "figures"
QUICK_OUT = Path("results") / "docs-figures-quick"  # where --quick draws them: the documentation's stay as they are
PLOT_S = 1.0  # s to draw the paper case's figure (measured 2026-12, 2 shared cores)


class Figure(NamedTuple):
    """A figure: its file name, how it is made (out folder, build folder, workers, quick) -> path, what it
    shows, and the built-in sweep it runs (None: the paper case alone)."""

    png: str
    make: Callable[[Path, Path, int, bool], Path]
    about: str
    sweep: str | None = None


def paper(out: Path, build_dir: Path, workers: int, quick: bool = False) -> Path:
    """The paper case through the FMUs and our master, drawn (its CSV in a temporary folder)."""
    from .builtin import paper_scenario
    from .runs import run_and_summarise

    sc = paper_scenario(build_dir)
    with tempfile.TemporaryDirectory(prefix="ballplate_figures_") as tmp:
        run = run_and_summarise(sc, sc.options(csv=Path(tmp) / "paper.csv"), out / FIGURES["paper"].png)
    return run.png


def quick_sweep(sw: Sweep) -> Sweep:
    """The sweep with fewer runs: the first and the last value of each grid axis (and what is set alongside
    them), and at most 2 random samples per grid point."""
    ends = {axis: [0, len(values) - 1] if len(values) > 1 else [0] for axis, values in sw.grids.items()}
    return dataclasses.replace(
        sw,
        samples=min(sw.samples, 2),
        grids={axis: [values[j] for j in ends[axis]] for axis, values in sw.grids.items()},
        linked={
            axis: {other: [v[j] for j in ends[axis]] for other, v in linked.items()}
            for axis, linked in sw.linked.items()
        },
    )


def _sweep_of(name: str, quick: bool) -> Sweep:
    from . import sweep as sweeps

    sw = sweeps.load(name)
    return quick_sweep(sw) if quick else sw


def _sweep_map(name: str) -> Callable[[Path, Path, int, bool], Path]:
    def make(out: Path, build_dir: Path, workers: int, quick: bool = False) -> Path:
        from . import sweep as sweeps

        sw = _sweep_of(name, quick)
        with tempfile.TemporaryDirectory(prefix="ballplate_figures_") as tmp:
            results = Path(tmp) / f"{name}.parquet"
            rows = sweeps.run_sweep(sw, build_dir, results, workers=workers, progress=False)
            for line in sweeps.summary_lines(rows):  # the figures the pages quote beside the map
                print(f"  {line}")
            return sweeps.plot_results(results, out / FIGURES[name].png)

    return make


FIGURES: dict[str, Figure] = {
    "paper": Figure("paper.png", paper, "the paper case"),
    "imperfections": Figure(
        "imperfections-maps.png", _sweep_map("imperfections"), "the built-in sweep imperfections", "imperfections"
    ),
    "lag-mismatch": Figure(
        "lag-mismatch-map.png", _sweep_map("lag-mismatch"), "the built-in sweep lag-mismatch", "lag-mismatch"
    ),
}


def cost(name: str, workers: int = 2, quick: bool = False) -> tuple[int, float]:
    """The runs a figure takes and their estimated wall time on `workers` worker processes, s."""
    from . import sweep as sweeps
    from .builtin import load_scenario

    sweep = FIGURES[name].sweep
    if sweep is None:
        sc = load_scenario()
        return 1, (sc.stop_time - sc.start_time) / sc.step * sweeps.STEP_S + PLOT_S
    sw = _sweep_of(sweep, quick)
    return len(sw.runs()), sweeps.estimate_seconds(sw, workers)


def announcement(names: list[str], workers: int = 2, quick: bool = False) -> str:
    """One line saying what making the figures `names` does and roughly how long it takes (and with --quick,
    when that is shorter), to print before it starts."""
    from . import sweep as sweeps

    costs = {name: cost(name, workers, quick) for name in names}
    runs, seconds = sum(c[0] for c in costs.values()), sum(c[1] for c in costs.values())
    each = ", ".join(f"{name} {n}" for name, (n, _) in costs.items())
    line = f"{sweeps.count(runs, 'run')} ({each}), {sweeps.about(seconds)} on {sweeps.count(workers, 'worker')}"
    if not quick:
        fast = [cost(name, workers, True) for name in names]
        if sum(c[0] for c in fast) < runs:
            line += (
                f" (--quick: {sweeps.count(sum(c[0] for c in fast), 'run')}, "
                f"{sweeps.about(sum(c[1] for c in fast))}, into {QUICK_OUT})"
            )
    return line


def make_figures(
    names: list[str],
    out: Path,
    build_dir: Path,
    workers: int = 2,
    say: Callable[[str], None] = print,
    quick: bool = False,
) -> list[Path]:
    """Make the figures `names` (keys of FIGURES) into the folder `out` (with fewer runs if quick); return
    their files."""
    from . import sweep as sweeps

    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure(s) {', '.join(unknown)}; known: {', '.join(FIGURES)}")
    out.mkdir(parents=True, exist_ok=True)
    made = []
    for name in names:
        runs, seconds = cost(name, workers, quick)
        say(f"{name}: {FIGURES[name].about}, {sweeps.count(runs, 'run')} ({sweeps.about(seconds)})")
        made.append(FIGURES[name].make(out, build_dir, workers, quick))
        say(f"  wrote {made[-1]}")
    return made
