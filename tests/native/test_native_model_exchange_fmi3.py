"""The native plant's Model Exchange interface in FMI 3.0 (the FMU Compliance Checker is for FMI 1.0
and 2.0 only, so fmpy is the host here): its model description is valid and names the states, their
derivatives and the event indicators; under fmpy's CVode it computes what the FMI 2.0 interface
computes, on the same held joint speeds; an instance answers as the FMI 2.0 one does."""

from __future__ import annotations

import ctypes
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Model
from fmpy.validation import validate_fmu
from test_native_model_exchange import COMPARED, H, paper_case, run_me

from ballplate.model import plant
from ballplate.model.plant import PlantParams, PlantState

RUN = 2.0  # s of the paper case compared


@pytest.fixture(scope="module")
def plant3(native_fmus3) -> str:
    return native_fmus3["BallPlatePlant"]


def test_fmpy_validates_the_description_and_reads_13_states_and_2_indicators(plant3):
    assert validate_fmu(plant3) == []
    md = read_model_description(plant3, validate=True)
    assert (md.numberOfContinuousStates, md.numberOfEventIndicators) == (13, 2)
    names = [d.variable.name for d in md.derivatives]
    assert names[5] == "der(ball_q)" and [d.variable.derivative.name for d in md.derivatives][5] == "ball_q"
    assert [e.variable.name for e in md.eventIndicators] == ["board_edge_clearance", "margin_above_limit"]
    with zipfile.ZipFile(plant3) as z:
        xml = z.read("modelDescription.xml").decode()
    assert '<ModelExchange modelIdentifier="BallPlatePlant"' in xml and 'needsCompletedIntegratorStep="true"' in xml


@pytest.fixture(scope="module")
def runs(native_fmus, plant3, tmp_path_factory) -> dict[int, np.ndarray]:
    """FMI version -> the plant under CVode on the paper case's held joint speeds for RUN s."""
    cs = paper_case(native_fmus, RUN, tmp_path_factory.mktemp("me3"))
    return {2: run_me(native_fmus["BallPlatePlant"], cs, RUN)[0], 3: run_me(plant3, cs, RUN)[0]}


@pytest.mark.parametrize("name", COMPARED)
def test_cvode_on_the_fmi3_interface_gives_the_fmi2_interfaces_values(runs, name):
    fmi2, fmi3 = runs[2], runs[3]
    assert len(fmi3) == len(fmi2) > RUN / H
    assert np.array_equal(fmi3[name], fmi2[name])  # the same C, the same solver, the same inputs


class Instance3:
    """A Model Exchange instance of the FMI 3.0 plant (fmpy's FMU3Model) and its logged messages."""

    def __init__(self, fmu: str):
        md = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log: list = []
        self.model = FMU3Model(
            guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier="BallPlatePlant", instanceName="me3"
        )
        self.model.instantiate(loggingOn=True, logMessage=lambda env, status, category, text: self.log.append(text))
        self.model.enterInitializationMode(startTime=0.25)
        self.model.exitInitializationMode()

    def vector(self, getter: str, n: int) -> list[float]:
        values = (ctypes.c_double * n)()
        getattr(self.model, getter)(values, n)
        return list(values)


def test_an_fmi3_instance_has_the_plants_states_derivatives_indicators_and_time(plant3):
    me = Instance3(plant3)
    try:
        me.model.updateDiscreteStates()
        me.model.enterContinuousTimeMode()
        me.model.setFloat64([me.vr["q1_dot"], me.vr["q2_dot"], me.vr["q3_dot"]], [0.5, -0.25, 1.0])
        state = PlantState(*me.vector("getContinuousStates", 13))
        assert state == plant.initial_state(PlantParams(), 0.1, 0.28, 0.0, 0.03, -0.02)
        assert me.vector("getContinuousStateDerivatives", 13) == list(
            plant.derivatives(PlantParams(), state, 0.5, -0.25, 1.0)
        )
        assert me.vector("getEventIndicators", 2) == list(plant.event_indicators(PlantParams(), state))
        assert me.model.getFloat64([me.vr["time"]]) == [0.25]  # enterInitializationMode's startTime
    finally:
        me.model.terminate()
        me.model.freeInstance()
