"""ballplate: FMI 2.0 and 3.0 co-simulation components for the time-state control of a ball held between
a fixed floor and a board carried by a five-bar pantograph.

Layers (import rules enforced by import-linter, see pyproject.toml):
    cli        the command line
    analysis   the paper case, results, plots, cross-check export, sweeps, bench
    cosim, fmu the generic FMI master | the FMU base (fmu.slave), its dialects and the FMU build
    model      pure models, no FMI: what an FMU carries

`ballplate.simulate(...)` runs a scenario (default: the paper case) and returns its rows and summary
(ballplate.analysis.api); it is imported when first used, so that importing ballplate (which each
FMU carries, without analysis/) imports no layer.
"""

__version__ = "0.1.0"


def __getattr__(name: str):
    if name == "simulate":
        from .analysis.api import simulate

        globals()["simulate"] = simulate  # found directly from now on
        return simulate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
