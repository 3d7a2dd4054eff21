"""What a run may be, without numpy: its number of steps and the files its figure can be written as.

Shared by `ballplate.simulate` (analysis.api) and the command line, which imports it for --help.
"""

from __future__ import annotations

MAX_STEPS = 10**9  # communication steps in one run (a day of wall time at 50 us a step)
PLOT_SUFFIXES = (".png", ".pdf", ".svg")  # what a plot can be written as


def check_steps(
    stop_time: float, step: float, start_time: float = 0.0, stop_name: str = "stop time", step_name: str = "step"
) -> None:
    """A run of at least one and at most MAX_STEPS steps of `step` s from start_time to stop_time (s);
    else ValueError naming both, as `stop_name` and `step_name` (e.g. "--stop-time" and "--step")."""
    n = (stop_time - start_time) / step
    if not 0.5 <= n <= MAX_STEPS:
        raise ValueError(
            f"{stop_name} {stop_time:g} s with {step_name} {step:g} s gives {n:.3g} steps; must be 1 to {MAX_STEPS:.0e}"
        )
