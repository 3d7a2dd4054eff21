"""The native plant's Model Exchange interface in its model description (FMI 2.0 and 3.0): the
co-simulation description (cbuild.native_description) with what Model Exchange adds, and nothing of
it moved or changed but the outputs' dependencies.

What it adds (the C side is cmodel/plant_fmu.c's FmuExchange, the model model/plant.py's
derivatives, event_indicators, at_event and check_state):
- the `<ModelExchange>` element before `<CoSimulation>` (FMI 2.0 also `numberOfEventIndicators` on
  the root), with the capabilities the co-simulation interface declares;
- local variables after every existing one (so that no value reference moves): `der(NAME)` for each
  continuous state, in plant.STATE_OUTPUTS' order (FMI 2.0 `derivative` = the state's index, FMI 3.0
  the state's value reference; FMI 3.0's orientation is the array ball_q and so is its derivative),
  then the two event indicators (INDICATORS), which FMI 3.0's `<EventIndicator>` references and FMI
  2.0 shows as plain locals; the units of the derivatives that the description lacks;
- in `<ModelStructure>`: each output's dependencies on the states it is a function of (OUTPUT_STATES;
  co-simulation's "" said: no input, which stays true), `<Derivatives>` (FMI 2.0) or
  `<ContinuousStateDerivative>` (FMI 3.0) with each derivative's states and inputs
  (DERIVATIVE_DEPENDS), the derivatives among the initial unknowns (with the parameters, inputs and
  exact-start states they depend on at initialisation, DERIVATIVE_PARAMETERS), and FMI 3.0's
  `<EventIndicator>`s.
The text is edited in place, line by line, so that the rest stays byte for byte the pythonfmu one's.
"""

from __future__ import annotations

import re
from xml.etree import ElementTree

from ..model import plant

MODEL = "BallPlatePlant"  # the one FMU with a Model Exchange interface
# name, unit, description of the event indicators (plant.event_indicators), in its order
INDICATORS = (
    (
        "board_edge_clearance",
        "m",
        "event indicator: the board's half-width less the ball's larger offset in board axes",
    ),
    ("margin_above_limit", "1", "event indicator: the singularity margin less margin_limit"),
)
DERIVATIVE_UNIT = {"rad": "rad/s", "m": "m/s", "1": "1/s", "rad/s": "rad/s2"}  # a state's unit -> its rate's
NEW_UNITS = {"m/s": 'm="1" s="-1"', "1/s": 's="-1"', "rad/s2": 'rad="1" s="-2"'}  # their BaseUnit attributes
_QUATERNION = ("ball_qw", "ball_qx", "ball_qy", "ball_qz")
_MOTORS = ("q1_dot_motor", "q2_dot_motor", "q3_dot_motor")
_INPUTS = ("q1_dot", "q2_dot", "q3_dot")
# output -> the states (by plant.STATE_OUTPUTS' names) it is a function of (plant.outputs; the sensed
# ones are the true ones under Model Exchange)
OUTPUT_STATES = {
    **{name: (name,) for name in plant.STATE_OUTPUTS},
    "xe": ("q1", "q2"),
    "ye": ("q1", "q2"),
    "theta_e": ("q1", "q2", "q3"),
    "x_ball": ("q1", "q2", "xb"),
    "y_ball": ("q1", "q2", "yb"),
    "on_board": ("q1", "q2", "q3", "xb", "yb"),
    "singularity_margin": ("q1", "q2"),
    "xb_sensed": ("xb",),
    "yb_sensed": ("yb",),
    **{f"{q}_sensed": (q,) for q in _QUATERNION},
}
_SPEEDS = (*_INPUTS, *_MOTORS)  # the joint speeds: the inputs without a lag, the motor states with one
_BALL = ("q1", "q2", "xb", "yb", *_SPEEDS)  # what the ball's velocity and angular velocity depend on
# state -> the states and inputs its derivative depends on (plant.derivatives, any motor_lag)
DERIVATIVE_DEPENDS = {
    "q1": ("q1_dot", "q1_dot_motor"),
    "q2": ("q2_dot", "q2_dot_motor"),
    "q3": ("q3_dot", "q3_dot_motor"),
    "xb": ("q1", "q2", "yb", *_SPEEDS),
    "yb": ("q1", "q2", "xb", *_SPEEDS),
    **{q: (*_BALL, *_QUATERNION) for q in _QUATERNION},
    "ball_angle": _BALL,
    **{m: (i, m) for i, m in zip(_INPUTS, _MOTORS)},
}


_SPEED_PARAMETERS = ("max_joint_speed", "speed_limit_mode", "motor_lag")  # the applied command, the lag
_BALL_PARAMETERS = ("l", "d", *_SPEED_PARAMETERS, "rolling_ratio")  # the Jacobian, eq. 12-13
# state -> the parameters its derivative depends on besides the states and inputs (plant.derivatives)
DERIVATIVE_PARAMETERS = {
    **{name: _SPEED_PARAMETERS for name in ("q1", "q2", "q3", *_MOTORS)},
    "xb": _BALL_PARAMETERS,
    "yb": _BALL_PARAMETERS,
    **{name: (*_BALL_PARAMETERS, "ball_radius") for name in (*_QUATERNION, "ball_angle")},
}


class _Variables:
    """The description's variables: name -> (index from 1, value reference, unit); FMI 3.0's ball_q
    array stands for its four elements."""

    def __init__(self, root: ElementTree.Element, fmi: int):
        self.fmi, self.rows = fmi, {}
        for i, v in enumerate(root.find("ModelVariables"), start=1):
            element = v if fmi == 3 else next(iter(v))
            self.rows[v.get("name")] = (i, int(v.get("valueReference")), element.get("unit"))
        self.next_vr = max(vr for _, vr, _ in self.rows.values()) + 1
        self.count = len(self.rows)
        # the initial unknowns' dependencies as ModelStructure names them (index or value reference)
        tag, key = ("Unknown", "index") if fmi == 2 else ("InitialUnknown", "valueReference")
        found = root.find("ModelStructure").find("InitialUnknowns") if fmi == 2 else root.find("ModelStructure")
        self.initial = {int(u.get(key)): u.get("dependencies", "").split() for u in found.findall(tag)}

    def key(self, name: str) -> str:
        """The variable that holds a state or output of that name (FMI 3.0: an array's element)."""
        if self.fmi == 3 and name in _QUATERNION:
            return "ball_q"
        if self.fmi == 3 and name in {f"{q}_sensed" for q in _QUATERNION}:
            return "ball_q_sensed"
        return name

    def ref(self, name: str) -> int:
        """How ModelStructure names a variable: its index (FMI 2.0) or value reference (FMI 3.0)."""
        index, vr, _ = self.rows[self.key(name)]
        return index if self.fmi == 2 else vr

    def refs(self, names) -> str:
        return " ".join(str(r) for r in sorted({self.ref(n) for n in names}))


def _states(fmi: int) -> list[str]:
    """The continuous states as the description lists them (FMI 3.0: the orientation once, as ball_q)."""
    out = []
    for name in plant.STATE_OUTPUTS:
        key = "ball_q" if fmi == 3 and name in _QUATERNION else name
        if key not in out:
            out.append(key)
    return out


def _depends(names: list[str], fmi: int) -> list[str]:
    """The union of the derivative dependencies of the states that one variable holds."""
    members = _QUATERNION if names == ["ball_q"] else names
    return [d for m in members for d in DERIVATIVE_DEPENDS[m]]


def _initial_depends(v: _Variables, states: list[str]) -> str:
    """The knowns a derivative depends on at initialisation: its inputs and parameters, and for each
    state it depends on that state's own dependencies (a state calculated at initialisation) or the
    state itself (one whose start is exact)."""
    members = _QUATERNION if states == ["ball_q"] else states
    refs = {v.ref(p) for m in members for p in DERIVATIVE_PARAMETERS[m]}
    for known in _depends(states, v.fmi):
        ref = v.ref(known)
        refs |= {int(d) for d in v.initial[ref]} if ref in v.initial else {ref}
    return " ".join(str(r) for r in sorted(refs))


def _fmi2_variable(name: str, vr: int, unit: str, description: str, derivative: int | None) -> str:
    extra = f' derivative="{derivative}"' if derivative is not None else ""
    return (
        f'\t\t<ScalarVariable name="{name}" valueReference="{vr}" description="{description}" causality="local" '
        f'variability="continuous" initial="calculated">\n\t\t\t<Real unit="{unit}"{extra}/>\n\t\t</ScalarVariable>\n'
    )


def _fmi3_variable(name: str, vr: int, unit: str, description: str, derivative: int | None, size: int) -> str:
    extra = f' derivative="{derivative}"' if derivative is not None else ""
    head = (
        f'\t\t<Float64 name="{name}" valueReference="{vr}" description="{description}" causality="local" '
        f'variability="continuous" initial="calculated" unit="{unit}"{extra}'
    )
    return f'{head}>\n\t\t\t<Dimension start="{size}"/>\n\t\t</Float64>\n' if size > 1 else f"{head}/>\n"


def _new_variables(v: _Variables, fmi: int) -> tuple[str, list[tuple[str, int, list[str]]], list[int]]:
    """The local variables' lines, the derivatives (name, its index or vr, the state it is of) and
    the indicators' index or vr."""
    lines, derivatives, indicators, vr, index = [], [], [], v.next_vr, v.count + 1
    for state in _states(fmi):
        _, state_vr, unit = v.rows[state]
        name, description = f"der({state})", f"derivative of {state} (Model Exchange)"
        if fmi == 2:
            lines.append(_fmi2_variable(name, vr, DERIVATIVE_UNIT[unit], description, v.ref(state)))
        else:
            size = 4 if state == "ball_q" else 1
            lines.append(_fmi3_variable(name, vr, DERIVATIVE_UNIT[unit], description, state_vr, size))
        derivatives.append((name, index if fmi == 2 else vr, [state]))
        vr, index = vr + 1, index + 1
    for name, unit, description in INDICATORS:
        make = _fmi2_variable if fmi == 2 else lambda *a: _fmi3_variable(*a, 1)
        lines.append(make(name, vr, unit, description, None))
        indicators.append(index if fmi == 2 else vr)
        vr, index = vr + 1, index + 1
    return "".join(lines), derivatives, indicators


def _insert_before(text: str, marker: str, insert: str) -> str:
    at = text.index(marker)
    return text[:at] + insert + text[at:]


def _element_attributes(text: str, element: str) -> str:
    """The capabilities of the co-simulation element that Model Exchange shares (FMI names them alike)."""
    found = re.search(rf"<{element} ([^>]*)/>", text).group(1)
    keep = (
        "needsExecutionTool",
        "canBeInstantiatedOnlyOncePerProcess",
        "canNotUseMemoryManagementFunctions",
        "canGetAndSetFMUstate",
        "canGetAndSetFMUState",
        "canSerializeFMUstate",
        "canSerializeFMUState",
    )
    pairs = re.findall(r'(\w+)="([^"]*)"', found)
    return " ".join(f'{k}="{val}"' for k, val in pairs if k in keep)


def described(model: str, xml: bytes, fmi: int = 2) -> bytes:
    """The native FMU's model description: with the Model Exchange interface for the plant (MODEL),
    the co-simulation one `xml` as it is for any other model."""
    return with_model_exchange(xml, fmi) if model == MODEL else xml


def with_model_exchange(xml: bytes, fmi: int = 2) -> bytes:
    """The co-simulation model description `xml` of the native plant with its Model Exchange
    interface added (see the module docstring)."""
    text = xml.decode("utf-8")
    root = ElementTree.fromstring(xml)
    v = _Variables(root, fmi)
    lines, derivatives, indicators = _new_variables(v, fmi)
    shared = _element_attributes(text, "CoSimulation")
    needs = 'completedIntegratorStepNotNeeded="false"' if fmi == 2 else 'needsCompletedIntegratorStep="true"'
    text = _insert_before(text, "\t<CoSimulation", f'\t<ModelExchange modelIdentifier="{MODEL}" {shared} {needs}/>\n')
    if fmi == 2:
        text = text.replace('variableNamingConvention="structured"', 'variableNamingConvention="structured" '
                            f'numberOfEventIndicators="{len(INDICATORS)}"', 1)  # fmt: skip
    units = "".join(f'\t\t<Unit name="{u}">\n\t\t\t<BaseUnit {base}/>\n\t\t</Unit>\n' for u, base in NEW_UNITS.items())
    text = _insert_before(text, "\t</UnitDefinitions>", units)
    text = _insert_before(text, "\t</ModelVariables>", lines)
    return _structure(text, v, derivatives, indicators, fmi).encode("utf-8")


def _structure(text: str, v: _Variables, derivatives: list, indicators: list[int], fmi: int) -> str:
    """<ModelStructure> with the outputs' dependencies on the states, the derivatives and indicators."""
    names = {v.ref(n): v.key(n) for n in OUTPUT_STATES if v.key(n) in v.rows}  # index or vr -> variable
    output = (
        r'<Unknown index="(\d+)" dependencies=""/>' if fmi == 2 else r'<Output valueReference="(\d+)" dependencies=""/>'
    )

    def depends(match: re.Match) -> str:
        name = names[int(match.group(1))]
        members = [n for n in OUTPUT_STATES if v.key(n) == v.key(name)]
        states = [s for m in members for s in OUTPUT_STATES[m]]
        return match.group(0).replace('dependencies=""', f'dependencies="{v.refs(states)}"')

    head, tail = text.split("<InitialUnknowns>" if fmi == 2 else "<InitialUnknown ", 1)
    head = re.sub(output, depends, head)
    text = head + ("<InitialUnknowns>" if fmi == 2 else "<InitialUnknown ") + tail
    tag = "Unknown index" if fmi == 2 else "ContinuousStateDerivative valueReference"
    derived = "".join(
        f'\t\t\t<{tag}="{ref}" dependencies="{v.refs(_depends(states, fmi))}"/>\n' if fmi == 2
        else f'\t\t<{tag}="{ref}" dependencies="{v.refs(_depends(states, fmi))}"/>\n'
        for _, ref, states in derivatives
    )  # fmt: skip
    if fmi == 2:
        text = _insert_before(text, "\t\t<InitialUnknowns>", f"\t\t<Derivatives>\n{derived}\t\t</Derivatives>\n")
        initial = "".join(
            f'\t\t\t<Unknown index="{ref}" dependencies="{_initial_depends(v, states)}"/>\n'
            for _, ref, states in derivatives
        )
        return _insert_before(text, "\t\t</InitialUnknowns>", initial)
    text = _insert_before(text, "\t\t<InitialUnknown ", derived)
    initial = "".join(
        f'\t\t<InitialUnknown valueReference="{ref}" dependencies="{_initial_depends(v, states)}"/>\n'
        for _, ref, states in derivatives
    )
    events = "".join(f'\t\t<EventIndicator valueReference="{ref}"/>\n' for ref in indicators)
    return _insert_before(text, "\t</ModelStructure>", initial + events)


__all__ = [
    "DERIVATIVE_DEPENDS",
    "DERIVATIVE_PARAMETERS",
    "INDICATORS",
    "MODEL",
    "OUTPUT_STATES",
    "described",
    "with_model_exchange",
]
