"""The FMU Compliance Checker (a C host of the Modelica Association's, on FMI Library) on the native
FMUs, the plant and the controller: as co-simulation FMUs (-k cs) they find no warning and no error,
alone with their defaults or driven by the cross-check inputs, in an empty environment (the
controller alone, on inputs no plant moves, logs its one warning that the board does not follow, as
the pythonfmu controller does); and they record the same outputs, every digit the checker writes, as
the pythonfmu FMUs."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from ballplate.analysis import crosscheck
from helpers.checker import CHECKER, needs_checker

pytestmark = needs_checker
CLEAN = ("0 warning(s) and error(s)", "0 Warning(s)", "0 Error(s)")  # the FMU's count, the checker's two
CHECKERS = CLEAN[1:]  # the checker's own count
MODELS = ("BallPlatePlant", "TimeStateController")
STALLED = (
    "[FMU][logStatusWarning][FMU status:Warning] Test FMI 2.0 CS: t = 0.002 s: the board angle theta_e has not "
    "moved over the last step although the commands turned it: the plant does not follow (are the inputs "
    "connected to the plant's outputs?)"
)
ALONE_MESSAGES = {"BallPlatePlant": [], "TimeStateController": [STALLED]}  # the FMU's messages in a run alone


def check(fmu: str | Path, cwd: Path, *args: str) -> tuple[subprocess.CompletedProcess, str, bytes]:
    """The checker on fmu as a co-simulation FMU, step 1 ms, log level 4 (information, warnings and errors), in an
    empty environment (no PATH, no Python of ours), in cwd: the process, its log, its output CSV."""
    cwd.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(
        [CHECKER, "-k", "cs", "-h", "1e-3", "-l", "4", "-e", "log.txt", "-o", "out.csv", *args, str(fmu)],
        capture_output=True, text=True, cwd=cwd, env={}, timeout=300,
    )  # fmt: skip
    return proc, (cwd / "log.txt").read_text(), (cwd / "out.csv").read_bytes()


def fmu_messages(log: str) -> list[str]:
    return [line.strip() for line in log.splitlines() if "[FMU]" in line]


@pytest.fixture(scope="module")
def kinds(fmus, native_fmus) -> dict[tuple[str, str], str]:
    """(model, kind) -> its FMU, "pythonfmu" and "native"."""
    return {(m, k): (native_fmus if k == "native" else fmus)[m] for m in MODELS for k in ("pythonfmu", "native")}


@pytest.fixture(scope="module")
def inputs(fmus, tmp_path_factory) -> dict[str, Path]:
    """model -> its cross-check inputs (the paper case's joint speeds for the plant, the plant's outputs
    for the controller, 12 s, sampled as crosscheck.py samples them)."""
    folder = crosscheck.export_crosscheck(tmp_path_factory.mktemp("xc"), {k: Path(v) for k, v in fmus.items()})
    return {m: folder[m] / f"{m}_in.csv" for m in MODELS}


@pytest.fixture(scope="module")
def alone(kinds, tmp_path_factory):
    """(model, kind) -> the checker's run of that FMU alone with its defaults, 10 s."""
    root = tmp_path_factory.mktemp("alone")
    return {(m, k): check(fmu, root / m / k, "-s", "10") for (m, k), fmu in kinds.items()}


@pytest.fixture(scope="module")
def driven(kinds, inputs, tmp_path_factory):
    """(model, kind) -> the checker's run of that FMU on its cross-check inputs, 12 s."""
    root = tmp_path_factory.mktemp("driven")
    runs = {}
    for (m, k), fmu in kinds.items():
        (root / m / k).mkdir(parents=True)
        shutil.copyfile(inputs[m], root / m / k / "in.csv")
        runs[m, k] = check(fmu, root / m / k, "-i", "in.csv", "-s", "12")
    return runs


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("run", ["alone", "driven"])
def test_the_checker_finds_no_warning_and_no_error_in_the_native_fmu(request, run, model):
    proc, log, _ = request.getfixturevalue(run)[model, "native"]
    expected = ALONE_MESSAGES[model] if run == "alone" else []
    assert proc.returncode == 0, log
    assert all(line in log for line in (CLEAN if not expected else CHECKERS)), log
    assert "Simulation finished successfully" in log, log
    assert fmu_messages(log) == expected and proc.stderr == "", log


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("run", ["alone", "driven"])
def test_the_checker_records_the_native_fmus_outputs_and_messages_as_the_pythonfmu_ones(request, run, model):
    (_, native_log, native), (_, python_log, python) = (
        request.getfixturevalue(run)[model, kind] for kind in ("native", "pythonfmu")
    )
    assert len(native.splitlines()) > 500  # a row every 20 ms of the 10 or 12 s
    assert native == python
    assert fmu_messages(native_log) == fmu_messages(python_log)


@pytest.mark.parametrize("model", MODELS)
def test_the_driven_run_moves_the_fmus_outputs(driven, model):
    # else the outputs compared would be the start's: the board centre E moves, the controller commands
    rows = [line.split(",") for line in driven[model, "native"][2].decode().splitlines()]
    column = rows[0].index('"xe"' if model == "BallPlatePlant" else '"q1_dot"')
    assert len({row[column] for row in rows[1:]}) > 100
