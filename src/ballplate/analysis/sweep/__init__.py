"""Scenario sweeps on Dask: many full co-simulations, one row of metrics each.

By job: `spec` reads and checks sweep files (the runs they make, the columns of a row), `run` is one
run in a Dask worker, `results` the CSV and Parquet files of a sweep's rows (and resuming from the
CSV), `driver` runs a sweep on Dask (and estimates how long it takes), `runner` the child process a
worker runs each run in (to stop one past its time limit), `report` sums up the rows in lines, a table
and a figure. The built-in sweep files are in ballplate.analysis.builtin_sweeps. The names below are
those the rest of ballplate uses.
"""

from . import driver, report, results, run, spec
from .driver import (
    CLUSTER_START_S,
    LONG_S,
    RUN_START_S,
    STEP_S,
    TYPICAL_RUN_S,
    about,
    announcement,
    count,
    default_timeout,
    estimate_seconds,
    run_seconds,
    run_sweep,
)
from .report import TABLE_METRICS, plot_results, summary_lines, table_lines
from .results import read_results, read_rows, write_parquet
from .run import prepare, run_one
from .spec import METRICS, RUN_METRICS, Sweep, SweepError, load, summary_metrics

__all__ = [
    "CLUSTER_START_S",
    "LONG_S",
    "METRICS",
    "RUN_METRICS",
    "RUN_START_S",
    "STEP_S",
    "TABLE_METRICS",
    "TYPICAL_RUN_S",
    "Sweep",
    "SweepError",
    "about",
    "announcement",
    "count",
    "default_timeout",
    "driver",
    "estimate_seconds",
    "load",
    "plot_results",
    "prepare",
    "read_results",
    "read_rows",
    "report",
    "results",
    "run",
    "run_one",
    "run_seconds",
    "run_sweep",
    "spec",
    "summary_lines",
    "summary_metrics",
    "table_lines",
    "write_parquet",
]
