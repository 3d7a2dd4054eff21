"""The FMUs' parameters are exactly the model's declarations (model/declared.py), in both FMI versions."""

import pytest
from fmpy import read_model_description

from ballplate.model import declared, plant, sensor
from ballplate.model.contract import ControllerParams

DECLARED = {
    "BallPlatePlant": [
        *declared.variables(plant.PlantParams),
        *declared.variables(plant.InitialPose),
        *declared.variables(sensor.SensorParams),
    ],
    "TimeStateController": declared.variables(ControllerParams),
}
FMI_TYPES = {float: ("Real", "Float64"), int: ("Integer", "Int32", "UInt64"), bool: ("Boolean",)}


def _parameters(fmu):
    return [v for v in read_model_description(fmu).modelVariables if v.causality == "parameter"]


@pytest.mark.parametrize("model", sorted(DECLARED))
@pytest.mark.parametrize("version", ["fmus", "fmus3"])
def test_the_fmus_parameters_are_the_declared_variables_in_their_order(request, version, kind, model):
    fmu = request.getfixturevalue(f"{kind}_{version}")[model]
    got = [(v.name, v.description, v.unit) for v in _parameters(fmu)]
    assert got == [(d.name, d.description, d.unit) for d in DECLARED[model]]


@pytest.mark.parametrize("model", sorted(DECLARED))
def test_each_parameters_start_and_fmi_type_are_its_declared_default(fmus, model):
    for v, d in zip(_parameters(fmus[model]), DECLARED[model], strict=True):
        assert v.type in FMI_TYPES[type(d.start)], (v.name, v.type)
        start = {"Real": float, "Integer": int, "Boolean": lambda s: s in ("true", True)}[v.type](v.start)
        assert start == d.start, v.name


@pytest.mark.parametrize("model", sorted(DECLARED))
def test_the_parameters_value_references_come_before_every_input_and_output(fmus, model):
    variables = read_model_description(fmus[model]).modelVariables
    parameters = [v.valueReference for v in variables if v.causality == "parameter"]
    others = [v.valueReference for v in variables if v.causality in ("input", "output")]
    assert parameters == list(range(len(parameters))) and min(others) == len(parameters)
