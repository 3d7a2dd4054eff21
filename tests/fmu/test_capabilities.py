"""What the model descriptions claim, checked against what the FMUs do through the FMI API."""

import math

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from ballplate.cosim.master import MasterError, simulate
from ballplate.fmu.build import fmu_kind
from ballplate.fmu.fmi2 import CAPABILITIES
from ballplate.model import plant, reference
from ballplate.model.plant import PlantParams
from ballplate.model.timestate import Command, Measurement, TimeStateController
from helpers.fmu import Slave
from helpers.systems import paper_system

STEPS = [1e-3, 3e-3, 0.5e-3, 7e-3, 2e-3, 1e-3, 11e-3]  # s: a variable communication step


@pytest.mark.parametrize("model", ["BallPlatePlant", "TimeStateController"])
def test_the_capability_flags_are_the_ones_the_build_claims(fmus, model):
    cs = read_model_description(fmus[model]).coSimulation
    for flag, value in CAPABILITIES.items():
        assert getattr(cs, flag) == value, flag
    # no tool needed: a pythonfmu FMU carries its Python, a native one has none
    assert not cs.needsExecutionTool and fmu_kind(fmus[model]) in ("self-contained", "native")
    assert cs.canHandleVariableCommunicationStepSize and not cs.canInterpolateInputs


@pytest.mark.parametrize("model", ["BallPlatePlant", "TimeStateController"])
def test_every_real_start_value_in_the_model_description_reads_back_as_the_fmus_own_default(fmus, model):
    # a master that sets every start value from the XML (fmi2SetReal) must run the shipped defaults
    md = read_model_description(fmus[model])
    s = Slave(fmus[model])
    try:
        reals = [v for v in md.modelVariables if v.type == "Real" and v.start is not None and v.causality != "output"]
        assert {v.name: float(v.start) for v in reals} == {v.name: s.get(v.name) for v in reals}
        if model == "TimeStateController":  # 4 pi and the input xe (0.10000000000000002) are not exact in %.16g
            assert all(float(f"{s.get(name):.16g}") != s.get(name) for name in ("tau_max", "xe"))
    finally:
        s.close()


@pytest.mark.parametrize("model", ["BallPlatePlant", "TimeStateController"])
def test_outputs_declare_no_direct_dependency_on_inputs(fmus, model):
    md = read_model_description(fmus[model])
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert md.outputs and not any(inputs & {d.name for d in u.dependencies} for u in md.outputs)
    if md.modelExchange is None:  # co-simulation alone: none at all (the native plant's name its states)
        assert all(u.dependencies == [] for u in md.outputs)


def test_the_plants_initial_outputs_are_calculated_from_the_start_pose_parameters(fmus):
    md = read_model_description(fmus["BallPlatePlant"])
    outputs = [u for u in md.initialUnknowns if u.variable.causality == "output"]  # (and the native's derivatives)
    deps = {u.variable.name: {v.name for v in u.dependencies} for u in outputs}
    constant = {f"ball_q{c}" for c in "wxyz"} | {"ball_angle", "q1_dot_motor", "q2_dot_motor", "q3_dot_motor"}
    assert set(deps) == {v.name for v in md.modelVariables if v.causality == "output"} - constant  # those start exact
    assert deps["xb_sensed"] == {"xb0", "sensor_noise", "sensor_seed"}
    assert deps["xb"] == {"xb0"} and deps["theta_e"] == {"l", "d", "xe0", "ye0", "theta_e0"}
    assert "board_half_width" in deps["on_board"]
    s = Slave(fmus["BallPlatePlant"], start=dict(xb0=0.01))
    try:
        assert s.get("xb") == 0.01  # not the declared start of the default pose
    finally:
        s.close()


def test_the_plant_with_a_variable_step_equals_the_library_plant(fmus):
    s = Slave(fmus["BallPlatePlant"])
    params = PlantParams()
    state = plant.initial_state(params, **reference.NOMINAL_START)
    try:
        for k, h in enumerate(STEPS * 3):
            speeds = dict(q1_dot=0.4 * math.sin(k), q2_dot=-0.3, q3_dot=1.1 * math.cos(k))
            s.set(**speeds)
            s.step(h)
            state = plant.step(params, state, *speeds.values(), h)
            assert s.get("xb", "yb", "theta_e") == [state.xb, state.yb, plant.outputs(params, state).theta_e]
    finally:
        s.close()


def test_the_controller_with_a_variable_step_equals_the_library_controller(fmus):
    s = Slave(fmus["TimeStateController"])
    lib = TimeStateController()
    params = PlantParams()
    state = plant.initial_state(params, **reference.NOMINAL_START)
    try:
        for h in STEPS * 3:
            y = Measurement.of(plant.outputs(params, state))
            s.set(**y._asdict())
            s.step(h)
            expected = lib.step(y, h)
            assert s.get(*Command._fields) == list(expected)
            state = plant.step(params, state, *expected[:3], h)
    finally:
        s.close()


def test_input_derivatives_are_refused_as_not_supported(fmus):
    s = Slave(fmus["BallPlatePlant"])
    try:
        with pytest.raises(FMICallException):
            s.fmu.setRealInputDerivatives([s.vr("q1_dot")], [1], [0.5])
    finally:
        s.close()


def test_a_call_with_the_wrong_type_is_logged_as_an_error_naming_the_variable_and_ignored(fmus):
    messages = []
    s = Slave(fmus["TimeStateController"], logging=True, logger=messages.append)
    try:
        s.fmu.setReal([s.vr("command_delay")], [1.0])  # an Integer parameter
        s.fmu.getReal([s.vr("phase")])
        assert s.fmu.getInteger([s.vr("command_delay")]) == [-1]
    finally:
        s.close()
    errors = [m for status, m in messages if status == 3]
    assert any("fmi2SetReal on command_delay" in m and "Integer" in m and "ignored" in m for m in errors), errors
    assert any("fmi2GetReal on phase" in m and "wrong type" in m for m in errors), errors


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_get_of_no_variables_returns_none_and_logs_nothing(fmus, fmus3, fmi):
    messages = []
    s = Slave((fmus if fmi == 2 else fmus3)["BallPlatePlant"], logging=True, logger=messages.append)
    try:
        assert list(s.fmu.getReal([]) if fmi == 2 else s.fmu.getFloat64([], 0)) == []
        assert list(s.fmu.getInteger([]) if fmi == 2 else s.fmu.getInt32([], 0)) == []
    finally:
        s.close()
    assert [m for status, m in messages if status >= 1] == []  # it said "fmi2GetReal on : wrong type; ..."


def test_the_first_error_an_fmu_logged_heads_the_masters_failure_message(fmus):
    sc = paper_system(fmus, plant=dict(ye0=0.6))  # unreachable: refused at initialisation, then Discard
    with pytest.raises(MasterError) as err:
        simulate(sc.components, sc.connections, stop_time=0.01, step=1e-3, order=sc.order)
    lines = str(err.value).splitlines()
    assert "fmi2DoStep returned Discard" in lines[0]
    assert lines[1].startswith("  first error logged by the FMU: [Error]") and "invalid parameters" in lines[1]
