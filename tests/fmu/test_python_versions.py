"""FMUs built under one Python run in hosts of the others: bit for bit when both hosts have the same
numpy; with another numpy (numpy 2.5 supports Python 3.12 and newer only) the linear algebra rounds
differently, and the paper case then settles at the same sample with every value within 1e-9.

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


def paper_case(python: str, fmus: dict, out: Path) -> Path:
    proc = subprocess.run([python, str(SCRIPTS / "paper_case.py"), fmus["BallPlatePlant"], fmus["TimeStateController"],
                           str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and "done" in proc.stdout, proc.stderr[-3000:]
    return out


def assert_same_run(theirs: Path, ours: Path, same_numpy: bool) -> None:
    if same_numpy:
        assert theirs.read_bytes() == ours.read_bytes()
        return
    a, b = read_csv(str(theirs)), read_csv(str(ours))
    names = a.dtype.names
    assert names == b.dtype.names and len(a) == len(b)
    assert max(np.abs(a[n].astype(float) - b[n].astype(float)).max() for n in names) <= 1e-9
    rows = [np.column_stack([r[n].astype(float) for n in names]) for r in (a, b)]
    settled = [summarise(list(names), r, (0.0, 0.35)).t_1e6 for r in rows]
    assert settled[0] == settled[1] and not np.isnan(settled[0])


@pytest.fixture(scope="module")
def here(fmus, tmp_path_factory):
    """The paper case on this Python's FMUs, in a host of this Python."""
    return paper_case(sys.executable, fmus, tmp_path_factory.mktemp("here") / "paper.csv")


@pytest.mark.parametrize("other", OTHERS)
def test_fmus_built_here_run_in_a_host_of_another_python_bit_for_bit(fmus, here, other, tmp_path):
    (python, numpy), (our_python, our_numpy) = versions(other), versions(sys.executable)
    assert python != our_python
    assert_same_run(paper_case(other, fmus, tmp_path / "paper.csv"), here, numpy == our_numpy)


@pytest.mark.parametrize("other", OTHERS)
def test_fmus_built_by_another_python_run_in_a_host_of_this_one_bit_for_bit(here, other, tmp_path):
    build = f"import sys; sys.path.insert(0, {str(ROOT / 'src')!r}); from ballplate.fmu.build import build_fmus; " \
            f"build_fmus({str(tmp_path / 'fmus')!r})"
    subprocess.run([other, "-c", build], check=True, capture_output=True, timeout=600)
    theirs = {m: str(tmp_path / "fmus" / f"{m}.fmu") for m in ("BallPlatePlant", "TimeStateController")}
    assert_same_run(paper_case(sys.executable, theirs, tmp_path / "paper.csv"), here, True)  # one host, one numpy
