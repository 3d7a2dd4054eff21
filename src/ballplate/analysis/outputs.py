"""Where a run's files go when neither its scenario nor the caller names them, and what a figure can
be written as. Without numpy: the command line's --help reads PLOT_SUFFIXES."""

from __future__ import annotations

from pathlib import Path

from ..cosim.scenario import Scenario

RESULTS = Path("results")  # the folder of a run's outputs that neither its scenario nor the command line names
PLOT_SUFFIXES = (".png", ".pdf", ".svg")  # what a plot can be written as


def default_csv(path: str | Path | None = None) -> Path:
    """RESULTS/NAME.csv, NAME the scenario file's stem ("paper" for the built-in paper case, path None)."""
    return RESULTS / f"{Path(path).stem if path is not None else 'paper'}.csv"


def plot_path(sc: Scenario, csv: str | Path) -> Path:
    """Where the plot of a run to `csv` goes: the scenario's [output] plot, else the CSV's name with .png."""
    return Path(sc.plot) if sc.plot else Path(csv).with_suffix(".png")
