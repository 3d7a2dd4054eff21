"""Benchmark: what one full plan of the scheduled family costs (turn_rule 2), by prediction horizon.

A plan predicts every design of the family in both directions from the measured state and checks
each path against the limits; the controller makes one at the start of each excursion, inside one
FMU step. Its cost is bounded by the progress the prediction can reach (`schedule.reach`), not by
tau_max: the figures for tau_max = 4 pi (the default), 1e4, 1e8 and inf should be alike.
`python -m ballplate.analysis.bench_plan` prints them; `ballplate bench` prints them too.
"""

from __future__ import annotations

import math
import statistics
import time

# states at the start of an excursion (xi, m and rad), from the robustness box's corners and the paper case
STARTS = ((0.03, -0.02, 0.1, -0.07), (0.0, 0.0, 0.0, 0.35), (0.05, 0.05, -0.1, 0.2))
HORIZONS = (None, 1e4, 1e8, math.inf)  # None: the default tau_max


def plan_ms(tau_max: float | None = None, repeats: int = 3) -> tuple[float, float]:
    """Median and largest ms of one plan (the default family, limits and mu3) over STARTS x repeats."""
    from dataclasses import replace

    from ..model.contract import ControllerParams
    from ..model.timestate import TimeStateController

    p = ControllerParams(turn_rule=2)
    c = TimeStateController(p if tau_max is None else replace(p, tau_max=tau_max))
    times = []
    for _ in range(repeats):
        for xi0 in STARTS:
            t0 = time.perf_counter()
            c._plan(xi0, 0.0, (1, -1))
            times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), max(times)


def lines(repeats: int = 3) -> list[str]:
    """One line per horizon: 'plan, tau_max = ...: median ms (largest ms)'."""
    from ..model.contract import ControllerParams

    out = []
    for tau_max in HORIZONS:
        med, worst = plan_ms(tau_max, repeats)
        name = f"{ControllerParams().tau_max:.4g} (default)" if tau_max is None else f"{tau_max:g}"
        out.append(f"one plan (9 designs x 2 directions), tau_max = {name}: {med:.0f} ms (largest {worst:.0f} ms)")
    return out


if __name__ == "__main__":
    for line in lines():
        print(line)
