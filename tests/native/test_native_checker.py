"""The FMU Compliance Checker (a C host of the Modelica Association's, on FMI Library) on the native
plant: as a co-simulation FMU (-k cs) it finds no warning and no error, alone with its defaults or
driven by the cross-check inputs, in an empty environment; and it records the same outputs, every
digit it writes, as from the pythonfmu plant."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from ballplate.analysis import crosscheck
from helpers.checker import CHECKER, needs_checker

pytestmark = needs_checker
CLEAN = ("0 warning(s) and error(s)", "0 Warning(s)", "0 Error(s)")  # the FMU's count, the checker's two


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
def inputs(fmus, tmp_path_factory) -> Path:
    """The plant's cross-check inputs (the paper case's joint speeds, 12 s, sampled as
    crosscheck.py samples them)."""
    folder = crosscheck.export_crosscheck(tmp_path_factory.mktemp("xc"), {k: Path(v) for k, v in fmus.items()})
    return folder["BallPlatePlant"] / "BallPlatePlant_in.csv"


@pytest.fixture(scope="module")
def alone(plants, tmp_path_factory):
    """kind -> the checker's run of that plant alone with its defaults, 10 s."""
    root = tmp_path_factory.mktemp("alone")
    return {kind: check(fmu, root / kind, "-s", "10") for kind, fmu in plants.items()}


@pytest.fixture(scope="module")
def driven(plants, inputs, tmp_path_factory):
    """kind -> the checker's run of that plant on the cross-check inputs, 12 s."""
    root = tmp_path_factory.mktemp("driven")
    runs = {}
    for kind, fmu in plants.items():
        (root / kind).mkdir()
        shutil.copyfile(inputs, root / kind / "in.csv")
        runs[kind] = check(fmu, root / kind, "-i", "in.csv", "-s", "12")
    return runs


@pytest.mark.parametrize("run", ["alone", "driven"])
def test_the_checker_finds_no_warning_and_no_error_in_the_native_plant(request, run):
    proc, log, _ = request.getfixturevalue(run)["native"]
    assert proc.returncode == 0, log
    assert all(line in log for line in CLEAN), log
    assert "Simulation finished successfully" in log, log
    assert fmu_messages(log) == [] and proc.stderr == "", log


@pytest.mark.parametrize("run", ["alone", "driven"])
def test_the_checker_records_the_native_plants_outputs_as_the_pythonfmu_plants(request, run):
    native, python = (request.getfixturevalue(run)[kind][2] for kind in ("native", "pythonfmu"))
    assert len(native.splitlines()) > 500  # a row every 20 ms of the 10 or 12 s
    assert native == python


def test_the_driven_run_moves_the_plant(driven):
    # else the outputs compared would be the start pose's: the board centre E moves
    rows = [line.split(",") for line in driven["native"][2].decode().splitlines()]
    column = rows[0].index('"xe"')
    assert len({row[column] for row in rows[1:]}) > 100
