"""Each FMU runs the code it was built with, whatever the host imported before: the FMUs' Python
code lives in a package private to each build (fmu/build.py), never the host's `ballplate`, another
FMU's or another version's. Each test runs fresh host processes."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ballplate.fmu.build import PACKAGE_DIR
from helpers.fmu import run_script

ROOT = Path(__file__).resolve().parents[2]


def sequence(*pythonfmu_fmus, change_host=False) -> list[str]:
    """The result digests of fmpy.simulate_fmu of each FMU in turn, in one fresh process."""
    proc = run_script(
        "fmu_sequence.py", *(["--change-host-ballplate"] if change_host else []), *pythonfmu_fmus, timeout=300
    )
    assert proc.returncode == 0 and "done" in proc.stdout, proc.stdout + proc.stderr[-3000:]
    assert "sys.path clean" in proc.stdout  # no FMU's folder left for the host's imports
    return [line.split()[1] for line in proc.stdout.splitlines()[: len(pythonfmu_fmus)]]


@pytest.fixture(scope="module")
def alone(pythonfmu_fmus):
    """Each FMU's result in a process of its own."""
    return {model: sequence(path)[0] for model, path in pythonfmu_fmus.items()}


@pytest.mark.parametrize(
    "order",
    [
        ("BallPlatePlant", "TimeStateController", "BallPlatePlant"),
        ("TimeStateController", "BallPlatePlant", "TimeStateController"),
    ],
)
def test_fmus_one_after_another_in_one_process_each_give_what_they_give_alone(pythonfmu_fmus, alone, order):
    # fmpy deletes each FMU's folder after its run: the next FMU must not depend on it
    assert sequence(*(pythonfmu_fmus[m] for m in order)) == [alone[m] for m in order]


def test_a_host_whose_own_ballplate_is_changed_runs_the_fmus_with_their_code(pythonfmu_fmus, alone):
    assert sequence(pythonfmu_fmus["BallPlatePlant"], pythonfmu_fmus["TimeStateController"], change_host=True) == [
        alone["BallPlatePlant"],
        alone["TimeStateController"],
    ]


def test_two_builds_of_the_plant_that_differ_run_side_by_side_each_with_its_own_numbers(
    pythonfmu_fmus, alone, tmp_path
):
    # a variant of this checkout with another default start of the ball, built in a process of its own
    src = tmp_path / "src"
    shutil.copytree(PACKAGE_DIR, src / "ballplate", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(  # over the checkout's stub package (src/ballplate/fmu/adapters/), as a wheel lays them
        ROOT / "fmu_src",
        src / "ballplate" / "fmu" / "adapters",
        ignore=shutil.ignore_patterns("__pycache__"),
        dirs_exist_ok=True,
    )
    plant_py = src / "ballplate" / "model" / "plant.py"
    text = plant_py.read_text()
    default = '    xb0: float = var(0.03, "m",'
    assert default in text
    plant_py.write_text(text.replace(default, '    xb0: float = var(0.01, "m",'))
    build = (
        "import ballplate, sys; from ballplate.fmu.build import build_fmus; "
        f"assert ballplate.__file__.startswith({str(src)!r}), ballplate.__file__; build_fmus({str(tmp_path / 'v')!r})"
    )
    proc = subprocess.run(
        [sys.executable, "-c", build],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=dict(os.environ, PYTHONPATH=str(src)),
    )
    assert proc.returncode == 0, proc.stderr
    variant = str(tmp_path / "v" / "BallPlatePlant.fmu")
    variant_alone = sequence(variant)[0]
    assert variant_alone != alone["BallPlatePlant"]
    assert sequence(variant, pythonfmu_fmus["BallPlatePlant"], variant) == [
        variant_alone,
        alone["BallPlatePlant"],
        variant_alone,
    ]
