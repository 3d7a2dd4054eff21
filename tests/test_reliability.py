"""Bad input, faults and long runs: never a crash, never lost or faked data."""
import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ballplate import scenario
from ballplate.master import Component, MasterError, simulate

from fmu_helpers import Slave

HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def fault_table(fmus):
    proc = subprocess.run([sys.executable, str(HERE / "fault_cases.py"), fmus["BallPlatePlant"], fmus["TimeStateController"]],
                          capture_output=True, text=True, timeout=600)
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    return proc, rows


def test_the_host_survives_every_fault_case_and_frees_every_instance(fault_table):
    proc, rows = fault_table
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert proc.stdout.rstrip().endswith("alive")
    assert len(rows) == 73 and all(r["freed"] for r in rows)  # every case ran to the end


def test_every_fault_is_refused_with_a_discard_or_ignored_never_accepted(fault_table):
    _, rows = fault_table
    bad = [(r["fmu"], r["case"], r["status"]) for r in rows if r["status"] not in ("discard", "ignored")]
    assert bad == []


def test_every_refusal_logs_a_message_that_names_the_variable(fault_table):
    _, rows = fault_table
    for r in rows:
        assert r["messages"], r
        first_word = r["case"].split()[0]
        if first_word in ("q1_dot", "q2_dot", "q3_dot", "xb", "yb", "xe", "ye", "theta_e", "q1", "q2", "l", "d",
                          "mu3_max", "eps_stop", "tau_max", "command_delay", "turn_margin", "board_half_width",
                          "max_joint_speed", "theta_e0"):
            assert any(first_word in m for m in r["messages"]), r


def test_outputs_stay_readable_and_finite_after_every_refusal(fault_table):
    _, rows = fault_table
    assert [r["case"] for r in rows if r["readable"] is not True] == []


# -- fuzzing the FMI call sequence -------------------------------------------------------------
VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 1e-3, -1.0, 1e300]))
CALLS = st.lists(st.one_of(
    st.tuples(st.just("set"), st.integers(0, 40), VALUES),
    st.tuples(st.just("step"), st.sampled_from([1e-3, 0.0, -1e-3, math.nan, 0.5]), st.booleans()),
    st.tuples(st.just("get"), st.integers(0, 40), st.sampled_from(["Real", "Integer", "Boolean"])),
    st.tuples(st.just("state"), st.booleans(), st.booleans()),
), max_size=25)


def _fuzz(path, calls):
    from fmpy.fmi1 import FMICallException

    s = Slave(path, logging=False)
    statuses = []
    saved = None
    try:
        for call in calls:
            try:
                if call[0] == "set":
                    s.fmu.setReal([call[1]], [call[2]])
                elif call[0] == "step":
                    s.fmu.doStep(currentCommunicationPoint=s.t if call[2] else s.t + 1.0, communicationStepSize=call[1])
                    s.t += call[1]
                elif call[0] == "get":
                    {"Real": s.fmu.getReal, "Integer": s.fmu.getInteger, "Boolean": s.fmu.getBoolean}[call[2]]([call[1]])
                elif call[1]:
                    saved = s.fmu.getFMUstate() if saved is None else saved
                    if call[2]:
                        s.fmu.setFMUstate(saved)
                statuses.append(0)
            except FMICallException as e:
                statuses.append(e.status)
    finally:
        if saved is not None:
            s.fmu.freeFMUstate(saved)
        s.close()
    return statuses


@pytest.mark.parametrize("model", ["BallPlatePlant", "TimeStateController"])
def test_random_call_sequences_never_crash_and_return_only_ok_or_discard(fmus, model):
    @settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
    @given(CALLS)
    def run(calls):
        assert set(_fuzz(fmus[model], calls)) <= {0, 2}  # OK or Discard, never Error/Fatal

    run()
    # and a fresh instance afterwards still simulates exactly
    s = Slave(fmus[model])
    try:
        if model == "BallPlatePlant":
            s.set(q1_dot=0.5, q2_dot=-0.2, q3_dot=1.0)
        else:
            from test_controller_fmu import nominal_inputs
            s.set(**nominal_inputs())
        for _ in range(20):
            s.step()
        out = s.get("xb" if model == "BallPlatePlant" else "q1_dot")
    finally:
        s.close()
    expected = _library_value(model)
    assert out == expected


def _library_value(model):
    from ballplate import plant, timestate
    from test_controller_fmu import nominal_inputs

    if model == "BallPlatePlant":
        p = plant.PlantParams()
        s = plant.initial_state(p, 0.10, 0.28, 0.0, 0.03, -0.02)
        for _ in range(20):
            s = plant.step(p, s, 0.5, -0.2, 1.0, 1e-3)
        return plant.outputs(p, s).xb
    c = timestate.TimeStateController()
    inputs = nominal_inputs()
    for _ in range(20):
        cmd = c.step(*(inputs[k] for k in ("xb", "yb", "xe", "ye", "theta_e", "q1", "q2")), 1e-3)
    return cmd.q1_dot


# -- master faults ---------------------------------------------------------------------------
def paper(fmus):
    sc = scenario.load()
    for c in sc.components:
        c.fmu = fmus[{"plant": "BallPlatePlant", "controller": "TimeStateController"}[c.name]]
    return sc


def test_an_fmu_whose_model_description_names_another_model_is_one_clear_error(fmus, tmp_path):
    bad = tmp_path / "Other.fmu"
    with zipfile.ZipFile(fmus["BallPlatePlant"]) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'modelIdentifier="BallPlatePlant"', b'modelIdentifier="SomeOtherModel"')
            dst.writestr(item, data)
    with pytest.raises(MasterError) as err:
        simulate([Component("plant", bad)], [], stop_time=0.1, step=1e-3)
    assert "plant" in str(err.value) and "Other.fmu" in str(err.value) and "\n" not in str(err.value).split("FMU log")[0].strip()


@pytest.mark.parametrize("fault", ["missing", "not a zip", "no model description", "bad connection", "typo"])
def test_cli_faults_give_one_error_line_exit_1_and_no_complete_csv(fmus, tmp_path, fault):
    build_dir = Path(fmus["BallPlatePlant"]).parent
    toml = tmp_path / "s.toml"
    text = (Path(scenario.__file__).parent / "scenarios" / "paper.toml").read_text()
    text = text.replace('csv = "results/paper.csv"', f'csv = "{tmp_path / "out.csv"}"')
    if fault == "missing":
        text = text.replace('fmu = "BallPlatePlant"', f'fmu = "{tmp_path / "nope.fmu"}"')
    elif fault == "not a zip":
        (tmp_path / "junk.fmu").write_bytes(b"junk")
        text = text.replace('fmu = "BallPlatePlant"', f'fmu = "{tmp_path / "junk.fmu"}"')
    elif fault == "no model description":
        with zipfile.ZipFile(tmp_path / "empty.fmu", "w") as z:
            z.writestr("resources/x", "x")
        text = text.replace('fmu = "BallPlatePlant"', f'fmu = "{tmp_path / "empty.fmu"}"')
    elif fault == "bad connection":
        text = text.replace('"plant.xb -> controller.xb"', '"plant.xbb -> controller.xb"')
    else:
        text = text.replace("stop_time =", "stop_tme =")
    toml.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "ballplate", "simulate", str(toml), "--no-plot", "--build-dir",
                           str(build_dir)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    first = proc.stderr.strip().splitlines()[0]
    assert first.startswith("ballplate simulate: error:") and "Traceback" not in proc.stderr
    expected = {"missing": "nope.fmu", "not a zip": "junk.fmu", "no model description": "empty.fmu",
                "bad connection": "xbb", "typo": "stop_tme"}[fault]
    assert expected in first
    assert not (tmp_path / "out.csv").exists()


# -- determinism -------------------------------------------------------------------------------
def test_two_runs_of_the_same_scenario_write_byte_identical_csv(fmus, tmp_path):
    sc = paper(fmus)
    for name in ("a.csv", "b.csv"):
        simulate(sc.components, sc.connections, stop_time=3.0, step=1e-3, order=sc.order, csv=tmp_path / name)
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_run_stopped_at_step_k_and_resumed_from_its_fmu_states_writes_the_same_csv(fmus, tmp_path, algorithm):
    sc = paper(fmus)
    if algorithm == "jacobi":
        sc.components[1].start["command_delay"] = 1
    kw = dict(step=1e-3, order=sc.order, algorithm=algorithm)
    simulate(sc.components, sc.connections, stop_time=7.0, csv=tmp_path / "full.csv", **kw)
    simulate(sc.components, sc.connections, stop_time=3.141, csv=tmp_path / "p1.csv", checkpoint=tmp_path / "k.json", **kw)
    simulate(sc.components, sc.connections, stop_time=7.0, csv=tmp_path / "p2.csv", resume=tmp_path / "k.json", **kw)
    p2 = (tmp_path / "p2.csv").read_bytes()
    assert (tmp_path / "p1.csv").read_bytes() + p2[p2.index(b"\n") + 1:] == (tmp_path / "full.csv").read_bytes()


def test_resuming_with_another_step_is_refused(fmus, tmp_path):
    sc = paper(fmus)
    simulate(sc.components, sc.connections, stop_time=0.1, step=1e-3, order=sc.order, checkpoint=tmp_path / "k.json")
    with pytest.raises(MasterError, match="another run: step"):
        simulate(sc.components, sc.connections, stop_time=1.0, step=2e-3, order=sc.order, resume=tmp_path / "k.json")


# -- long runs ---------------------------------------------------------------------------------
def _rss_mb():
    return int(Path("/proc/self/statm").read_text().split()[1]) * 4096 / 2**20


def test_a_long_run_holds_constant_memory_and_stays_stopped_at_the_goal_without_drift(fmus):
    sc = paper(fmus)
    marks, last = [], {}

    def on_rows(columns, rows):
        marks.append((rows[-1, 0], _rss_mb()))
        last["rows"] = rows[-1].copy()
        last.setdefault("at_20s", None)
        i = columns.index("time")
        k = np.nonzero(rows[:, i] == 20.0)[0]
        if len(k):
            last["at_20s"] = rows[k[0]].copy()
        last["columns"] = columns

    simulate(sc.components, sc.connections, stop_time=200.0, step=1e-3, order=sc.order, keep=False, on_rows=on_rows)
    rss_early = max(m for t, m in marks if 20 <= t <= 40)
    rss_late = max(m for t, m in marks if t >= 180)
    assert rss_late - rss_early < 5.0  # MB: no growth with run length
    cols = last["columns"]
    plant = [i for i, c in enumerate(cols) if c.startswith("plant.")]
    assert np.array_equal(last["rows"][plant], last["at_20s"][plant])  # not one bit of drift from 20 s to 200 s
    assert last["rows"][cols.index("controller.converged")] == 1
