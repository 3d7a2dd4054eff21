"""The FMI 3.0 dialect of the FMU base (slave.SafeSlave): pythonfmu3's Fmi3Slave, its variable types, accessors and
model description, with what pythonfmu3 0.3.4 lacks made good here.

Against the FMI 2.0 dialect: Float64, Int32 and UInt64 (a declaration marked unsigned, the seed)
instead of Real and Integer; the arrays of the adapter's ARRAYS as one Float64 array each (the
quaternion `ball_q`); an independent `time` (value reference 0); the capability flags with their
FMI 3.0 spellings, every one written out; a ModelStructure with Output and InitialUnknown elements
and their true dependencies.

pythonfmu3 0.3.4 and what is done about it (each has a test):
- it never calls setup_experiment: the start time never reaches Python, so the first doStep says
  where time starts (SafeSlave);
- its builder writes canHandleVariableCommunicationStepSize from another flag's value, and ignores
  the FMI 2.0 spellings: every flag is written here;
- an instance attribute default_experiment = None hides the class's: it is taken from the class;
- its array setters call np.reshape(newshape=...), gone in NumPy 2.4: our accessors and FMU state
  never use them (variables.py, state.py);
- it imports numpy for every variable created with dimensions (only to check it is there): the FMUs
  carry no numpy, so the arrays get their dimension after they are created;
- any Python exception becomes fmi3Fatal: none escapes (SafeSlave);
- the C functions it does not implement (fmi3GetFloat32 and others) throw C++ exceptions across
  the C interface, which aborts the host: the FMU's binary answers them itself (native/fmi3.c).
Inside an FMU, pythonfmu3's classes come from the copy the FMU carries (`_pythonfmu3/`), like
pythonfmu's for FMI 2.0 (fmi2.py).
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

if (Path(__file__).parent / "_pythonfmu3").is_dir():  # inside an FMU
    from ._pythonfmu3.enums import Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability
    from ._pythonfmu3.fmi3slave import Fmi3Slave
    from ._pythonfmu3.variables import Boolean, Dimension, Float64, Int32, UInt64
else:
    from pythonfmu3.enums import Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability
    from pythonfmu3.fmi3slave import Fmi3Slave
    from pythonfmu3.variables import Boolean, Dimension, Float64, Int32, UInt64

from .protocol import Causality, Registration, Variable
from .units import add_units

RUNTIME_PACKAGE = "pythonfmu3"
RUNTIME_MODULES = (
    "fmi3slave.py",
    "enums.py",
    "variables.py",
    "logmsg.py",
    "default_experiment.py",
    "_version.py",
    "cosimulation.py",
    "modelexchange.py",
    "variable_types.py",
    "unit.py",
)
# every CoSimulation capability of FMI 3.0, written out (checked through the API: tests/fmu/test_fmi3.py)
CAPABILITIES = dict(
    needsExecutionTool=False,
    canBeInstantiatedOnlyOncePerProcess=False,
    canGetAndSetFMUState=True,
    canSerializeFMUState=True,
    providesDirectionalDerivatives=False,
    providesAdjointDerivatives=False,
    providesPerElementDependencies=False,
    canHandleVariableCommunicationStepSize=True,
    maxOutputDerivativeOrder=0,
    recommendedIntermediateInputSmoothness=0,
    providesIntermediateUpdate=False,
    mightReturnEarlyFromDoStep=False,
    canReturnEarlyAfterIntermediateUpdate=False,
    hasEventMode=False,
    providesEvaluateDiscreteStates=False,
)
_CAUSALITY = {
    Causality.PARAMETER: Fmi3Causality.parameter,
    Causality.INPUT: Fmi3Causality.input,
    Causality.OUTPUT: Fmi3Causality.output,
    Causality.INDEPENDENT: Fmi3Causality.independent,
}

__all__ = ["CAPABILITIES", "Fmi3Dialect", "RUNTIME_MODULES", "RUNTIME_PACKAGE"]


def _fmi_type(vtype: type, unsigned: bool) -> tuple[str, type]:
    if vtype is float:
        return "Float64", Float64
    if vtype is bool:
        return "Boolean", Boolean
    return ("UInt64", UInt64) if unsigned else ("Int32", Int32)


def _text(value) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


class Fmi3Dialect(Fmi3Slave):
    """pythonfmu3's Fmi3Slave as the FMU base uses it (mixed in after SafeSlave): protocol.Dialect, and
    of the base only what protocol.Base lists."""

    _call_prefix = "fmi3"
    _arrays = True  # the adapter's ARRAYS are array variables
    _start_from_first_step = True
    _status_error, _status_warning = Fmi3Status.error, Fmi3Status.warning

    def _declare_standard_variables(self) -> None:
        """time, the independent variable (value reference 0), held in the base's time of the last step's end."""
        self._declare_variable(Variable("time", Causality.INDEPENDENT, float, "s", "simulation time"), ("_time",))

    def _register(self, variable: Variable, *, size: int) -> Registration:
        """A variable of pythonfmu3's (an array of `size` Float64 when size > 1)."""
        fmi_type, cls = _fmi_type(variable.vtype, variable.unsigned)
        if variable.causality is Causality.PARAMETER:
            variability = Fmi3Variability.fixed
        else:
            variability = Fmi3Variability.continuous if variable.vtype is float else Fmi3Variability.discrete
        if variable.causality in (Causality.INPUT, Causality.INDEPENDENT):
            initial = None
        else:
            initial = Fmi3Initial.calculated if variable.calculated else Fmi3Initial.exact
        var = cls(
            variable.name,
            causality=_CAUSALITY[variable.causality],
            variability=variability,
            initial=initial,
            description=variable.description,
            getter=lambda: None,
        )  # values come from our accessors, never from pythonfmu3's
        if size > 1:  # set after: pythonfmu3 imports numpy for any variable created with dimensions
            var._dimensions = [Dimension(start=str(size))]
        self.register_variable(var)
        return Registration(var.value_reference, fmi_type)

    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:  # noqa: B006 (pythonfmu's signature)
        """pythonfmu3's model description made right: every capability flag, the default experiment,
        units, exact start values, the true ModelStructure."""
        self.default_experiment = getattr(type(self), "default_experiment", None)
        for v in self.vars.values():  # pythonfmu3 asks each variable's start through our accessors
            if v.causality == Fmi3Causality.independent:
                v.start = None
        root = super().to_xml(CAPABILITIES)
        cs = root.find("CoSimulation")
        for flag, value in CAPABILITIES.items():
            cs.set(flag, _text(value))
        variables = {e.get("name"): e for e in root.find("ModelVariables")}
        time = variables["time"]
        for attribute in ("start", "initial"):
            time.attrib.pop(attribute, None)
        floats = {n: e for n, e in variables.items() if e.tag == "Float64"}
        self._exact_starts([(n, e) for n, e in floats.items() if e.get("start") is not None])
        add_units(root, self._units, floats, after="CoSimulation")
        self._structure(root)
        return root

    def _structure(self, root: Element) -> None:
        """Outputs with no direct dependency on the inputs; the calculated ones as initial unknowns,
        with the parameters their initial value depends on (value references)."""
        vr = {v.name: v.value_reference for v in self.vars.values()}
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = [v for v in self.vars.values() if v.causality == Fmi3Causality.output]
        for v in outputs:
            SubElement(structure, "Output", valueReference=str(v.value_reference), dependencies="")
        for v in outputs:
            members = self._members(v.name)
            deps = sorted({vr[p] for m in members for p in self._initial_dependencies.get(m, ())})
            if any(m in self._initial_dependencies for m in members):
                SubElement(
                    structure,
                    "InitialUnknown",
                    valueReference=str(v.value_reference),
                    dependencies=" ".join(map(str, deps)),
                )

    def get_float64(self, vrs):
        return self._get(vrs, "Float64", float)

    def get_int32(self, vrs):
        return self._get(vrs, "Int32", int)

    def get_int64(self, vrs):
        return self._get(vrs, "Int64", int)

    def get_uint64(self, vrs):
        return [ctypes.c_uint64(v) for v in self._get(vrs, "UInt64", int)]  # pythonfmu3 reads .value

    def get_boolean(self, vrs):
        return self._get(vrs, "Boolean", bool)

    def get_string(self, vrs):
        self._error(f"fmi3GetString: value references {list(vrs)}: this FMU has no String variables")
        return [""] * sum(map(self._size, vrs))  # one for each value the wrapper reads

    def set_float64(self, vrs, values):
        self._set(vrs, values, "Float64", float)

    def set_int32(self, vrs, values):
        self._set(vrs, values, "Int32", int)

    def set_int64(self, vrs, values):
        self._set(vrs, values, "Int64", int)

    def set_uint64(self, vrs, values):
        self._set(vrs, values, "UInt64", int)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, "Boolean", bool)

    def set_string(self, vrs, values):
        self._error(f"fmi3SetString: value references {list(vrs)}: this FMU has no String variables; ignored")
