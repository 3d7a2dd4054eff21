"""Python hosts exit cleanly after loading our FMUs: the loader (fmu/native/pyhost.c) empties
pythonfmu 0.7.0's interpreter handle at exit, before the wrapper's static destructors. Hosts not
written in Python: tests/fmu/test_any_host.py."""

import sys
import zipfile
from pathlib import Path

import pytest

from ballplate.analysis import interop
from ballplate.fmu import native
from helpers.fmu import SCRIPTS, run_script
from helpers.valgrind import VALGRIND, fmu_binary_errors

needs_valgrind = pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")
MODELS = ("BallPlatePlant", "TimeStateController")


@pytest.fixture(scope="module")
def ssp(pythonfmu_fmus, tmp_path_factory):
    return interop.export_scenario_ssp(
        None, Path(pythonfmu_fmus["BallPlatePlant"]).parent, tmp_path_factory.mktemp("exit") / "BallPlate.ssp"
    )


def without_loader(fmu: str, out: Path) -> Path:
    """The FMU with pythonfmu's wrapper as its linux64 binary, as pythonfmu builds it (no loader in front)."""
    model = Path(fmu).stem
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            if item.filename == f"binaries/linux64/{model}.so":
                continue
            name = f"binaries/linux64/{model}.so" if item.filename.endswith(native.WRAPPER_SUFFIX) else item.filename
            dst.writestr(name, src.read(item))
    return out


@needs_valgrind
def test_an_fmpy_host_of_both_fmus_has_no_invalid_access_in_their_binaries_at_exit(pythonfmu_fmus):
    # one host process (one interpreter under valgrind) that runs the plant, then the controller
    fmus = [pythonfmu_fmus[model] for model in MODELS]
    proc, bad = fmu_binary_errors([sys.executable, str(SCRIPTS / "host_exit.py"), "fmpy", *fmus])
    assert proc.returncode == 0 and "done" in proc.stdout, proc.stderr[-3000:]
    assert bad == [], bad[0]


@needs_valgrind
def test_the_detector_sees_the_defect_in_pythonfmus_wrapper_without_our_loader(pythonfmu_fmus, tmp_path):
    # the same host on the FMU as pythonfmu would build it: the invalid read in finalizePythonInterpreter
    bare = without_loader(pythonfmu_fmus["BallPlatePlant"], tmp_path / "BallPlatePlant.fmu")
    proc, bad = fmu_binary_errors([sys.executable, str(SCRIPTS / "host_exit.py"), "fmpy", str(bare)])
    assert "done" in proc.stdout, proc.stderr[-3000:]
    assert bad and "finalizePythonInterpreter" in bad[0]


@pytest.mark.parametrize("host", ["fmpy plant", "fmpy controller", "our master", "libcosim"])
def test_fresh_host_processes_all_exit_with_rc_0(pythonfmu_fmus, ssp, host):
    args = {
        "fmpy plant": ["fmpy", pythonfmu_fmus["BallPlatePlant"]],
        "fmpy controller": ["fmpy", pythonfmu_fmus["TimeStateController"]],
        "our master": ["master", pythonfmu_fmus["BallPlatePlant"], pythonfmu_fmus["TimeStateController"]],
        "libcosim": ["libcosim", str(ssp)],
    }[host]
    codes = [run_script("host_exit.py", *args) for _ in range(6)]
    assert [(p.returncode, "done" in p.stdout) for p in codes] == [(0, True)] * 6, codes[0].stderr[-2000:]
