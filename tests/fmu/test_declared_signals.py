"""The FMUs' inputs and outputs are exactly the model's signals (model/declared.py): one declaration
each, with its unit, description, FMI 3.0 array and the parameters its initial value depends on."""

import pytest
from fmpy import read_model_description

from ballplate.model import contract, declared, plant, sensor

INPUTS = {"BallPlatePlant": (plant.JointSpeeds,), "TimeStateController": (contract.Measurement,)}
OUTPUTS = {"BallPlatePlant": (plant.PlantOutputs, sensor.SensorOutputs), "TimeStateController": (contract.Command,)}


def _declared(classes):
    return [(name, s.unit, s.description) for cls in classes for name, s in declared.signals(cls).items()]


def _of(fmu, causality):
    return [
        (v.name, v.unit, v.description) for v in read_model_description(fmu).modelVariables if v.causality == causality
    ]


@pytest.mark.parametrize("model", sorted(INPUTS))
def test_the_fmus_inputs_and_outputs_are_the_declared_signals_in_their_order(fmus, model):
    assert _of(fmus[model], "input") == _declared(INPUTS[model])
    assert _of(fmus[model], "output") == _declared(OUTPUTS[model])


def test_an_fmi3_array_is_its_declared_members_described_by_its_declaration(fmus3):
    variables = {v.name: v for v in read_model_description(fmus3["BallPlatePlant"]).modelVariables}
    arrays = declared.arrays(*OUTPUTS["BallPlatePlant"])
    assert sorted(arrays) == ["ball_q", "ball_q_sensed"]
    for name, (array, members) in arrays.items():
        assert variables[name].description == f"{array.description}: {', '.join(members)} in this order"
        assert [int(d.start) for d in variables[name].dimensions] == [len(members)]
        assert not set(members) & set(variables)  # the members are no scalars of their own


def test_the_outputs_calculated_at_initialisation_depend_on_the_parameters_their_signals_name(fmus):
    md = read_model_description(fmus["BallPlatePlant"])
    outputs = [u for u in md.initialUnknowns if u.variable.causality == "output"]  # (and the native's derivatives)
    unknowns = {u.variable.name: sorted(d.name for d in u.dependencies) for u in outputs}
    expected = declared.initial_dependencies(*OUTPUTS["BallPlatePlant"])
    assert unknowns == {name: sorted(params) for name, params in expected.items()}


def test_an_input_that_reads_another_fmus_output_has_its_unit_and_says_where_it_comes_from():
    xb = declared.signals(contract.Measurement)["xb"]
    true = declared.signals(plant.PlantOutputs)["xb"]
    assert xb.unit == true.unit and xb.description == f"{true.description} (plant output xb_sensed or xb)"


def test_the_built_in_scenario_wires_what_the_signals_declare():
    from importlib import resources

    from ballplate.cosim import scenario

    text = resources.files("ballplate.analysis").joinpath("scenarios", "paper.toml").read_text()
    sc = scenario.parse(text, "paper", resources.files("ballplate.analysis"), ("BallPlatePlant", "TimeStateController"))
    assert [(c.src, c.dst) for c in sc.connections] == contract.wiring()
