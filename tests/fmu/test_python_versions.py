"""FMUs built under one Python run in hosts of the others bit for bit, whatever numpy each host has:
the FMUs' code is plain Python (no numpy), and uses no float operation whose rounding changed between
Python versions (builtin sum() of floats did in 3.12).

The other Pythons are the interpreters named in $BALLPLATE_OTHER_PYTHONS (separated by ':'), each
with this project's dependencies installed; .ci/run sets it to the venvs of the oldest and newest
supported Pythons it finds. Without it these tests skip and say so.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from ballplate.analysis.results import summarise
from helpers.fmu import SCRIPTS

ROOT = Path(__file__).resolve().parents[2]
OTHERS = [p for p in os.environ.get("BALLPLATE_OTHER_PYTHONS", "").split(":") if p]
pytestmark = pytest.mark.skipif(not OTHERS, reason="no other Python named in BALLPLATE_OTHER_PYTHONS (.ci/run sets it)")


def versions(python: str) -> tuple[str, str]:
    """(Python's version, numpy's) of an interpreter."""
    code = "import sys, numpy; print('%d.%d.%d' % sys.version_info[:3], numpy.__version__)"
    return tuple(subprocess.run([python, "-c", code], capture_output=True, text=True, check=True).stdout.split())


def paper_case(python: str, pythonfmu_fmus: dict, out: Path) -> Path:
    proc = subprocess.run(
        [
            python,
            str(SCRIPTS / "paper_case.py"),
            pythonfmu_fmus["BallPlatePlant"],
            pythonfmu_fmus["TimeStateController"],
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0 and "done" in proc.stdout, proc.stderr[-3000:]
    return out


def assert_same_run(theirs: Path, ours: Path) -> None:
    assert theirs.read_bytes() == ours.read_bytes()
    a = read_csv(str(ours))
    names = list(a.dtype.names)
    settled = summarise(names, np.column_stack([a[n].astype(float) for n in names]), (0.0, 0.35)).t_1e6
    assert not np.isnan(settled)


@pytest.fixture(scope="module")
def here(pythonfmu_fmus, tmp_path_factory):
    """The paper case on this Python's FMUs, in a host of this Python."""
    return paper_case(sys.executable, pythonfmu_fmus, tmp_path_factory.mktemp("here") / "paper.csv")


@pytest.mark.parametrize("other", OTHERS)
def test_fmus_built_here_run_in_a_host_of_another_python_bit_for_bit(pythonfmu_fmus, here, other, tmp_path):
    (python, _), (our_python, _) = versions(other), versions(sys.executable)
    assert python != our_python
    assert_same_run(paper_case(other, pythonfmu_fmus, tmp_path / "paper.csv"), here)


@pytest.mark.parametrize("other", OTHERS)
def test_fmus_built_by_another_python_run_in_a_host_of_this_one_bit_for_bit(here, other, tmp_path):
    build = (
        f"import sys; sys.path.insert(0, {str(ROOT / 'src')!r}); from ballplate.fmu.build import build_fmus; "
        f"build_fmus({str(tmp_path / 'pythonfmu_fmus')!r})"
    )
    subprocess.run([other, "-c", build], check=True, capture_output=True, timeout=600)
    theirs = {m: str(tmp_path / "pythonfmu_fmus" / f"{m}.fmu") for m in ("BallPlatePlant", "TimeStateController")}
    assert_same_run(paper_case(sys.executable, theirs, tmp_path / "paper.csv"), here)
