"""ballplate: FMI 2.0 and 3.0 co-simulation components for the time-state control of a ball held between
a fixed floor and a board carried by a five-bar pantograph.

Layers (import rules enforced by import-linter, see pyproject.toml):
    cli        the command line
    analysis   the paper case, results, plots, cross-check export, sweeps, bench
    cosim, fmu the generic FMI master | the pythonfmu adapter base and the FMU build
    model      pure models, no FMI: what an FMU carries
"""
__version__ = "0.1.0"
