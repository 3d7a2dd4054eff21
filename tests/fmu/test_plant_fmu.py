"""BallPlatePlant.fmu, built and loaded the way a user loads it (fmpy)."""

import math
from dataclasses import asdict

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from ballplate.model import plant
from ballplate.model.plant import PlantParams
from helpers.fmu import Slave, replay_from_state, run_script
from helpers.odes import tight_reference

CONTRACT = {
    # name: (causality, variability, unit)
    "l": ("parameter", "fixed", "m"),
    "d": ("parameter", "fixed", "m"),
    "board_half_width": ("parameter", "fixed", "m"),
    "xe0": ("parameter", "fixed", "m"),
    "ye0": ("parameter", "fixed", "m"),
    "theta_e0": ("parameter", "fixed", "rad"),
    "xb0": ("parameter", "fixed", "m"),
    "yb0": ("parameter", "fixed", "m"),
    "q1_dot": ("input", "continuous", "rad/s"),
    "q2_dot": ("input", "continuous", "rad/s"),
    "q3_dot": ("input", "continuous", "rad/s"),
    "q1": ("output", "continuous", "rad"),
    "q2": ("output", "continuous", "rad"),
    "q3": ("output", "continuous", "rad"),
    "xe": ("output", "continuous", "m"),
    "ye": ("output", "continuous", "m"),
    "theta_e": ("output", "continuous", "rad"),
    "xb": ("output", "continuous", "m"),
    "yb": ("output", "continuous", "m"),
    "x_ball": ("output", "continuous", "m"),
    "y_ball": ("output", "continuous", "m"),
    "on_board": ("output", "discrete", None),
    "singularity_margin": ("output", "continuous", "1"),
}
OUTPUTS = [n for n, c in CONTRACT.items() if c[0] == "output" and n != "on_board"]
SPEEDS = dict(q1_dot=0.4, q2_dot=-0.3, q3_dot=1.1)


def test_model_description_has_the_contract_and_validates(fmus):
    md = read_model_description(fmus["BallPlatePlant"])
    assert md.modelName == "BallPlatePlant" and md.description and md.author and md.version
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.defaultExperiment is not None
    found = {v.name: v for v in md.modelVariables}
    for name, (causality, variability, unit) in CONTRACT.items():
        v = found[name]
        assert (v.causality, v.variability) == (causality, variability), name
        assert v.description, name
        if v.type == "Real":
            assert v.unit == unit, name
        if causality == "output":  # calculated from the parameters at initialisation
            assert v.initial == "calculated" and v.start is None, name
    assert validate_fmu(fmus["BallPlatePlant"]) == []


def test_initial_outputs_show_the_start_pose(fmus):
    s = Slave(fmus["BallPlatePlant"], start=dict(xe0=0.05, ye0=0.3, theta_e0=0.2))
    xe, ye, theta_e, on_board = s.get("xe", "ye", "theta_e", "on_board")
    s.close()
    assert abs(xe - 0.05) < 1e-14 and abs(ye - 0.3) < 1e-14 and abs(theta_e - 0.2) < 1e-14 and on_board


def test_constant_joint_speeds_equal_the_library_plant_to_the_last_bit(fmus):
    s = Slave(fmus["BallPlatePlant"])
    s.set(**SPEEDS)
    params = PlantParams()
    state = plant.initial_state(params, xe0=0.10, ye0=0.28, theta_e0=0.0, xb0=0.03, yb0=-0.02)
    for _ in range(500):
        s.step()
        state = plant.step(params, state, SPEEDS["q1_dot"], SPEEDS["q2_dot"], SPEEDS["q3_dot"], 1e-3)
        assert s.get(*OUTPUTS) == [getattr(plant.outputs(params, state), n) for n in OUTPUTS]
    s.close()


def test_constant_joint_speeds_agree_with_a_tight_ode_solution(fmus):
    s = Slave(fmus["BallPlatePlant"])
    s.set(**SPEEDS)
    s0 = plant.initial_state(PlantParams(), xe0=0.10, ye0=0.28, theta_e0=0.0, xb0=0.03, yb0=-0.02)
    for _ in range(500):
        s.step()
    ref = tight_reference(s0, list(SPEEDS.values()), 0.5)
    np.testing.assert_allclose(s.get("q1", "q2", "q3", "xb", "yb"), ref[:5], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.get("ball_qw", "ball_qx", "ball_qy", "ball_qz"), ref[5:9], rtol=0, atol=1e-9)
    s.close()


def test_simulate_fmu_runs_it_with_output_interval_as_the_step(fmus):
    result = simulate_fmu(
        fmus["BallPlatePlant"],
        stop_time=0.1,
        output_interval=1e-3,
        start_values=dict(q1_dot=0.4),
        output=["xe", "theta_e"],
    )
    params = PlantParams()
    s = plant.initial_state(params, **asdict(plant.InitialPose()))
    expected = [plant.outputs(params, s)]
    for _ in range(100):  # the library plant with the same speed held over steps of 1 ms
        s = plant.step(params, s, 0.4, 0.0, 0.0, 1e-3)
        expected.append(plant.outputs(params, s))
    assert len(result) == 101 and np.allclose(result["time"], np.arange(101) * 1e-3, rtol=0, atol=1e-12)
    assert np.array_equal(result["xe"], [y.xe for y in expected])
    assert np.array_equal(result["theta_e"], [y.theta_e for y in expected])


def run_on(s, n=100):
    """Outputs over n steps with a varying Motor 3 speed."""
    out = []
    for k in range(n):
        s.set(q3_dot=math.sin(k / 10))
        s.step()
        out.append(s.get(*OUTPUTS))
    return out


def test_get_and_set_state_replays_bit_identically(fmus):
    s = Slave(fmus["BallPlatePlant"])
    s.set(**SPEEDS)
    for _ in range(100):
        s.step()
    first, again, restored = replay_from_state(s, fmus["BallPlatePlant"], run_on)
    s.close()
    assert again == first
    assert restored == first  # serialized and restored into a fresh instance


def test_two_instances_are_independent_and_reset_runs_the_same_again(fmus):
    a = Slave(fmus["BallPlatePlant"], instance_name="a")
    b = Slave(fmus["BallPlatePlant"], instance_name="b", start=dict(xe0=-0.05))
    a.set(**SPEEDS)
    for _ in range(50):
        a.step()
        b.step()
    first = a.get(*OUTPUTS)
    assert b.get("xe") == -0.05 or abs(b.get("xe") + 0.05) < 1e-14  # b did not move
    a.fmu.reset()
    a.initialise()
    a.set(**SPEEDS)
    for _ in range(50):
        a.step()
    assert a.get(*OUTPUTS) == first
    a.close()
    b.close()


def test_bad_parameters_and_nan_inputs_are_discarded_with_a_message_and_the_host_survives(fmus):
    proc = run_script("bad_inputs.py", "plant", fmus["BallPlatePlant"])
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "negative l: 2" in out and "unreachable: 2" in out and "nan input: 2" in out and "after fix: ok" in out
    assert "l = -1.0 m: must be finite and > 0" in out and "out of reach" in out and "input q1_dot = nan" in out
    assert "alive" in out
