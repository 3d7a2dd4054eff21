"""The FMU base: lifecycle and errors that the adapter of every FMU (its script in fmu_src/) builds
on, for FMI 2.0 and 3.0. "Adapter" means those scripts only; the standard's part is a dialect.

The standard's own part is a dialect mixed in after this base (fmi2.Fmi2Dialect on pythonfmu,
fmi3.Fmi3Dialect on pythonfmu3): the pythonfmu base class, the variable types and accessors, the
model description, where the start time comes from. An FMU's class is the adapter (a SafeSlave)
and one dialect, composed in the module pythonfmu imports (fmu/build.py). What the base needs of a
dialect and what a dialect may use of the base are protocol.Dialect and protocol.Base.

The lifecycle follows the FMI standard's state machine on four modes (protocol.Mode): a call is
allowed in the modes protocol.ALLOWED gives it; in another it is logged at error level and ignored
(a doStep: discarded).

pythonfmu turns any exception escaping a callback into Fatal and frees the Python object, after
which the host may crash. This base lets no exception escape: it logs a message naming the
variable, the value and what is allowed, and reports the failure the only way pythonfmu allows
besides Fatal, by returning Discard from doStep. The rules (variable access in variables.py, FMU
state in state.py):

- a call in a mode that does not allow it (protocol.ALLOWED): logged at error level, ignored.
- invalid parameters (checked at exitInitializationMode): logged at error level; every doStep
  discards with the message until the instance is reset.
- doStep before initialisation, with a non-positive or non-finite step, or whose
  currentCommunicationPoint is not where the last step ended, or with non-finite inputs: logged,
  discarded.
- a step the model refuses (singularity, workspace edge, ball off the board): logged, discarded;
  the outputs stay readable.
- a Python warning raised by the model (numpy's, say) goes to the FMI logger at warning level,
  never to the host's stderr.

pythonfmu puts each new instance's resources folder first on sys.path and leaves it there. By the
time the instance is created its code is imported (from the FMU's private package), so the folder
is taken off again: the host's own imports never find an FMU's files, and sys.path does not grow
with every instantiation.

Subclasses declare variables (`declare`, `declare_inputs`, `declare_outputs`) and implement
`_initialize`, `_step`, `_model_state` and `_restore_model_state`; they hold no physics or
control logic of their own.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path
from typing import Any

from .. import __version__
from .protocol import ALLOWED, Call, Mode, refusal
from .state import StateStore
from .variables import Variables

__all__ = ["DefaultExperiment", "FmuError", "SafeSlave"]
_DO_STEP = Call.DO_STEP  # a module global: an enum member's look-up on its class is slow in Python 3.11


class DefaultExperiment:
    """The default experiment of an FMU (s), as pythonfmu and pythonfmu3 read it."""

    def __init__(
        self,
        start_time: float | None = None,
        stop_time: float | None = None,
        step_size: float | None = None,
        tolerance: float | None = None,
    ) -> None:
        self.start_time, self.stop_time, self.step_size, self.tolerance = start_time, stop_time, step_size, tolerance


class FmuError(Exception):
    """A failure to report to the host as a logged error and a discarded step."""


class SafeSlave(Variables, StateStore):
    """An FMU's Python side that never lets an exception escape and keeps the FMI lifecycle (with a
    dialect mixed in after it)."""

    author = "ballplate developers"
    version = __version__
    license = "MIT"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        _forget_import_path(self.resources)
        self._init_variables()
        self._mode = Mode.INSTANTIATED  # -> INITIALIZATION -> STEPPING -> TERMINATED (protocol.ALLOWED)
        self._time = 0.0
        self._time_from_first_step = self._start_from_first_step  # FMI 3.0: the start time never reaches Python
        self._init_error: str | None = None
        self._declare_standard_variables()  # the dialect's: the variables its standard requires (FMI 3.0: time)

    # -- hooks for subclasses ------------------------------------------------------------
    def _initialize(self) -> None:
        """Check parameters and build the model (raise with a clear message on bad input)."""
        raise NotImplementedError

    def _step(self, t: float, h: float) -> None:
        """Advance the model over [t, t + h] (raise FmuError or a ValueError to refuse the step)."""
        raise NotImplementedError

    def _model_state(self) -> dict:
        """Everything besides the registered variables that decides the future, JSON-serialisable."""
        raise NotImplementedError

    def _restore_model_state(self, state: dict) -> None:
        raise NotImplementedError

    # -- messages ------------------------------------------------------------------------
    def _error(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", self._status_error)

    def _warning(self, message: str) -> None:
        self.log(f"{self.instance_name}: {message}", self._status_warning)

    def _python_warning(self, message, category, filename, lineno, file=None, line=None) -> None:
        """warnings.showwarning while model code runs: to the FMI logger."""
        self._warning(f"Python {category.__name__} at {Path(filename).name}:{lineno}: {message}")

    def _call_model(self, fn, *args):
        """fn(*args) with Python warnings sent to the FMI logger (the host's filters still decide which)."""
        shown, warnings.showwarning = warnings.showwarning, self._python_warning
        try:
            return fn(*args)
        finally:
            warnings.showwarning = shown

    # -- lifecycle -----------------------------------------------------------------------
    def _allows(self, call: Call) -> bool:
        """Whether `call` is allowed in the current mode (protocol.ALLOWED); if not, say so at error level."""
        if self._mode in ALLOWED[call]:
            return True
        self._error(refusal(call, self._mode, f"{self._call_prefix}{call.value}"))
        return False

    def _setup_experiment(self, start_time: float) -> None:
        """FMI 2.0's setupExperiment: time starts at start_time (s)."""
        try:
            if self._allows(Call.SETUP_EXPERIMENT):
                self._time = float(start_time)
        except Exception as exc:  # never escape
            self._error(f"setupExperiment: {exc}")

    def enter_initialization_mode(self) -> None:
        if self._allows(Call.ENTER_INITIALIZATION_MODE):
            self._mode = Mode.INITIALIZATION

    def exit_initialization_mode(self) -> None:
        if not self._allows(Call.EXIT_INITIALIZATION_MODE):
            return
        if self._time_from_first_step:
            self._time = math.nan  # no step is where this is: the first one sets it (_refuse_step)
        try:
            self._call_model(self._initialize)
            self._init_error = None
        except Exception as exc:
            self._init_error = str(exc)
            self._error(f"invalid parameters: {exc}")
        self._mode = Mode.STEPPING

    def terminate(self) -> None:
        if self._allows(Call.TERMINATE):
            self._mode = Mode.TERMINATED

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if not (
                self._mode in ALLOWED[_DO_STEP]
                and self._init_error is None
                and self._bad_inputs is None
                and 0.0 < step_size < math.inf
                and abs(current_time - self._time) <= 1e-9 * max(1.0, abs(self._time))
            ):
                self._refuse_step(current_time, step_size)
            self._call_model(self._step, current_time, step_size)
            self._time = current_time + step_size
            return True
        except Exception as exc:
            self._error(f"step at t = {current_time!r} s refused: {exc}")
            return False

    def _refuse_step(self, current_time: float, step_size: float) -> None:
        """Raise FmuError saying why a doStep cannot run."""
        if self._mode not in ALLOWED[_DO_STEP]:
            raise FmuError(
                f"doStep called in state '{self._mode.value}': the FMU must be initialised first "
                "(enterInitializationMode, exitInitializationMode)"
            )
        if self._init_error is not None:
            raise FmuError(f"cannot step: invalid parameters ({self._init_error})")
        if not (math.isfinite(step_size) and step_size > 0.0):
            raise FmuError(f"communicationStepSize = {step_size!r} s: must be finite and > 0")
        if self._bad_inputs is not None:
            raise FmuError(f"input {self._non_finite_inputs()}: must be finite")
        if self._time_from_first_step and math.isfinite(current_time):  # the first step says where time starts
            self._time, self._time_from_first_step = current_time, False
            return
        raise FmuError(
            f"currentCommunicationPoint = {current_time!r} s is not where the last step ended ({self._time!r} s)"
        )


def _forget_import_path(resources: str | None) -> None:
    """Take an FMU's resources folder off sys.path again (pythonfmu puts it there for every instance)."""
    if resources:
        sys.path[:] = [p for p in sys.path if p != resources]
