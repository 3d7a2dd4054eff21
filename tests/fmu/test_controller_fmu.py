"""TimeStateController.fmu, built and loaded the way a user loads it (fmpy)."""

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from ballplate.model import plant, reference
from ballplate.model.pantograph import Geometry, inverse
from ballplate.model.plant import PlantParams
from ballplate.model.timestate import Command, Measurement, TimeStateController
from helpers.fmu import Slave, replay_from_state, run_script, try_step
from helpers.inputs import nominal_inputs

INPUTS = Measurement._fields
COMMAND = Command._fields
CONTRACT = {
    "l": ("parameter", "fixed", "m"),
    "d": ("parameter", "fixed", "m"),
    "x_g": ("parameter", "fixed", "m"),
    "y_g": ("parameter", "fixed", "m"),
    "mu3_max": ("parameter", "fixed", "rad/s"),
    "eps_stop": ("parameter", "fixed", "1"),
    "q_ball": ("parameter", "fixed", "1"),
    "q_board": ("parameter", "fixed", "1"),
    "q_psi": ("parameter", "fixed", "1"),
    "r_mu": ("parameter", "fixed", "1"),
    "tau_max": ("parameter", "fixed", "rad"),
    "turn_margin": ("parameter", "fixed", "1"),
    **{n: ("input", "continuous", u) for n, u in zip(INPUTS, ("m", "m", "m", "m", "rad", "rad", "rad"))},
    "q1_dot": ("output", "continuous", "rad/s"),
    "q2_dot": ("output", "continuous", "rad/s"),
    "q3_dot": ("output", "continuous", "rad/s"),
    "mu1": ("output", "continuous", "m/rad"),
    "mu2": ("output", "continuous", "m/rad"),
    "mu3": ("output", "continuous", "rad/s"),
    "phase": ("output", "discrete", None),
    "switches": ("output", "discrete", None),
    "delay": ("output", "discrete", None),
    "command_delay": ("parameter", "fixed", None),
    "restarts": ("output", "discrete", None),
    "holding": ("output", "discrete", None),
    "eps_restart": ("parameter", "fixed", "1"),
    "max_restarts": ("parameter", "fixed", None),
    "mismatch_tol": ("parameter", "fixed", "m"),
    "motor_lag": ("parameter", "fixed", "s"),
    "time_budget": ("parameter", "fixed", "s"),
    "chi_norm": ("output", "continuous", "1"),
    "converged": ("output", "discrete", None),
}


def test_model_description_has_the_contract_and_validates(fmus):
    md = read_model_description(fmus["TimeStateController"])
    assert md.modelName == "TimeStateController" and md.description and md.author and md.version
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    found = {v.name: v for v in md.modelVariables}
    for name, (causality, variability, unit) in CONTRACT.items():
        v = found[name]
        assert (v.causality, v.variability) == (causality, variability), name
        assert v.description, name
        if v.type == "Real":
            assert v.unit == unit, name
    assert found["phase"].type == "Integer" and found["converged"].type == "Boolean"
    assert validate_fmu(fmus["TimeStateController"]) == []


def closed_loop_with_library_plant(ctrl: Slave, n_steps: int, check=None):
    """Library plant + FMU controller, Gauss-Seidel; calls check(fmu_command, inputs) each step."""
    params = PlantParams()
    state = plant.initial_state(params, **reference.NOMINAL_START)
    h = 1e-3
    for _ in range(n_steps):
        y = plant.outputs(params, state)
        inputs = Measurement.of(y)._asdict()
        ctrl.set(**inputs)
        ctrl.step(h)
        cmd = ctrl.get(*COMMAND)
        if check:
            check(cmd, inputs)
        if cmd[COMMAND.index("converged")]:
            break
        state = plant.step(params, state, cmd[0], cmd[1], cmd[2], h)
    return cmd


def test_outputs_equal_the_library_controller_on_the_same_inputs(fmus):
    ctrl = Slave(fmus["TimeStateController"])
    lib = TimeStateController()

    def check(cmd, inputs):
        expected = lib.step(Measurement(**inputs), 1e-3)
        assert cmd == list(expected)

    closed_loop_with_library_plant(ctrl, 3000, check)
    ctrl.close()


def test_phase_machine_seen_through_the_fmu_turns_lands_and_stops(fmus):
    ctrl = Slave(fmus["TimeStateController"])
    seen = []
    closed_loop_with_library_plant(ctrl, 30000, lambda cmd, inputs: seen.append((cmd[6], inputs["theta_e"])))
    phases = [p for p, _ in seen]
    outbound = phases[0]
    assert outbound in (1, -1) and phases[-1] == 0 and -outbound in phases
    landings = [seen[k][1] for k in range(1, len(seen)) if seen[k - 1][0] == -outbound and seen[k][0] != -outbound]
    assert landings and all(abs(tau) < 1e-12 for tau in landings)
    assert ctrl.get("converged") and ctrl.get("chi_norm") <= 1e-6
    assert ctrl.get("switches") == sum(1 for a, b in zip(phases, phases[1:]) if a * b == -1)
    ctrl.close()


def test_get_and_set_state_replays_the_phase_machine_bit_identically(fmus):
    ctrl = Slave(fmus["TimeStateController"])
    closed_loop_with_library_plant(ctrl, 3200)  # 3.2 s into the first excursion
    q1, q2 = inverse(Geometry(), 0.01, 0.34)
    probe = dict(xb=0.001, yb=-0.002, xe=0.01, ye=0.34, theta_e=3.0, q1=q1, q2=q2)

    def run_on(s):
        out = []
        for k in range(50):
            s.set(**{**probe, "theta_e": 3.0 - 0.002 * k})
            s.step()
            out.append(s.get(*COMMAND))
        return out

    first, again, restored = replay_from_state(ctrl, fmus["TimeStateController"], run_on)
    ctrl.close()
    assert again == first
    assert restored == first


def test_two_instances_are_independent_and_reset_runs_the_same_again(fmus):
    a = Slave(fmus["TimeStateController"], instance_name="a")
    b = Slave(fmus["TimeStateController"], instance_name="b", start=dict(mu3_max=1.0))
    first = closed_loop_with_library_plant(a, 200)
    b.set(**nominal_inputs())
    b.step()
    assert abs(b.get("mu3")) == 1.0 and abs(a.get("mu3")) == 2.0
    a.fmu.reset()
    a.initialise()
    assert closed_loop_with_library_plant(a, 200) == first
    a.close()
    b.close()


def test_bad_parameters_and_nan_inputs_are_discarded_with_a_message_and_the_host_survives(fmus):
    proc = run_script("bad_inputs.py", "controller", fmus["TimeStateController"])
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    for label in ("mu3_max", "weights", "goal", "eps", "inf input"):
        assert f"{label}: 2" in out, out
    assert "after fix: ok" in out and "alive" in out
    assert "mu3_max = 0.0" in out and "r_mu = -1.0: must be in [0.0001, 10000]" in out and "out of reach" in out
    assert "input theta_e = inf" in out


def test_a_controller_with_another_l_than_the_plant_holds_the_first_step_then_refuses_with_a_message(fmus):
    proc = run_script("geometry_mismatch.py", fmus["TimeStateController"])
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "first: ok [0.0, 0.0, 0.0]" in out and "holding still for this first step" in out
    assert "mismatch: 2" in out and "plant and controller must have the same l and d" in out and "alive" in out


def test_zero_inputs_on_the_first_step_are_held_then_the_plant_state_is_controlled(fmus):
    s = Slave(fmus["TimeStateController"], start={name: 0.0 for name in nominal_inputs()})  # as fmpy.ssp gives them
    try:
        assert try_step(s) == "ok"  # zeros: not a plant state
        assert s.get("q1_dot", "q2_dot", "q3_dot", "phase") == [0.0, 0.0, 0.0, 0]
        s.set(**nominal_inputs())
        assert try_step(s) == "ok" and s.get("phase") in (1, -1)
    finally:
        s.close()


def test_past_max_restarts_the_fmu_holds_still_and_warns(fmus):
    from ballplate.cosim.master import simulate
    from helpers.systems import paper_system

    sc = paper_system(fmus, controller=dict(turn_rule=1, tau_max=6.283185307179586, max_restarts=1))
    log = []
    r = simulate(sc.components, sc.connections, stop_time=14.0, step=1e-3, order=sc.order, log_to=log.append)
    k = int(r["controller.holding"].argmax())
    assert k > 0 and r["controller.holding"][-1] == 1 and r["controller.restarts"][-1] == 1
    assert (r["controller.q1_dot"][k + 1 :] == 0).all() and r["controller.converged"].sum() == 0
    assert any("max_restarts = 1" in line and "holding still" in line for line in log), log[-3:]


def test_past_its_time_budget_the_fmu_holds_still_wherever_it_is_and_warns(fmus):
    from ballplate.cosim.master import simulate
    from helpers.systems import paper_system

    sc = paper_system(fmus, controller=dict(time_budget=4.0))  # the paper case needs 9.5 s
    log = []
    r = simulate(sc.components, sc.connections, stop_time=6.0, step=1e-3, order=sc.order, log_to=log.append)
    k = int(r["controller.holding"].argmax())
    assert r["time"][k] == pytest.approx(4.001, abs=1.5e-3)  # the command of the sample at 4 s, read after it
    assert (r["controller.q3_dot"][k:] == 0).all() and r["controller.phase"][-1] == 0
    assert r["controller.converged"].sum() == 0
    assert any("time_budget = 4.0 s ran out" in line for line in log), log[-3:]


def test_the_inputs_start_at_the_plants_initial_outputs(fmus):
    plant = Slave(fmus["BallPlatePlant"])
    inputs = {
        v.name: float(v.start) for v in Slave(fmus["TimeStateController"]).md.modelVariables if v.causality == "input"
    }
    try:
        assert inputs == {name: plant.get(name) for name in inputs}  # xb, yb: the ideal sensor reads the truth
    finally:
        plant.close()


def test_alone_with_its_defaults_it_steps_and_warns_once_that_the_plant_does_not_follow(fmus):
    log = []
    s = Slave(fmus["TimeStateController"], logging=True, logger=log.append)
    try:
        assert [try_step(s) for _ in range(200)] == ["ok"] * 200
        warnings = [m for status, m in log if status == 1]
        assert len(warnings) == 1 and "the plant does not follow" in warnings[0], log
        assert not [m for status, m in log if status >= 2]
    finally:
        s.close()
