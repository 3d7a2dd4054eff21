"""A Scenario is a value: never changed, each change a new one, picklable for the sweeps' workers."""

import dataclasses
import pickle

import pytest

from ballplate.cosim import scenario
from ballplate.cosim.system import Component, Connection

TOML = """
[experiment]
stop_time = 2.0
order = ["controller", "plant"]
[components.plant]
fmu = "Plant"
[components.plant.start]
xb0 = 0.03
[components.controller]
fmu = "Controller"
[connections]
links = ["plant.xb -> controller.xb", "controller.q1_dot -> plant.q1_dot"]
"""


@pytest.fixture
def sc(tmp_path):
    return scenario.parse(TOML, "<test>", tmp_path, named=("Plant", "Controller"))


def test_its_fields_cannot_be_set_nor_its_start_values_changed(sc):
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.stop_time = 3.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.components[0].fmu = "other.fmu"
    with pytest.raises(TypeError):
        sc.components[0].start["xb0"] = 0.01
    assert (
        isinstance(sc.components, tuple) and isinstance(sc.connections, tuple) and sc.order == ("controller", "plant")
    )


def test_each_change_is_a_new_scenario_and_the_old_one_is_as_it_was(sc):
    moved = sc.with_starts({"plant": {"xb0": 0.01, "yb0": -0.02}})
    assert dict(moved.components[0].start) == {"xb0": 0.01, "yb0": -0.02}
    assert dict(sc.components[0].start) == {"xb0": 0.03}
    resolved = scenario.resolve(moved, {"Plant": "p.fmu", "Controller": "c.fmu"})
    assert [c.fmu for c in resolved.components] == ["p.fmu", "c.fmu"] and resolved.named_fmus == frozenset()
    assert [c.fmu for c in moved.components] == ["Plant", "Controller"] and moved.named_fmus == {"Plant", "Controller"}
    assert sc.replace(stop_time=5.0).stop_time == 5.0 and sc.stop_time == 2.0


def test_start_values_for_an_instance_it_does_not_have_are_refused(sc):
    with pytest.raises(scenario.ScenarioError, match=r"<test>: no instance 'plnt' \(instances: plant, controller\)"):
        sc.with_starts({"plnt": {"xb0": 0.01}})


def test_its_options_are_its_experiment_with_the_changes_given(sc):
    o = sc.options(step=0.002, algorithm=None, csv="run.csv")
    assert (o.stop_time, o.step, o.algorithm, o.order, o.every) == (
        2.0,
        0.002,
        "gauss-seidel",
        ("controller", "plant"),
        1,
    )
    assert sc.as_run(o).step == 0.002 and sc.step == 0.001
    with pytest.raises(ValueError, match="step 0.0: must be a finite number > 0 s"):
        sc.replace(step=0.0).options()


def test_it_pickles_to_an_equal_scenario(sc):
    again = pickle.loads(pickle.dumps(sc))
    assert again == sc and hash(again) == hash(sc)
    assert again.components[0] == Component("plant", "Plant", {"xb0": 0.03})
    assert again.connections[0] == Connection("plant.xb", "controller.xb")
