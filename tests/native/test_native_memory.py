"""The native plant's memory under valgrind: 1,000 cycles of its whole life in a plain C host
(cycles_host.c: instantiate, initialise with the imperfections on, step, get, serialize, deserialize
and set an FMU state, step, terminate, reset, initialise and step again, free; and an instantiation
with a wrong GUID) make no memory error and leak nothing."""

from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from ballplate.fmu import toolchain
from ballplate.fmu.native import FMI_HEADERS
from helpers.valgrind import VALGRIND

pytestmark = pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")
HOST = Path(__file__).with_name("cycles_host.c")
CYCLES = 1000
# the imperfections on (their state is the sensor's pipe and generator, the motors' lag), the joint
# speeds held: name -> value
STARTS = dict(
    sensor_noise=1e-4, sensor_seed=11, sensor_delay=3, orientation_noise=0.5, motor_lag=0.02, rolling_ratio=0.45,
    q1_dot=0.2, q2_dot=0.2, q3_dot=3.0,
)  # fmt: skip


@pytest.fixture(scope="module")
def cycles_host(c_toolchain, tmp_path_factory) -> Path:
    return toolchain.compile_c(
        [HOST], tmp_path_factory.mktemp("cycles") / "cycles_host", shared=False, include_dirs=[FMI_HEADERS],
        libs=["-ldl"], warnings_as_errors=True,
    )  # fmt: skip


def arguments(fmu: str, folder: Path) -> list[str]:
    """cycles_host's arguments for the FMU unzipped into folder: its binary, guid, CYCLES, STARTS."""
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    md = read_model_description(fmu)
    variables = {v.name: v for v in md.modelVariables}
    starts = [
        f"{'r' if variables[n].type == 'Real' else 'i'}{variables[n].valueReference}={v!r}" for n, v in STARTS.items()
    ]
    binary = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return [str(binary), md.guid, str(CYCLES), *starts]


@pytest.fixture(scope="module")
def under_valgrind(cycles_host, native_fmus, tmp_path_factory) -> subprocess.CompletedProcess:
    """cycles_host's CYCLES cycles of the native plant under valgrind's memcheck, every leak searched."""
    args = arguments(native_fmus["BallPlatePlant"], tmp_path_factory.mktemp("native_plant"))
    cmd = [VALGRIND, "--error-limit=no", "--leak-check=full", "--show-leak-kinds=all", str(cycles_host), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def count(pattern: str, text: str) -> int:
    """The number valgrind's summary line `pattern` (a regex with one group for it) gives, commas
    dropped; 0 for a line valgrind leaves out (it prints no leak summary when nothing leaked)."""
    found = re.search(pattern, text)
    return int(found.group(1).replace(",", "")) if found else 0


def test_every_cycle_answers_as_expected(under_valgrind):
    # the wrong GUID refused and logged once a cycle, nothing else logged; the host's memory
    # functions never called (the model description: canNotUseMemoryManagementFunctions)
    assert under_valgrind.returncode == 0, under_valgrind.stderr[-3000:]
    assert under_valgrind.stdout == f"cycles {CYCLES} messages {CYCLES} allocated 0 freed 0\n"


def test_a_thousand_cycles_make_no_memory_error(under_valgrind):
    log = under_valgrind.stderr
    assert "ERROR SUMMARY:" in log, log[-3000:]
    assert count(r"ERROR SUMMARY: ([\d,]+) errors", log) == 0, log[-3000:]


def test_a_thousand_cycles_leak_no_block(under_valgrind):
    log = under_valgrind.stderr
    total = count(r"total heap usage: ([\d,]+) allocs", log)
    assert total >= 4 * CYCLES, log[-3000:]  # the instances' blocks and their states' went through the heap
    assert count(r"definitely lost: ([\d,]+) bytes", log) == 0, log[-3000:]
    assert count(r"indirectly lost: ([\d,]+) bytes", log) == 0, log[-3000:]
    assert count(r"in use at exit: ([\d,]+) bytes", log) == 0, log[-3000:]
