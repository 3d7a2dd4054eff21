"""The native FMUs' memory under valgrind: 1,000 cycles of each one's whole life in a plain C host
(cycles_host.c: instantiate, initialise with the imperfections on, step, get, serialize, deserialize
and set an FMU state, step, terminate, reset, initialise and step again, free; and an instantiation
with a wrong GUID) make no memory error and leak nothing: the plant, the controller (on its start
inputs, predictive, with its motor lag and orientation watch on), and fewer cycles of the controller
scheduling over two designs (each cycle plans twice: 20 ms a cycle, 50 times that under valgrind);
and 50 lives of the plant's Model Exchange instance (me_host.c: Euler steps, events, an FMU state)."""

from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path
from typing import NamedTuple

import pytest
from fmpy import read_model_description

from ballplate.fmu import toolchain
from ballplate.fmu.native import FMI_HEADERS
from helpers.valgrind import VALGRIND

pytestmark = pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")
HOST = Path(__file__).with_name("cycles_host.c")


class Cycles(NamedTuple):
    """What cycles_host runs: the model, how many cycles, its start values (name -> value) and the
    messages each cycle logs (the wrong GUID's refusal; the controller on its start inputs also warns
    once that the board does not follow)."""

    model: str
    cycles: int
    starts: dict
    messages: int


CONFIGS = {
    # the imperfections on (their state is the sensor's pipe and generator, the motors' lag), the joint
    # speeds held
    "plant": Cycles(
        "BallPlatePlant",
        1000,
        dict(
            sensor_noise=1e-4, sensor_seed=11, sensor_delay=3, orientation_noise=0.5, motor_lag=0.02,
            rolling_ratio=0.45, q1_dot=0.2, q2_dot=0.2, q3_dot=3.0,
        ),
        1,
    ),
    "controller": Cycles("TimeStateController", 1000, dict(turn_rule=1, motor_lag=0.02, orientation_mode=2), 2),
    "controller, scheduled": Cycles("TimeStateController", 20, dict(family_size=2), 2),
}  # fmt: skip


@pytest.fixture(scope="module")
def cycles_host(c_toolchain, tmp_path_factory) -> Path:
    return toolchain.compile_c(
        [HOST], tmp_path_factory.mktemp("cycles") / "cycles_host", shared=False, include_dirs=[FMI_HEADERS],
        libs=["-ldl"], warnings_as_errors=True,
    )  # fmt: skip


def arguments(fmu: str, folder: Path, config: Cycles) -> list[str]:
    """cycles_host's arguments for the FMU unzipped into folder: its binary, guid, the cycles and the
    start values of `config`."""
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    md = read_model_description(fmu)
    variables = {v.name: v for v in md.modelVariables}
    starts = [
        f"{'r' if variables[n].type == 'Real' else 'i'}{variables[n].valueReference}={v!r}"
        for n, v in config.starts.items()
    ]
    binary = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return [str(binary), md.guid, str(config.cycles), *starts]


@pytest.fixture(scope="module", params=list(CONFIGS))
def config(request) -> Cycles:
    return CONFIGS[request.param]


@pytest.fixture(scope="module")
def under_valgrind(cycles_host, native_fmus, config, tmp_path_factory) -> subprocess.CompletedProcess:
    """cycles_host's cycles of the config's native FMU under valgrind's memcheck, every leak searched."""
    args = arguments(native_fmus[config.model], tmp_path_factory.mktemp("native"), config)
    cmd = [VALGRIND, "--error-limit=no", "--leak-check=full", "--show-leak-kinds=all", str(cycles_host), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900)


def count(pattern: str, text: str) -> int:
    """The number valgrind's summary line `pattern` (a regex with one group for it) gives, commas
    dropped; 0 for a line valgrind leaves out (it prints no leak summary when nothing leaked)."""
    found = re.search(pattern, text)
    return int(found.group(1).replace(",", "")) if found else 0


def test_every_cycle_answers_as_expected(under_valgrind, config):
    # the wrong GUID refused and logged once a cycle, nothing else logged but the controller's warning;
    # the host's memory functions never called (the model description: canNotUseMemoryManagementFunctions)
    assert under_valgrind.returncode == 0, under_valgrind.stderr[-3000:]
    n = config.cycles
    assert under_valgrind.stdout == f"cycles {n} messages {n * config.messages} allocated 0 freed 0\n"


def test_the_cycles_make_no_memory_error(under_valgrind):
    log = under_valgrind.stderr
    assert "ERROR SUMMARY:" in log, log[-3000:]
    assert count(r"ERROR SUMMARY: ([\d,]+) errors", log) == 0, log[-3000:]


def test_the_cycles_leak_no_block(under_valgrind, config):
    log = under_valgrind.stderr
    total = count(r"total heap usage: ([\d,]+) allocs", log)
    assert total >= 4 * config.cycles, log[-3000:]  # the instances' blocks and their states' went through the heap
    assert count(r"definitely lost: ([\d,]+) bytes", log) == 0, log[-3000:]
    assert count(r"indirectly lost: ([\d,]+) bytes", log) == 0, log[-3000:]
    assert count(r"in use at exit: ([\d,]+) bytes", log) == 0, log[-3000:]


# -- the plant's Model Exchange interface (tests/native/me_host.c) ------------------------------------
ME_LIVES = 50  # each: 200 Euler steps, 20 events, an FMU state through bytes, one refused call


@pytest.fixture(scope="module")
def me_under_valgrind(c_toolchain, native_fmus, tmp_path_factory) -> subprocess.CompletedProcess:
    """me_host's lives of the native plant's Model Exchange instance under valgrind's memcheck."""
    folder = tmp_path_factory.mktemp("me_host")
    host = toolchain.compile_c(
        [HOST.with_name("me_host.c")], folder / "me_host", shared=False, include_dirs=[FMI_HEADERS], libs=["-ldl"],
        warnings_as_errors=True,
    )  # fmt: skip
    binary, guid = arguments(native_fmus["BallPlatePlant"], folder, Cycles("BallPlatePlant", 0, {}, 0))[:2]
    cmd = [VALGRIND, "--error-limit=no", "--leak-check=full", "--show-leak-kinds=all", str(host), binary, guid]
    return subprocess.run([*cmd, str(ME_LIVES)], capture_output=True, text=True, timeout=900)


def test_model_exchange_lives_answer_as_expected_with_no_memory_error_and_no_leak(me_under_valgrind):
    # each life's one message: the refused call (a wrong number of states)
    log = me_under_valgrind.stderr
    assert me_under_valgrind.returncode == 0, log[-3000:]
    assert me_under_valgrind.stdout == f"lives {ME_LIVES} messages {ME_LIVES}\n"
    assert "ERROR SUMMARY:" in log and count(r"ERROR SUMMARY: ([\d,]+) errors", log) == 0, log[-3000:]
    assert count(r"definitely lost: ([\d,]+) bytes", log) == 0, log[-3000:]
    assert count(r"in use at exit: ([\d,]+) bytes", log) == 0, log[-3000:]
