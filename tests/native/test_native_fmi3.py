"""The native plant as an FMI 3.0 FMU (ballplate build --native --fmi 3) is its pythonfmu3 twin: the same
model description but for generationTool and instantiationToken, plus its Model Exchange interface
(fmu/mexchange.py), the same CSV bytes through our master,
and the same answer and the same logged messages to every call of a script of FMI 3.0 calls (arrays,
the time variable, the first step saying where time starts, wrong types, Int64, String, unsupported
functions, FMU states)."""

import re
import zipfile

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback

from ballplate.cosim.master import simulate
from ballplate.fmu import cbuild, mexchange
from helpers.systems import paper_system


@pytest.fixture(scope="module")
def plants3(fmus3, native_fmus3) -> dict[str, str]:
    return {"pythonfmu": fmus3["BallPlatePlant"], "native": native_fmus3["BallPlatePlant"]}


def _xml(fmu: str) -> str:
    with zipfile.ZipFile(fmu) as z:
        return z.read("modelDescription.xml").decode()


def test_the_description_is_the_pythonfmu3_ones_but_for_generation_tool_and_token_plus_model_exchange(plants3):
    python, native = _xml(plants3["pythonfmu"]), _xml(plants3["native"])
    token = re.search(r'instantiationToken="([^"]*)"', native).group(1)
    python_token = re.search(r'instantiationToken="([^"]*)"', python).group(1)
    assert token != python_token
    assert 'generationTool="ballplate native (C model, FMI 3.0 core in C)"' in native
    expected = re.sub(r'generationTool="[^"]*"', f'generationTool="{cbuild.GENERATION_TOOL.format(fmi=3)}"', python)
    assert native == mexchange.with_model_exchange(expected.replace(python_token, token, 1).encode(), 3).decode()


def test_the_fmu_holds_one_binary_per_platform_in_fmi3s_folders(plants3):
    with zipfile.ZipFile(plants3["native"]) as z:
        names = sorted(z.namelist())
        dependencies = z.read("documentation/externalDependencies.txt").decode()
    assert names == [
        "binaries/aarch64-linux/BallPlatePlant.so",
        "binaries/x86_64-linux/BallPlatePlant.so",
        "binaries/x86_64-windows/BallPlatePlant.dll",
        "documentation/externalDependencies.txt",
        "modelDescription.xml",
    ]
    assert "binaries/x86_64-linux: x86_64 Linux, glibc 2.17" in dependencies
    assert "binaries/x86_64-windows: 64-bit Windows" in dependencies


def test_the_paper_case_with_the_native_plant_writes_the_pythonfmu3_pairs_csv_bytes(fmus3, plants3, tmp_path):
    csv = {}
    for kind, plant in plants3.items():
        sc = paper_system({**fmus3, "BallPlatePlant": plant})
        csv[kind] = tmp_path / f"{kind}.csv"
        simulate(sc.components, sc.connections, stop_time=4.0, step=1e-3, order=sc.order, csv=csv[kind])
    python, native = csv["pythonfmu"].read_bytes(), csv["native"].read_bytes()
    assert python.count(b"\n") == 4002
    assert native == python


# -- the same answers to a script of calls ------------------------------------------------------
class Calls:
    """A fresh instance ("inst", logging on) of an FMI 3.0 FMU; `call` gives what a call answered and
    what the FMU logged meanwhile."""

    def __init__(self, fmu: str):
        md = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log: list[tuple[int, str, str]] = []
        self.fmu = FMU3Slave(
            guid=md.guid,
            unzipDirectory=extract(fmu),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="inst",
        )
        self._logger = fmi3LogMessageCallback(
            lambda env, status, category, message: self.log.append(
                (status, (category or b"").decode(), message.decode())
            )
        )
        self.fmu.instantiate(loggingOn=True, logMessage=self._logger)

    def call(self, method: str, *args) -> tuple:
        before = len(self.log)
        try:
            answer = getattr(self.fmu, method)(*args)
            if isinstance(answer, list):
                answer = repr(list(answer))
            elif answer is not None:  # an FMU state, or doStep's outputs (which pythonfmu3 leaves unwritten)
                answer = "returned"
        except FMICallException as exc:
            answer = f"status {exc.status}"
        return method, answer, self.log[before:]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _script(c: Calls) -> list[tuple]:
    vr = c.vr
    out = [
        c.call("getFloat64", [vr["time"]]),
        c.call("getFloat64", [vr["ball_q"], vr["xb"]], 5),
        c.call("setFloat64", [vr["ball_q"]], [1.0, 0.0, 0.0, 0.0]),
        c.call("setFloat64", [vr["time"]], [1.0]),
        c.call("setInt32", [vr["ball_q"], vr["sensor_delay"]], [1, 2, 3, 4, 2]),
        c.call("getInt32", [vr["ball_q"], 999], 5),
        c.call("getInt64", [vr["sensor_delay"]], 1),
        c.call("setInt64", [vr["sensor_delay"]], [3]),
        c.call("getUInt64", [vr["sensor_seed"]], 1),
        c.call("setUInt64", [vr["sensor_seed"]], [2**64 - 1]),
        c.call("getUInt64", [vr["sensor_seed"]], 1),
        c.call("setUInt64", [vr["sensor_seed"]], [7]),
        c.call("getString", [vr["xb"]], 1),
        c.call("setString", [vr["xb"]], ["x"]),
        c.call("getFloat32", [vr["xb"]], 1),
        c.call("doStep", 0.0, 1e-3),
        c.call("enterInitializationMode", None, 0.0, None),
        c.call("setFloat64", [vr["q1_dot"], vr["q2_dot"]], [0.1, -0.2]),
        c.call("exitInitializationMode"),
        c.call("getFloat64", [vr["time"]]),
        c.call("setFloat64", [vr["d"]], [0.06]),
        c.call("enterStepMode"),
        c.call("doStep", 0.5, 0.0),
        c.call("doStep", 0.5, 1e-3),
        c.call("getFloat64", [vr["time"], vr["xb"], vr["ball_q"]], 6),
        c.call("doStep", 0.5, 1e-3),
        c.call("getFMUState"),
    ]
    state = c.fmu.getFMUState()
    out += [
        c.call("doStep", 0.501, 1e-3),
        c.call("getFloat64", [vr["time"], vr["xb"]], 2),
        c.call("setFMUState", state),
        c.call("getFloat64", [vr["time"], vr["xb"]], 2),
        c.call("setFloat64", [vr["q3_dot"]], [float("nan")]),
        c.call("doStep", 0.501, 1e-3),
        c.call("setFloat64", [vr["q3_dot"]], [0.0]),
        c.call("doStep", 0.501, 1e-3),
        c.call("getBoolean", [vr["on_board"]], 1),
        c.call("terminate"),
        c.call("doStep", 0.502, 1e-3),
        c.call("reset"),
        c.call("getFloat64", [vr["time"], vr["xb"]], 2),
    ]
    c.fmu.freeFMUState(state)
    return out


def test_a_script_of_fmi3_calls_gets_the_same_answers_and_messages_from_both_kinds(plants3):
    records = {}
    for kind, fmu in plants3.items():
        calls = Calls(fmu)
        try:
            records[kind] = _script(calls)
        finally:
            calls.close()
    python, native = records["pythonfmu"], records["native"]
    assert sum(len(logged) for _, _, logged in python) >= 15  # the script provokes refusals
    for p, n in zip(python, native):
        assert n == p
    assert len(native) == len(python)


def test_a_serialized_state_of_the_native_fmi3_plant_continues_with_the_same_bits(plants3):
    calls = Calls(plants3["native"])
    f, vr = calls.fmu, calls.vr
    try:
        f.enterInitializationMode()
        f.exitInitializationMode()
        f.setFloat64([vr["q1_dot"], vr["q3_dot"]], [0.3, 1.0])
        for k in range(200):
            f.doStep(k * 1e-3, 1e-3)
        data = f.serializeFMUState(f.getFMUState())

        def run():
            out = []
            for k in range(100):
                f.doStep((200 + k) * 1e-3, 1e-3)
                out.append(f.getFloat64([vr["xb"], vr["ball_q"]], 5))
            return out

        first = run()
        f.setFMUState(f.deserializeFMUState(data))
        assert run() == first
    finally:
        calls.close()
