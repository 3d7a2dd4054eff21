"""The FMI 3.0 variants of both FMUs (pythonfmu3): the same model code and adapters on the FMI 3.0
dialect, their model descriptions, what pythonfmu3 0.3.4 lacks made good (each test fails without
its workaround), and runs through our master equal to the FMI 2.0 ones bit for bit, alone and mixed."""

import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from ballplate.analysis.builtin import array_members
from ballplate.cosim.master import simulate
from ballplate.fmu.build import fmu_kind
from helpers.fmu import SCRIPTS, Slave, compile_c_host, replay_from_state, run_script
from helpers.systems import paper_system
from helpers.valgrind import VALGRIND, fmu_binary_errors

MODELS = ("BallPlatePlant", "TimeStateController")
QUATERNION = {
    f"plant.{m}": f"plant.{a}[{i}]"
    for a, ms in array_members("BallPlatePlant").items()
    for i, m in enumerate(ms, start=1)
}  # the FMI 2.0 plant's columns as the FMI 3.0 plant's


def xml(fmu: str) -> ElementTree.Element:
    with zipfile.ZipFile(fmu) as z:
        return ElementTree.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_finds_no_problem_in_either_model_description(fmus3, model):
    assert validate_fmu(fmus3[model]) == []


@pytest.mark.parametrize("model", MODELS)
def test_every_capability_flag_is_written_and_the_step_may_vary(fmus3, model):
    from ballplate.fmu.fmi3 import CAPABILITIES

    cs = xml(fmus3[model]).find("CoSimulation")
    assert {k: cs.get(k) for k in CAPABILITIES} == {k: str(v).lower() for k, v in CAPABILITIES.items()}
    assert cs.get("canHandleVariableCommunicationStepSize") == "true"  # pythonfmu3 writes another flag's value


@pytest.mark.parametrize("model", MODELS)
def test_the_variables_are_the_fmi2_ones_with_wider_types_an_array_and_time(fmus, fmus3, model):
    # (the native plant's Model Exchange locals, der(...) and the event indicators: tests/native)
    two = {v.name: v for v in read_model_description(fmus[model]).modelVariables if v.causality != "local"}
    three = {v.name: v for v in read_model_description(fmus3[model]).modelVariables if v.causality != "local"}
    arrays = array_members(model)
    members = {m for ms in arrays.values() for m in ms}
    expected = {n for n in two if n not in members} | {"time"} | set(arrays)
    assert set(three) == expected
    assert three["time"].causality == "independent" and three["time"].valueReference == 0
    kinds = {"Real": "Float64", "Boolean": "Boolean", "Integer": "Int32"}
    for name, v in two.items():
        if name in three:
            want = "UInt64" if name == "sensor_seed" else kinds[v.type]
            assert (three[name].type, three[name].causality, three[name].unit, three[name].description) == (
                want,
                v.causality,
                v.unit,
                v.description,
            ), name
    for name in arrays:
        q = three[name]
        assert q.type == "Float64" and [int(d.start) for d in q.dimensions] == [4] and q.causality == "output"
    assert set(arrays) == ({"ball_q", "ball_q_sensed"} if model == "BallPlatePlant" else set())


def test_the_model_structure_has_the_true_dependencies(fmus, fmus3):
    two, three = read_model_description(fmus["BallPlatePlant"]), read_model_description(fmus3["BallPlatePlant"])
    name3 = {v.valueReference: v.name for v in three.modelVariables}
    outputs3 = {v.name for v in three.modelVariables if v.causality == "output"}
    assert not any(d.causality == "input" for u in three.outputs for d in u.dependencies)  # no direct feedthrough
    if three.modelExchange is None:  # (the native plant's outputs depend on its states)
        assert all(u.dependencies == [] for u in three.outputs)
    array_of = {m: a for a, ms in array_members("BallPlatePlant").items() for m in ms}
    initial2 = {}  # an array's members as one unknown (their dependencies together)
    for u in (u for u in two.initialUnknowns if u.variable.causality == "output"):  # (the native's derivatives too)
        name = array_of.get(u.variable.name, u.variable.name)
        initial2[name] = sorted(set(initial2.get(name, [])) | {d.name for d in u.dependencies})
    structure = xml(fmus3["BallPlatePlant"]).find("ModelStructure")
    initial3 = {
        name3[int(e.get("valueReference"))]: sorted(name3[int(d)] for d in e.get("dependencies").split())
        for e in structure.findall("InitialUnknown")
        if name3[int(e.get("valueReference"))] in outputs3
    }
    assert initial3 == initial2


@pytest.mark.parametrize("model", MODELS)
def test_the_default_experiment_is_in_the_model_description(fmus3, model):
    de = read_model_description(fmus3[model]).defaultExperiment  # pythonfmu3 drops the class's
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 30.0, 0.001)


def test_a_run_may_start_at_any_time_though_pythonfmu3_never_passes_it_on(fmus3):
    s = Slave(fmus3["BallPlatePlant"], start_time=5.0)
    try:
        s.set(q1_dot=0.2)
        for _ in range(5):
            s.step()  # from t = 5 s: accepted, the first step sets where time starts
        assert s.get("time") == pytest.approx(5.005)
        s.t += 1.0
        with pytest.raises(FMICallException, match=r"status 2 \(discard\)"):
            s.step()  # then a gap is refused as in FMI 2.0
    finally:
        s.close()


def test_the_state_of_an_fmu_with_an_array_round_trips_bit_for_bit(fmus3):
    # pythonfmu3 would set the array through np.reshape(newshape=...), gone in NumPy 2.4: Fatal
    s = Slave(fmus3["BallPlatePlant"])

    def run_on(slave):
        out = []
        for k in range(40):
            slave.set(q1_dot=0.3 * np.sin(k / 7), q3_dot=1.0)
            slave.step()
            out.append((slave.get("xb"), tuple(slave.get("ball_q"))))
        return out

    try:
        for _ in range(30):
            s.set(q1_dot=0.2, q3_dot=0.5)
            s.step()
        first, again, restored = replay_from_state(s, fmus3["BallPlatePlant"], run_on)
    finally:
        s.close()
    assert first == again == restored


def test_the_functions_pythonfmu3_leaves_out_return_an_error_not_an_abort(fmus3):
    code = f"""
import sys
sys.path.insert(0, {str(SCRIPTS.parent)!r})
from fmpy.fmi1 import FMICallException
from helpers.fmu import Slave
log = []
s = Slave({fmus3["BallPlatePlant"]!r}, logging=True, logger=log.append)
from fmpy.fmi3 import fmi3Float32, fmi3ValueReference
vr, value = (fmi3ValueReference * 1)(1), (fmi3Float32 * 1)()
for call in (lambda: s.fmu.fmi3GetFloat32(s.fmu.component, vr, 1, value, 1),
             lambda: s.fmu.fmi3EnterEventMode(s.fmu.component)):
    try:
        call()
        print("accepted")
    except FMICallException as e:
        print("status", e.status)
print([m for st, m in log if st == 3])
s.step()
s.close()
print("alive")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]  # pythonfmu3's own binary throws a C++ exception: abort
    assert proc.stdout.count("status 3") == 2 and "alive" in proc.stdout
    assert "fmi3GetFloat32: not supported by this FMU: no Float32 variables" in proc.stdout


@pytest.fixture(scope="module")
def fmi2_run(fmus):
    sc = paper_system(fmus)
    return simulate(sc.components, sc.connections, stop_time=12.0, step=1e-3, order=sc.order)


@pytest.mark.parametrize("plant, controller", [(3, 3), (3, 2), (2, 3)], ids=["fmi3", "fmi3-plant", "fmi3-controller"])
def test_the_paper_case_through_fmi3_fmus_equals_fmi2_bit_for_bit(fmus, fmus3, fmi2_run, plant, controller):
    pick = {2: fmus, 3: fmus3}
    sc = paper_system(
        {
            "BallPlatePlant": pick[plant]["BallPlatePlant"],
            "TimeStateController": pick[controller]["TimeStateController"],
        }
    )
    r = simulate(sc.components, sc.connections, stop_time=12.0, step=1e-3, order=sc.order)
    for column in fmi2_run.columns:
        other = QUATERNION.get(column, column) if plant == 3 else column
        assert np.array_equal(r[other], fmi2_run[column]), column
    assert r["controller.converged"][-1] == 1


def test_checkpoint_and_resume_through_fmi3_write_the_rows_of_one_run(fmus3, tmp_path):
    sc = paper_system(fmus3)
    whole = simulate(sc.components, sc.connections, stop_time=2.0, step=1e-3, order=sc.order)
    simulate(sc.components, sc.connections, stop_time=1.0, step=1e-3, order=sc.order, checkpoint=tmp_path / "ck.json")
    rest = simulate(
        sc.components, sc.connections, stop_time=2.0, step=1e-3, order=sc.order, resume=tmp_path / "ck.json"
    )
    assert np.array_equal(rest.data, whole.data[1001:])


def test_the_fmi3_plant_with_a_variable_step_equals_the_library(fmus3):
    from ballplate.model import plant, reference

    params = plant.PlantParams()
    state = plant.initial_state(params, **reference.NOMINAL_START)
    s = Slave(fmus3["BallPlatePlant"])
    try:
        for k, h in enumerate([1e-3, 3e-3, 0.5e-3, 7e-3, 2e-3, 11e-3]):
            s.set(q1_dot=0.3, q2_dot=-0.1 * k, q3_dot=1.0)
            s.step(h)
            state = plant.step(params, state, 0.3, -0.1 * k, 1.0, h)
        y = plant.outputs(params, state)
        assert [s.get("xb"), s.get("theta_e"), *s.get("ball_q")] == [
            y.xb,
            y.theta_e,
            y.ball_qw,
            y.ball_qx,
            y.ball_qy,
            y.ball_qz,
        ]
    finally:
        s.close()


# -- hosts ---------------------------------------------------------------------------------
@pytest.mark.parametrize("host", ["fmpy plant", "fmpy controller", "our master"])
def test_fresh_fmpy_hosts_of_fmi3_fmus_all_exit_with_rc_0(fmus3, host):
    args = {
        "fmpy plant": ["fmpy", fmus3["BallPlatePlant"]],
        "fmpy controller": ["fmpy", fmus3["TimeStateController"]],
        "our master": ["master", fmus3["BallPlatePlant"], fmus3["TimeStateController"]],
    }[host]
    codes = [run_script("host_exit.py", *args) for _ in range(5)]
    assert [(p.returncode, "done" in p.stdout) for p in codes] == [(0, True)] * 5, codes[0].stderr[-2000:]


@pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")
def test_an_fmpy_host_of_an_fmi3_fmu_has_no_invalid_access_in_its_binaries_at_exit(fmus3):
    proc, bad = fmu_binary_errors([sys.executable, str(SCRIPTS / "host_exit.py"), "fmpy", fmus3["BallPlatePlant"]])
    assert proc.returncode == 0 and "done" in proc.stdout, proc.stderr[-3000:]
    assert bad == [], bad[0]


def test_a_c_host_couples_the_fmi3_fmus_in_a_bare_environment_and_converges_as_python_does(fmus3, paper_run, tmp_path):
    exe = compile_c_host("c_host3", tmp_path)
    dirs = {}
    for model in MODELS:
        with zipfile.ZipFile(fmus3[model]) as z:
            z.extractall(tmp_path / model)
        dirs[model] = tmp_path / model
    proc = subprocess.run(
        [str(exe), str(dirs["BallPlatePlant"]), str(dirs["TimeStateController"]), "12", "0.001", "50"],
        capture_output=True,
        text=True,
        timeout=600,
        env={"PATH": "/usr/bin:/bin", "HOME": "/tmp"},
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    settled = float(next(line for line in proc.stdout.splitlines() if line.startswith("settled ")).split()[1])
    assert settled == paper_run.trajectory.time_to(1e-6)
    assert "converged 1" in proc.stdout and "reopened steps 50" in proc.stdout
    started = "[plant 0] ballplate: started the Python runtime this FMU carries" in proc.stdout
    assert started == (fmu_kind(fmus3["BallPlatePlant"]) == "self-contained")  # the native kind has no Python


def test_the_ssp_of_the_fmi3_pair_passes_the_ssp_schema_and_fmpy(fmus3, tmp_path):
    """SSP 1.0 has no arrays: the four links from the plant's ball_q_sensed array are left out and named."""
    from fmpy.ssp.ssd import read_ssd

    from ballplate.analysis import builtin, interop
    from ballplate.cosim.scenario import resolve
    from ballplate.cosim.ssp import export_ssp

    sc = resolve(builtin.for_fmi3(builtin.for_jacobi(builtin.load_scenario())), fmus3)
    ssp = export_ssp(sc, {c.name: Path(c.fmu) for c in sc.components}, tmp_path / "BallPlate.ssp")
    found = dict(interop.validate([Path(fmus3[m]) for m in MODELS], [ssp]))
    assert all(problems == [] for problems in found.values()), found
    system = read_ssd(str(ssp)).system
    assert len(system.connections) == len(sc.connections) - 4 == 10
    assert "Not connected, as SSP 1.0 has no arrays: plant.ball_q_sensed[1] -> controller.ball_qw" in system.description
    assert interop.left_out(ssp).endswith("plant.ball_q_sensed[4] -> controller.ball_qz.")


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_on_the_fmi3_crosscheck_inputs_reproduces_the_reference(fmus3, model, tmp_path):
    from fmpy import simulate_fmu
    from fmpy.util import read_csv

    from ballplate.analysis import crosscheck

    folder = crosscheck.export_crosscheck(tmp_path, {k: Path(v) for k, v in fmus3.items()}, stop_time=5.0, fmi=3)[model]
    assert folder == crosscheck.crosscheck_folder(tmp_path, model, 3) and "fmus/3.0/cs/x86_64-linux" in str(folder)
    ref, inputs = read_csv(str(folder / f"{model}_ref.csv")), read_csv(str(folder / f"{model}_in.csv"))
    opts = crosscheck.read_opt(folder / f"{model}_ref.opt")
    r = simulate_fmu(
        str(folder / f"{model}.fmu"),
        stop_time=opts["StopTime"],
        output_interval=opts["StepSize"],
        input=inputs,
        output=list(ref.dtype.names[1:]),
    )
    rows = np.searchsorted(r["time"], ref["time"])  # the reference has a row every OutputIntervalLength
    assert np.array_equal(r["time"][rows], ref["time"])
    for n in ref.dtype.names[1:]:
        assert np.abs(r[n][rows] - ref[n]).max() < 1e-9, n
