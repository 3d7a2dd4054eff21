"""The contract between the parts of the FMU base (slave.SafeSlave with its parts variables.Variables
and state.StateStore) and its dialects (fmi2.Fmi2Dialect on pythonfmu, fmi3.Fmi3Dialect on
pythonfmu3): what an FMU of another kind (the native one, in C) mirrors.

- `Mode`: the four modes of an instance; `Call`: the FMI calls that reach the base; `ALLOWED`: the
  modes in which each call is allowed (in C a bit mask per call, as the Reference FMUs' MASK_fmi2...
  of src/fmi2Functions.c and fmi3Functions.c). A call in another mode is refused: logged at error
  level and ignored (pythonfmu cannot return Error, and an exception would be Fatal), a doStep
  discarded. `SETTABLE`: the modes in which a variable of each causality may be set. Every check of
  the mode is a look-up in one of these two tables.
- `Variable`: a declared variable, with named fields; `Registration`: what a dialect's `_register`
  gives back; `Registered`: a value reference as the base reads and writes it.
- `Dialect`: what the base needs of a dialect; `Base`: what a dialect may use of the base. Neither
  is inherited (a protocol's stubs would hide the methods after it in the MRO): they are checked
  against the code (tests/fmu/test_base_contract.py).

The calls that never reach the base: fmi2Reset and fmi3Reset (pythonfmu makes a new instance,
which starts in INSTANTIATED), freeInstance, and serialising an FMU state (a static method of the
class, on a state already taken: StateStore).
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import KW_ONLY, dataclass
from typing import Any, NamedTuple, Protocol

__all__ = [
    "ALLOWED",
    "ANY",
    "SETTABLE",
    "Base",
    "Call",
    "Causality",
    "Dialect",
    "Mode",
    "Registered",
    "Registration",
    "Variable",
    "refusal",
]


class Mode(enum.Enum):
    """The mode of an instance; its value names it in messages and in the FMU state."""

    __hash__ = object.__hash__  # members are singletons: hashed by identity, fast on the per-step path

    INSTANTIATED = "instantiated"  # after instantiation (fmi2Reset, fmi3Reset: a new instance)
    INITIALIZATION = "initialization"  # after enterInitializationMode
    STEPPING = "stepping"  # after exitInitializationMode: FMI 2.0's stepComplete and stepFailed, FMI 3.0's Step Mode
    TERMINATED = "terminated"  # after terminate


class Call(enum.Enum):
    """An FMI call that reaches the base; its value is the FMI function's name after fmi2/fmi3."""

    __hash__ = object.__hash__

    SETUP_EXPERIMENT = "SetupExperiment"  # FMI 2.0 only (pythonfmu3 never passes it on)
    ENTER_INITIALIZATION_MODE = "EnterInitializationMode"
    EXIT_INITIALIZATION_MODE = "ExitInitializationMode"
    DO_STEP = "DoStep"
    TERMINATE = "Terminate"
    GET = "Get"  # fmi2GetReal, fmi3GetFloat64, ... of every type
    SET = "Set"
    GET_FMU_STATE = "GetFMUstate"
    SET_FMU_STATE = "SetFMUstate"


class Causality(enum.Enum):
    """The causality of a variable; its value is the FMI standard's name."""

    __hash__ = object.__hash__

    PARAMETER = "parameter"  # fixed: set before exitInitializationMode only
    INPUT = "input"
    OUTPUT = "output"
    INDEPENDENT = "independent"  # FMI 3.0's time


ANY = frozenset(Mode)
# The modes in which each call is allowed: the FMI standard's state machines of Co-Simulation (FMI 2.0
# section 4.2.4, and FMI 3.0's; the Reference FMUs' masks) on our four modes. Where FMI 2.0 and 3.0 differ,
# the one that allows more: a get before initialisation (the start values) is FMI 3.0's, a set after
# terminate too. A master that keeps to either standard is never refused.
ALLOWED: dict[Call, frozenset[Mode]] = {
    Call.SETUP_EXPERIMENT: frozenset({Mode.INSTANTIATED}),
    Call.ENTER_INITIALIZATION_MODE: frozenset({Mode.INSTANTIATED}),
    Call.EXIT_INITIALIZATION_MODE: frozenset({Mode.INITIALIZATION}),
    Call.DO_STEP: frozenset({Mode.STEPPING}),  # a discarded step stays in STEPPING: the next one says again why
    Call.TERMINATE: frozenset({Mode.STEPPING}),
    Call.GET: ANY,
    Call.SET: ANY,  # what a set may change: SETTABLE
    Call.GET_FMU_STATE: ANY,
    Call.SET_FMU_STATE: ANY,  # the state's mode becomes the instance's
}
# The modes in which a variable of each causality may be set (a call of Set in its ALLOWED modes).
SETTABLE: dict[Causality, frozenset[Mode]] = {
    Causality.PARAMETER: frozenset({Mode.INSTANTIATED, Mode.INITIALIZATION}),
    Causality.INPUT: ANY,
    Causality.OUTPUT: frozenset(),
    Causality.INDEPENDENT: frozenset(),
}


def refusal(call: Call, mode: Mode, function: str) -> str:
    """The message of `call` refused in `mode`; `function`: the FMI function's name (fmi2Terminate, fmi3GetFloat64)."""
    allowed = " or ".join(f"'{m.value}'" for m in Mode if m in ALLOWED[call])
    where = f"allowed only in state {allowed}" if allowed else "allowed in no state"
    return f"{function} called in state '{mode.value}': {where}; ignored"


# -- the records -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Variable:
    """A variable as the base declares it: a parameter, input or output of the model, the standard's
    own (FMI 3.0's time), or an FMI 3.0 array of declared scalars (then name, description and unit
    are the array's)."""

    name: str
    causality: Causality
    vtype: type  # float, int or bool: with `unsigned`, it decides the FMI type
    unit: str | None  # None: not a Real
    description: str
    _: KW_ONLY
    calculated: bool = False  # an output whose initial value is calculated from parameters (initial="calculated")
    unsigned: bool = False  # an integer unsigned by nature (a seed): UInt64 in FMI 3.0
    array: str | None = None  # the FMI 3.0 array this scalar is a member of (declared.arrays)


class Registration(NamedTuple):
    """What a dialect's `_register` gives back: the variable's value reference and FMI type."""

    value_reference: int
    fmi_type: str  # "Real", "Integer", "Boolean" (FMI 2.0); "Float64", "Int32", "UInt64", "Boolean" (FMI 3.0)


@dataclass(frozen=True)
class Registered:
    """A value reference as the base reads and writes it."""

    value_reference: int
    name: str  # the FMI variable's name, as messages say it
    fmi_type: str
    vtype: type
    causality: Causality
    attributes: tuple[str, ...]  # the attributes of the instance that hold its value (an array: its members, in order)

    @property
    def is_array(self) -> bool:
        return len(self.attributes) > 1


# -- the protocols -----------------------------------------------------------------------------
class Dialect(Protocol):
    """What the FMU base needs of a dialect, the standard's part mixed in after the adapter (the
    adapter is a SafeSlave). The dialect is pythonfmu's (pythonfmu3's) slave class too: its __init__
    runs first, and its callbacks of the standard's accessors (get_real, set_float64, ...) and
    setup_experiment call the base (Base); the base answers the others (enter_initialization_mode,
    exit_initialization_mode, do_step, terminate, the FMU state)."""

    _call_prefix: str  # of the FMI functions, as messages name them: "fmi2", "fmi3"
    _arrays: bool  # whether the adapter's ARRAYS are array variables (FMI 3.0) or each member a scalar
    _start_from_first_step: bool  # whether the start time reaches the FMU only with the first doStep (pythonfmu3)
    _status_error: Any  # the standard's status of a message at error level
    _status_warning: Any  # and at warning level
    instance_name: str  # pythonfmu's: the instance's name, which heads every message
    resources: str | None  # pythonfmu's: the FMU's resources folder

    def log(self, msg: str, status: Any) -> None:
        """pythonfmu's: queue a message for the host's logger."""

    def _declare_standard_variables(self) -> None:
        """Declare the variables the standard requires of every FMU (FMI 3.0: time), by
        Base._declare_variable."""

    def _register(self, variable: Variable, *, size: int) -> Registration:
        """Make and register the standard's variable of `variable` (an array of `size` values when
        size > 1)."""


class Base(Protocol):
    """What a dialect may use of the FMU base (SafeSlave, Variables, StateStore), and nothing else."""

    _units: Mapping[str, str]  # variable name -> its unit (one of units.UNITS), of every variable that has one
    _initial_dependencies: Mapping[str, tuple[str, ...]]  # calculated output -> the parameters it depends on

    def _error(self, message: str) -> None:
        """Log `message` at error level, headed by the instance's name."""

    def _get(self, vrs: list[int], fmi_type: str, vtype: type) -> list:
        """The values of value references `vrs` by a get of `fmi_type` (never raises)."""

    def _set(self, vrs: list[int], values: list, fmi_type: str, vtype: type) -> None:
        """Set value references `vrs` to `values` by a set of `fmi_type` (never raises)."""

    def _setup_experiment(self, start_time: float) -> None:
        """FMI 2.0's setupExperiment: where time starts, s (never raises)."""

    def _declare_variable(self, variable: Variable, attributes: tuple[str, ...]) -> None:
        """Register `variable` through the dialect; its value is held in `attributes`."""

    def _size(self, vr: int) -> int:
        """The number of values of value reference vr (an array: its members; one for a scalar or no variable)."""

    def _members(self, name: str) -> tuple[str, ...]:
        """The declared scalars that the variable `name` holds (an array: its members; else itself)."""

    def _exact_starts(self, starts: Sequence[tuple[str, Any]]) -> None:
        """Write the start values of a model description's Reals in shortest round-trip form."""
