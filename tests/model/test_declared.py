"""Each FMU parameter is declared once, on the model field it stands for (model/declared.py)."""

import dataclasses
import math

import pytest

from ballplate.model import declared, schedule
from ballplate.model.contract import ControllerParams, OrientationMode
from ballplate.model.lq import LqWeights
from ballplate.model.pantograph import Geometry
from ballplate.model.plant import InitialPose, PlantParams
from ballplate.model.schedule import Limits
from ballplate.model.sensor import SensorParams

# every parameter set an FMU carries, and the nested ones inside them
PARAMETER_SETS = (ControllerParams, PlantParams, InitialPose, SensorParams, Geometry, Limits, LqWeights)


def _starts(cls):
    return {v.name: v.start for v in declared.variables(cls)}


@pytest.mark.parametrize("cls", PARAMETER_SETS, ids=lambda c: c.__name__)
def test_every_field_of_a_parameter_set_is_an_fmu_variable_or_marked_internal(cls):
    assert declared.undeclared(cls) == []


def test_a_field_made_without_a_declaration_is_found():
    @dataclasses.dataclass(frozen=True)
    class Params:
        a: float = declared.var(1.0, "m", "a length")
        b: float = 2.0

    assert declared.undeclared(Params) == ["b"]


@pytest.mark.parametrize("cls", PARAMETER_SETS, ids=lambda c: c.__name__)
def test_the_fmu_variables_at_their_start_values_build_the_defaults(cls):
    starts = _starts(cls)
    assert declared.build(cls, starts.__getitem__) == cls()


@pytest.mark.parametrize("cls", PARAMETER_SETS, ids=lambda c: c.__name__)
def test_every_fmu_variable_has_a_description_and_a_start_of_an_fmi_type(cls):
    for v in declared.variables(cls):
        assert v.description and "{" not in v.description, v
        assert type(v.start) in (float, int, bool), v
        assert (v.unit is None) == (type(v.start) is not float), v  # a unit on each Real, on nothing else


def test_the_controllers_variables_come_in_the_order_of_its_fields_with_the_nested_sets_in_place():
    names = [v.name for v in declared.variables(ControllerParams)]
    assert names[:9] == ["l", "d", "x_g", "y_g", "mu3_max", "q_ball", "q_board", "q_psi", "r_mu"]
    limits = [v.name for v in declared.variables(Limits)]
    assert names[names.index("family_size") + 1 :][: len(limits)] == limits
    assert names[names.index("q_goal_w") :][:4] == ["q_goal_w", "q_goal_x", "q_goal_y", "q_goal_z"]


def test_a_nested_set_declared_with_a_suffix_adds_it_to_each_description():
    geometry = {v.name: v.description for v in declared.variables(Geometry)}
    controller = {v.name: v.description for v in declared.variables(ControllerParams)}
    assert controller["l"] == geometry["l"] + " (as the plant)"


def test_an_integer_with_named_values_is_its_enum_and_a_value_outside_it_is_refused_naming_the_choices():
    starts = _starts(ControllerParams)
    assert starts["turn_rule"] == 2 and starts["orientation_mode"] == 0
    tilt = declared.build(ControllerParams, {**starts, "orientation_mode": 1}.__getitem__)
    assert tilt.orientation_mode is OrientationMode.TILT
    with pytest.raises(ValueError, match=r"^turn_rule = 3: must be 0 \(paper\), 1 \(predictive\) or 2 \(scheduled\)$"):
        declared.build(ControllerParams, {**starts, "turn_rule": 3}.__getitem__)
    with pytest.raises(ValueError, match=r"^speed_limit_mode = -1: must be 0 \(refuse\) or 1 \(saturate\)$"):
        declared.build(PlantParams, {**_starts(PlantParams), "speed_limit_mode": -1}.__getitem__)


def test_a_parameters_value_is_its_fmu_variables_and_zero_means_what_its_description_says():
    starts = _starts(ControllerParams)
    assert starts["eps_restart"] == 0.0 and starts["time_budget"] == 0.0
    p = declared.build(ControllerParams, starts.__getitem__)
    assert p.restart_threshold == p.eps_stop and p.budget == math.inf
    q = declared.build(ControllerParams, {**starts, "eps_restart": 1e-5, "time_budget": 12.0}.__getitem__)
    assert q.restart_threshold == 1e-5 and q.budget == 12.0


def test_family_size_takes_the_first_designs_and_refuses_a_size_outside_1_to_all():
    starts = _starts(ControllerParams)
    everything = schedule.FAMILY
    assert starts["family_size"] == len(everything) and ControllerParams().family == everything
    assert declared.build(ControllerParams, {**starts, "family_size": 2}.__getitem__).family == everything[:2]
    for bad in (0, len(everything) + 1):
        with pytest.raises(ValueError, match=f"^family_size = {bad}: must be 1 to {len(everything)}$"):
            declared.build(ControllerParams, {**starts, "family_size": bad}.__getitem__)


def test_the_lq_weights_are_the_fixed_designs():
    starts = {**_starts(ControllerParams), "q_psi": 3.0, "r_mu": 0.5}
    p = declared.build(ControllerParams, starts.__getitem__)
    assert p.weights == LqWeights(q_psi=3.0, r_mu=0.5)


def test_a_value_out_of_range_is_refused_with_its_name_unit_and_range():
    with pytest.raises(ValueError, match=r"^sensor_noise = -1.0 m: must be finite and >= 0$"):
        SensorParams(sensor_noise=-1.0)
    with pytest.raises(ValueError, match=r"^mu3_max = 0.0 rad/s: must be finite and > 0$"):
        ControllerParams(mu3_max=0.0)
    with pytest.raises(ValueError, match=r"^tau_max = nan rad: must be > 0 \(inf allowed\)$"):
        ControllerParams(tau_max=math.nan)


def test_a_rule_across_fields_is_checked_after_the_ranges_with_its_own_message():
    with pytest.raises(ValueError, match=r"^d = 0.5 m: must be finite, 0 <= d < 2 l = 0.4 m$"):
        Geometry(l=0.2, d=0.5)
    assert Geometry(l=0.3, d=0.5).d == 0.5
    with pytest.raises(ValueError, match=r"^eps_restart = 1e-07: must be >= eps_stop = 1e-06 \(or 0 for eps_stop\)$"):
        ControllerParams(eps_restart=1e-7)
    with pytest.raises(ValueError, match=r"^goal: board centre \(0.0, 1.0\) m is out of reach"):
        ControllerParams(y_g=1.0)


@pytest.mark.parametrize("cls", PARAMETER_SETS, ids=lambda c: c.__name__)
def test_each_rule_is_a_named_function_of_the_parameter_set(cls):
    for rule in declared.rules(cls):
        assert rule.__name__.isidentifier() and rule.__doc__, rule
        assert rule(cls()) is None  # the defaults keep it


def test_ranges_are_data_with_their_texts():
    assert declared.POSITIVE.allowed() == "finite and > 0"
    assert declared.Interval(0.0, 1.0, high_open=True).allowed() == "in [0, 1)"
    assert declared.Interval(0.0, math.inf, low_open=True).allowed() == "> 0 (inf allowed)"
    assert declared.OneOf((-1, 0, 1)).allowed() == "-1, 0 or 1"
    assert not declared.FINITE.holds(math.inf) and not declared.POSITIVE.holds(math.nan)
    assert not declared.OneOf((0, 1)).holds(1.0) and not declared.OneOf((0, 1)).holds(True)


def test_the_same_fmu_name_declared_twice_is_refused():
    @dataclasses.dataclass(frozen=True)
    class Inner:
        a: float = declared.var(1.0, "m", "a length")

    @dataclasses.dataclass(frozen=True)
    class Twice:
        a: float = declared.var(1.0, "m", "a length")
        inner: Inner = declared.group(Inner)

    with pytest.raises(TypeError, match=r"Twice: FMU variables declared twice: \['a'\]"):
        declared.variables(Twice)


def test_a_signal_tuples_units_and_descriptions_come_from_its_fields_in_their_order():
    from ballplate.model.contract import COMMAND_DOC, Command

    assert list(COMMAND_DOC) == list(Command._fields)
    assert COMMAND_DOC["mu1"] == ("m/rad", "board x velocity per board angular velocity, u1/u3 (eq. 17)")
    assert COMMAND_DOC["phase"][0] is None  # an Integer has no unit


def test_a_signal_field_without_unit_and_description_is_refused():
    from typing import Annotated, NamedTuple

    class Outputs(NamedTuple):
        a: Annotated[float, declared.Signal("m", "a length")] = 0.0
        b: float = 0.0

    with pytest.raises(TypeError, match=r"Outputs\.b: no Signal\(unit, description\)"):
        declared.signal_docs(Outputs)
