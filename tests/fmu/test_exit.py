"""Hosts exit cleanly after loading our FMUs (pythonfmu 0.7.0's exit defect, fmu/exit_guard.py)."""
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from ballplate.analysis import interop
from helpers.fmu import SCRIPTS, run_script
from helpers.valgrind import VALGRIND, fmu_binary_errors

needs_valgrind = pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")
MODELS = ("BallPlatePlant", "TimeStateController")


@pytest.fixture(scope="module")
def ssp(fmus, tmp_path_factory):
    return interop.export_scenario_ssp(None, Path(fmus["BallPlatePlant"]).parent,
                                       tmp_path_factory.mktemp("exit") / "BallPlate.ssp")


@needs_valgrind
@pytest.mark.parametrize("model", MODELS)
def test_an_fmpy_host_has_no_invalid_access_in_the_fmu_binary_at_exit(fmus, model):
    proc, bad = fmu_binary_errors([sys.executable, str(SCRIPTS / "host_exit.py"), "fmpy", fmus[model]])
    assert proc.returncode == 0 and "done" in proc.stdout, proc.stderr[-3000:]
    assert bad == [], bad[0]


@needs_valgrind
def test_the_detector_sees_the_defect_when_the_guard_is_left_out(fmus, tmp_path):
    # the same host with the guard disabled: the invalid read in finalizePythonInterpreter is back
    code = ("import ballplate.fmu.exit_guard as g; g.install = lambda *a: False; import runpy, sys; "
            f"sys.argv = ['host_exit.py', 'fmpy', {fmus['BallPlatePlant']!r}]; "
            f"runpy.run_path({str(SCRIPTS / 'host_exit.py')!r}, run_name='__main__')")
    proc, bad = fmu_binary_errors([sys.executable, "-c", code])
    assert "done" in proc.stdout, proc.stderr[-3000:]
    assert bad and "finalizePythonInterpreter" in bad[0]


def c_host(tmp_path) -> Path | None:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    exe = tmp_path / "c_host"
    subprocess.run([cc, "-O1", "-o", str(exe), str(SCRIPTS / "c_host.c"), "-ldl"], check=True)
    return exe


@needs_valgrind
def test_a_host_not_written_in_python_that_finalizes_as_the_readme_says_exits_cleanly(fmus, tmp_path):
    exe = c_host(tmp_path)
    if exe is None:
        pytest.skip("no C compiler")
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(fmus["BallPlatePlant"]) as z:
        z.extractall(unzipped)
    guid = read_model_description(fmus["BallPlatePlant"]).guid
    proc, bad = fmu_binary_errors([str(exe), str(libpython), str(unzipped), "BallPlatePlant", guid, "finalize"])
    assert proc.returncode == 0 and "steps 10" in proc.stdout, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert bad == [], bad[0]


@pytest.mark.parametrize("host", ["fmpy plant", "fmpy controller", "our master", "libcosim"])
def test_fresh_host_processes_all_exit_with_rc_0(fmus, ssp, host):
    args = {"fmpy plant": ["fmpy", fmus["BallPlatePlant"]], "fmpy controller": ["fmpy", fmus["TimeStateController"]],
            "our master": ["master", fmus["BallPlatePlant"], fmus["TimeStateController"]],
            "libcosim": ["libcosim", str(ssp)]}[host]
    codes = [run_script("host_exit.py", *args) for _ in range(6)]
    assert [(p.returncode, "done" in p.stdout) for p in codes] == [(0, True)] * 6, codes[0].stderr[-2000:]
