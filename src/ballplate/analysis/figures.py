"""The figures of the documentation and the README, each made from runs by one command
(`ballplate docs-figures`), never by hand: the paper case's plot and the robustness maps of the
built-in sweeps `imperfections` and `lag-mismatch`."""
from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Callable, NamedTuple

from . import case
from . import sweep as sweeps

DEFAULT_OUT = Path("docs") / "figures"


class Figure(NamedTuple):
    """A figure: its file name and how it is made (out folder, build folder, workers) -> path."""

    png: str
    make: Callable[[Path, Path, int], Path]
    about: str


def paper(out: Path, build_dir: Path, workers: int) -> Path:
    """The paper case through the FMUs and our master, drawn (its CSV in a temporary folder)."""
    sc = case.paper_scenario(build_dir)
    with tempfile.TemporaryDirectory(prefix="ballplate_figures_") as tmp:
        run = case.run_and_summarise(sc, Path(tmp) / "paper.csv", out / FIGURES["paper"].png)
    return run.png


def _sweep_map(name: str) -> Callable[[Path, Path, int], Path]:
    def make(out: Path, build_dir: Path, workers: int) -> Path:
        sw = sweeps.load(name)
        with tempfile.TemporaryDirectory(prefix="ballplate_figures_") as tmp:
            results = Path(tmp) / f"{name}.parquet"
            rows = sweeps.run_sweep(sw, build_dir, results, workers=workers, progress=False)
            for line in sweeps.summary_lines(rows):  # the figures the pages quote beside the map
                print(f"  {line}")
            return sweeps.plot_results(results, out / FIGURES[name].png)
    return make


FIGURES: dict[str, Figure] = {
    "paper": Figure("paper.png", paper, "the paper case (seconds)"),
    "imperfections": Figure("imperfections-maps.png", _sweep_map("imperfections"),
                            "the built-in sweep imperfections, 960 runs (about 5 min on 2 workers)"),
    "lag-mismatch": Figure("lag-mismatch-map.png", _sweep_map("lag-mismatch"),
                           "the built-in sweep lag-mismatch, 36 runs (about 1 min)"),
}


def make_figures(names: list[str], out: Path, build_dir: Path, workers: int = 2,
                 say: Callable[[str], None] = print) -> list[Path]:
    """Make the figures `names` (keys of FIGURES) into the folder `out`; return their files."""
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure(s) {', '.join(unknown)}; known: {', '.join(FIGURES)}")
    out.mkdir(parents=True, exist_ok=True)
    made = []
    for name in names:
        say(f"{name}: {FIGURES[name].about}")
        made.append(FIGURES[name].make(out, build_dir, workers))
        say(f"  wrote {made[-1]}")
    return made
