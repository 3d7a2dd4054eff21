"""The FMI 2.0 dialect of the FMU base (slave.SafeSlave): pythonfmu's Fmi2Slave, its variable types, accessors and
model description.

Inside an FMU, pythonfmu's classes come from the copy of its Python modules the FMU carries
(`_pythonfmu/` beside this module in the FMU's private package, written by the build): the version
its binary was built with, never a pythonfmu the host may have imported. Outside an FMU (building,
tests) they come from the installed pythonfmu.
"""

from __future__ import annotations

from pathlib import Path
from xml.etree.ElementTree import Element

if (Path(__file__).parent / "_pythonfmu").is_dir():  # inside an FMU
    from ._pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
    from ._pythonfmu.fmi2slave import Fmi2Slave
    from ._pythonfmu.variables import Boolean, Integer, Real
else:
    from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
    from pythonfmu.fmi2slave import Fmi2Slave
    from pythonfmu.variables import Boolean, Integer, Real

from .protocol import Causality, Registration, Variable
from .structure import declare_dependencies
from .units import add_units

# pythonfmu's modules that an FMU carries (the runtime; not its builder), copied by the build
RUNTIME_PACKAGE = "pythonfmu"
RUNTIME_MODULES = ("fmi2slave.py", "enums.py", "variables.py", "logmsg.py", "default_experiment.py", "_version.py")
# what the FMUs can do, checked against the implementation (tests/fmu/test_capabilities.py): variable steps,
# state get/set and serialisation; no input interpolation; no external tool (a Python interpreter, not a tool)
CAPABILITIES = dict(
    canGetAndSetFMUstate=True,
    canSerializeFMUstate=True,
    needsExecutionTool=False,
    canHandleVariableCommunicationStepSize=True,
    canInterpolateInputs=False,
    canBeInstantiatedOnlyOncePerProcess=False,
)
_CAUSALITY = {
    Causality.PARAMETER: Fmi2Causality.parameter,
    Causality.INPUT: Fmi2Causality.input,
    Causality.OUTPUT: Fmi2Causality.output,
}
_FMI_TYPE = {float: ("Real", Real), int: ("Integer", Integer), bool: ("Boolean", Boolean)}

__all__ = ["CAPABILITIES", "Fmi2Dialect", "RUNTIME_MODULES", "RUNTIME_PACKAGE"]


class Fmi2Dialect(Fmi2Slave):
    """pythonfmu's Fmi2Slave as the FMU base uses it (mixed in after SafeSlave): protocol.Dialect, and
    of the base only what protocol.Base lists."""

    _call_prefix = "fmi2"
    _arrays = False  # every declared variable is a ScalarVariable
    _start_from_first_step = False  # fmi2SetupExperiment gives the start time
    _status_error, _status_warning = Fmi2Status.error, Fmi2Status.warning

    def _declare_standard_variables(self) -> None:
        """None: FMI 2.0 requires no variable of every FMU."""

    def _register(self, variable: Variable, *, size: int) -> Registration:
        """A ScalarVariable (FMI 2.0 has no arrays: size is always 1)."""
        fmi_type, cls = _FMI_TYPE[variable.vtype]
        if variable.causality is Causality.PARAMETER:
            variability = Fmi2Variability.fixed
        else:
            variability = Fmi2Variability.continuous if variable.vtype is float else Fmi2Variability.discrete
        if variable.causality is Causality.INPUT:
            initial = None
        else:
            initial = Fmi2Initial.calculated if variable.calculated else Fmi2Initial.exact
        var = cls(
            variable.name,
            causality=_CAUSALITY[variable.causality],
            variability=variability,
            initial=initial,
            description=variable.description,
        )
        self.register_variable(var)
        return Registration(var.value_reference, fmi_type)

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self._setup_experiment(start_time)

    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:  # noqa: B006 (pythonfmu's signature)
        """pythonfmu's model description plus units (<UnitDefinitions>, unit= on each Real), start
        values that read back exactly, and the true dependencies of the outputs (structure.py)."""
        root = super().to_xml(model_options)
        reals = {sv.get("name"): sv.find("Real") for sv in root.find("ModelVariables") if sv.find("Real") is not None}
        self._exact_starts([(name, e) for name, e in reals.items() if e.get("start") is not None])
        add_units(root, self._units, reals, after="CoSimulation")
        declare_dependencies(root, self._initial_dependencies)
        return root

    def get_real(self, vrs):
        return self._get(vrs, "Real", float)

    def get_integer(self, vrs):
        return self._get(vrs, "Integer", int)

    def get_boolean(self, vrs):
        return self._get(vrs, "Boolean", bool)

    def get_string(self, vrs):
        self._error(f"getString: value references {list(vrs)}: this FMU has no String variables")
        return [""] * sum(map(self._size, vrs))  # one for each value the wrapper reads

    def set_real(self, vrs, values):
        self._set(vrs, values, "Real", float)

    def set_integer(self, vrs, values):
        self._set(vrs, values, "Integer", int)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, "Boolean", bool)

    def set_string(self, vrs, values):
        self._error(f"setString: value references {list(vrs)}: this FMU has no String variables; ignored")
