"""How the master runs a system: `RunOptions`, built and checked in one place.

Without numpy (the command line's --help reads MAX_STEPS and ALGORITHMS from here).
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

MAX_STEPS = 10**9  # communication steps in one run (a day of wall time at 50 us a step)
ALGORITHMS = ("gauss-seidel", "jacobi")
EXPERIMENT = ("start_time", "stop_time", "step", "algorithm", "order", "every")  # a scenario file's settings


def check_steps(
    stop_time: float, step: float, start_time: float = 0.0, stop_name: str = "stop time", step_name: str = "step"
) -> int:
    """The number of steps of `step` s from start_time to stop_time (s), at least 1 and at most
    MAX_STEPS; else ValueError naming both, as `stop_name` and `step_name` (e.g. "--stop-time" and
    "--step")."""
    n = (stop_time - start_time) / step
    if not 0.5 <= n <= MAX_STEPS:
        raise ValueError(
            f"{stop_name} {stop_time:g} s with {step_name} {step:g} s gives {n:.3g} steps; must be 1 to {MAX_STEPS:.0e}"
        )
    return int(round(n))


@dataclass(frozen=True)
class RunOptions:
    """How to run a system: its times, coupling and logging, the files it writes and reads, and what
    it calls as it goes. Checked when made (ValueError naming the first bad field and what it must
    be); a changed copy is `dataclasses.replace(options, field=value)`, checked again.

    Attributes:
        stop_time: simulated time the run ends at, s: a whole number of steps after start_time, 1 to
            MAX_STEPS of them.
        step: the communication step h, s: finite and > 0.
        start_time: simulated time the run starts at, s (default 0).
        algorithm: "gauss-seidel" (default: the instances step one after another, each reading the
            outputs its predecessors have just produced) or "jacobi" (all step from the values at t).
        order: the Gauss-Seidel stepping order, instance names (a sequence, or "controller,plant");
            None (default): as the components are listed.
        every: log every N-th communication point, the first included (default 1: every one).
        csv: the CSV file the rows are streamed to (written as NAME.partial.csv, renamed when the run
            completes); None (default): none.
        keep: hold the rows in memory, in `RunResult.data` (default True; False: constant memory).
        checkpoint: a file to write the FMU states to at the end of the run; None (default): none.
        resume: a checkpoint file to continue from (same components, step, every and algorithm);
            None (default): a run from start_time.
        stop_when: an output "instance.variable": the run ends at the first logged row where it is
            nonzero; None (default): at stop_time.
        stop_after: s the run goes on after stop_when first fired (to let a plant settle), at most
            to stop_time: finite and >= 0 (default 0).
        progress: called with the fraction done (0 to 1) as the run goes; None (default).
        log_to: called with every FMU log line as it comes; None (default).
        on_rows: called with (columns, rows) for every chunk of logged rows (a 2-D float array);
            None (default).
        on_start: called once the FMUs are loaded and initialised, before the first row is written
            (a run that cannot start leaves nothing behind); None (default).
    """

    stop_time: float
    step: float
    start_time: float = 0.0
    algorithm: str = "gauss-seidel"
    order: tuple[str, ...] | None = None
    every: int = 1
    csv: Path | None = None
    keep: bool = True
    checkpoint: Path | None = None
    resume: Path | None = None
    stop_when: str | None = None
    stop_after: float = 0.0
    progress: Callable[[float], None] | None = None
    log_to: Callable[[str], None] | None = None
    on_rows: Callable[[list[str], Any], None] | None = None
    on_start: Callable[[], None] | None = None

    def __post_init__(self) -> None:
        set_ = functools.partial(object.__setattr__, self)  # (frozen: the checked values are set once, here)
        set_("start_time", _number("start_time", self.start_time, "a finite number, s"))
        later = f"a finite number > {self.start_time:g} s"
        stop_time = _number("stop_time", self.stop_time, later)
        if not stop_time > self.start_time:
            raise ValueError(f"stop_time {self.stop_time!r}: must be {later}")
        step = _number("step", self.step, "a finite number > 0 s")
        if not step > 0:
            raise ValueError(f"step {self.step!r}: must be a finite number > 0 s")
        set_("stop_time", stop_time)
        set_("step", step)
        n = check_steps(self.stop_time, self.step, self.start_time)
        if abs(n * self.step - (self.stop_time - self.start_time)) > 1e-9 * max(1.0, abs(self.stop_time)):
            raise ValueError(
                f"stop_time - start_time = {self.stop_time - self.start_time!r} s is not a whole number of steps "
                f"of {self.step!r} s"
            )
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm {self.algorithm!r}: must be {' or '.join(map(repr, ALGORITHMS))}")
        set_("order", _order(self.order))
        if not (_whole(self.every) and 1 <= self.every <= MAX_STEPS):
            raise ValueError(f"every {self.every!r}: must be a whole number from 1 to {MAX_STEPS:.0e}")
        set_("every", int(self.every))
        for name in ("csv", "checkpoint", "resume"):
            set_(name, _path(name, getattr(self, name)))
        if not isinstance(self.keep, bool):
            raise ValueError(f"keep {self.keep!r}: must be True or False")
        for name in ("checkpoint", "resume"):
            other = getattr(self, name)
            if other is not None and self.csv is not None and other.resolve() == self.csv.resolve():
                raise ValueError(f"{name} {other}: the run's CSV too; give the CSV or the {name} another name")
        if self.stop_when is not None and not (isinstance(self.stop_when, str) and "." in self.stop_when):
            raise ValueError(f"stop_when {self.stop_when!r}: must be an output 'instance.variable', or None")
        stop_after = _number("stop_after", self.stop_after, "a finite number >= 0 s")
        if not stop_after >= 0:
            raise ValueError(f"stop_after {self.stop_after!r}: must be a finite number >= 0 s")
        set_("stop_after", stop_after)
        for name, what in _CALLBACKS.items():
            value = getattr(self, name)
            if value is not None and not callable(value):
                raise ValueError(f"{name} {value!r}: must be a function of {what}, or None")

    @property
    def steps(self) -> int:
        """The communication steps from start_time to stop_time."""
        return int(round((self.stop_time - self.start_time) / self.step))

    @property
    def rows(self) -> int:
        """The rows a whole run logs: every `every`-th communication point, the first included."""
        return self.steps // self.every + 1

    def experiment(self) -> dict[str, Any]:
        """The settings a scenario file holds ([experiment] and [output] every), by name."""
        return {name: getattr(self, name) for name in EXPERIMENT}


_CALLBACKS = {  # what each callback is a function of, for its error message
    "progress": "the fraction done",
    "log_to": "a log line",
    "on_rows": "(columns, rows)",
    "on_start": "nothing",
}
FIELDS = tuple(f.name for f in fields(RunOptions))


def _number(name: str, value: object, what: str) -> float:
    """A finite number (not a bool) as a float; ValueError saying it must be `what`."""
    if not (isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)):
        raise ValueError(f"{name} {value!r}: must be {what}")
    return float(value)


def _whole(value: object) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _order(order: str | Sequence[str] | None) -> tuple[str, ...] | None:
    """The stepping order as a tuple of instance names ("plant,controller" split at its commas)."""
    if order is None:
        return None
    names = [n.strip() for n in order.split(",")] if isinstance(order, str) else order
    if not (isinstance(names, Sequence) and names and all(isinstance(n, str) and n for n in names)):
        raise ValueError(
            f"order {order!r}: must list instance names, e.g. ['controller', 'plant'] or 'controller,plant'"
        )
    return tuple(names)


def _path(name: str, value: object) -> Path | None:
    """A file argument: None, or a str or Path that is not empty, as a Path."""
    if value is None:
        return None
    if not isinstance(value, (str, Path)) or not str(value).strip():
        raise ValueError(f"{name} {value!r}: must be a path (str or Path), not empty, or None")
    return Path(value)
