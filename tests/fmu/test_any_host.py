"""Hosts not written in Python load and run both FMUs unchanged: the FMU Compliance Checker and a C
co-simulation host, with no libpython preloaded and a bare environment (PATH=/usr/bin:/bin), the
way OMSimulator, Dymola or an FMI Library tool would. The FMUs' linux64 binary is our loader
(fmu/native): it starts the FMU's own Python runtime (or a host's Python), or fails instantiation
with one logged message.

The checker comes from $FMUCHECK, PATH (fmuCheck.linux64) or ../shared/tools/fmucheck/ beside the
checkout (helpers/checker.py). Without it those tests skip and say why.
"""

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from ballplate.analysis import crosscheck
from ballplate.fmu import native
from helpers.checker import CHECKER, needs_checker
from helpers.fmu import compile_c_host
from helpers.valgrind import VALGRIND, fmu_binary_errors

MODELS = ("BallPlatePlant", "TimeStateController")
needs_valgrind = pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")


def bare_env(**extra: str) -> dict[str, str]:
    """The environment of a tool started from a desktop: no venv, no pyenv, nothing of ours on PATH."""
    return {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp"), **extra}


def checker(*args, cwd: Path, env: dict | None = None) -> tuple[subprocess.CompletedProcess, str]:
    """Run the checker with its log in cwd/log.txt; the process and the log."""
    proc = subprocess.run(
        [CHECKER, "-e", "log.txt", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env or bare_env(),
        timeout=300,
    )
    return proc, (cwd / "log.txt").read_text()


def fmu_messages(log: str) -> list[str]:
    return [line.strip() for line in log.splitlines() if "[FMU]" in line]


@pytest.fixture(scope="module")
def extracted(pythonfmu_fmus, tmp_path_factory):
    root = tmp_path_factory.mktemp("extracted")
    for model in MODELS:
        with zipfile.ZipFile(pythonfmu_fmus[model]) as z:
            z.extractall(root / model)
    return {m: root / m for m in MODELS}


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    return compile_c_host("c_host", tmp_path_factory.mktemp("c_host"))


def run_c_host(exe, extracted, stop_time, more, env=None, wrap=()):
    return subprocess.run(
        [
            *wrap,
            str(exe),
            str(extracted["BallPlatePlant"]),
            str(extracted["TimeStateController"]),
            str(stop_time),
            "0.001",
            str(more),
        ],
        capture_output=True,
        text=True,
        env=env or bare_env(),
        timeout=1200,
    )


# -- the FMU Compliance Checker ----------------------------------------------------------


@needs_checker
@pytest.mark.parametrize("model", MODELS)
def test_the_checker_runs_each_fmu_alone_with_its_defaults_in_a_bare_environment(pythonfmu_fmus, model, tmp_path):
    proc, log = checker("-h", "1e-3", "-s", "10", "-l", "3", "-o", "out.csv", pythonfmu_fmus[model], cwd=tmp_path)
    assert proc.returncode == 0, log
    assert proc.stderr == ""  # nothing of the FMU's (a Python warning, say) on the host's stderr
    assert len(read_csv(str(tmp_path / "out.csv"))) > 400
    messages = fmu_messages(log)
    if model == "BallPlatePlant":
        assert "0 warning(s) and error(s)" in log and messages == [], log
    else:  # alone, the controller says once that the plant does not follow its commands, and steps on
        assert len(messages) == 1 and "Warning" in messages[0] and "plant does not follow" in messages[0], log


@needs_checker
@pytest.mark.parametrize("model", MODELS)
def test_ten_fresh_checker_processes_of_each_fmu_all_exit_0(pythonfmu_fmus, model, tmp_path):
    codes = [
        checker("-h", "1e-3", "-s", "0.1", "-l", "3", "-o", "out.csv", pythonfmu_fmus[model], cwd=tmp_path)[
            0
        ].returncode
        for _ in range(10)
    ]
    assert codes == [0] * 10


@pytest.fixture(scope="module")
def crosscheck_dir(pythonfmu_fmus, tmp_path_factory):
    return crosscheck.export_crosscheck(tmp_path_factory.mktemp("xc"), {k: Path(v) for k, v in pythonfmu_fmus.items()})


@needs_checker
@pytest.mark.parametrize("model", MODELS)
def test_the_checker_reproduces_the_crosscheck_reference(crosscheck_dir, model):
    folder = crosscheck_dir[model]
    opts = crosscheck.read_opt(folder / f"{model}_ref.opt")
    proc, log = checker(
        "-i",
        f"{model}_in.csv",
        "-n",
        "0",
        "-h",
        repr(opts["StepSize"]),
        "-s",
        repr(opts["StopTime"]),
        "-l",
        "3",
        "-o",
        "out.csv",
        f"{model}.fmu",
        cwd=folder,
    )
    assert proc.returncode == 0 and fmu_messages(log) == [] and "0 warning(s) and error(s)" in log, log
    out, ref = read_csv(str(folder / "out.csv")), read_csv(str(folder / f"{model}_ref.csv"))
    rows = np.searchsorted(out["time"], ref["time"] - 1e-9)  # a row every step; the reference's every 20 ms
    assert np.abs(out["time"][rows] - ref["time"]).max() < 1e-9  # its clock sums the steps
    worst = max(np.abs(out[n][rows] - ref[n]).max() for n in ref.dtype.names[1:])
    assert worst <= 1e-9


# -- a C co-simulation host of our own ---------------------------------------------------


def test_a_c_host_couples_both_fmus_and_converges_when_the_python_master_does(c_host, extracted, paper_run):
    proc = run_c_host(c_host, extracted, 12.0, 200)
    assert proc.returncode == 0 and proc.stderr == "", proc.stdout[-3000:] + proc.stderr
    settled = float(re.search(r"^settled (\S+)$", proc.stdout, re.M).group(1))
    assert settled == paper_run.trajectory.time_to(1e-6)  # the same sample as the in-process loop (9.524 s)
    assert "converged 1" in proc.stdout and "steps 12000" in proc.stdout
    assert "reopened steps 200" in proc.stdout  # after dlclose and dlopen of both binaries, new instances


def test_ten_fresh_c_host_processes_all_exit_0(c_host, extracted):
    runs = [run_c_host(c_host, extracted, 0.2, 20) for _ in range(10)]
    assert [(p.returncode, "done" in p.stdout) for p in runs] == [(0, True)] * 10, runs[0].stderr


def test_the_loader_says_through_the_logger_which_python_it_started(c_host, extracted):
    proc = run_c_host(c_host, extracted, 0.01, 1)
    started = [
        line
        for line in proc.stdout.splitlines()
        if line.startswith("[plant 0] ballplate: started the Python runtime this FMU carries")
    ]
    assert started and str(extracted["BallPlatePlant"]) in started[0]  # its own, whatever PATH says
    assert any(
        line.startswith("[controller 0] ballplate: running in the Python already in this process")
        for line in proc.stdout.splitlines()
    )


@needs_valgrind
def test_the_c_host_has_no_invalid_access_in_the_fmu_binaries(c_host, extracted):
    # the controller on the paper's turn rule, which plans nothing (a plan is 20 s under valgrind)
    proc, bad = fmu_binary_errors(
        [str(c_host), str(extracted["BallPlatePlant"]), str(extracted["TimeStateController"]), "0.02", "0.001", "10"],
        env={**bare_env(), "C_HOST_TURN_RULE": "0"},
    )
    assert proc.returncode == 0 and "done" in proc.stdout, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert bad == [], bad[0]


@pytest.fixture(scope="module")
def python_without_numpy(tmp_path_factory):
    venv = tmp_path_factory.mktemp("nonumpy") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    return venv / "bin" / "python"


def _older_python() -> str | None:
    """A Python 3.10 or older of this machine (pyenv's), if there is one."""
    root = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    found = sorted(root.glob("3.10.*/bin/python3.10")) + sorted(root.glob("3.9.*/bin/python3.9"))
    return str(found[0]) if found else None


def test_a_python_without_numpy_runs_the_fmus_when_the_user_names_it(c_host, extracted, python_without_numpy):
    proc = run_c_host(
        c_host, extracted, 0.05, 5, env=bare_env(**{native.ENVIRONMENT_VARIABLE: str(python_without_numpy)})
    )
    assert proc.returncode == 0 and "done" in proc.stdout, proc.stdout[-3000:]
    assert "[plant 0] ballplate: started Python" in proc.stdout  # the named one, not the FMU's own runtime


@pytest.mark.parametrize("choice", ["too old", "nothing"])
def test_a_python_that_cannot_run_the_fmu_fails_instantiation_with_one_logged_message(c_host, extracted, choice):
    named = _older_python() if choice == "too old" else "/nonexistent/python3"
    if named is None:
        pytest.skip("no Python older than 3.11 on this machine")
    proc = run_c_host(c_host, extracted, 0.01, 1, env=bare_env(**{native.ENVIRONMENT_VARIABLE: named}))
    assert proc.returncode == 3, proc.stdout + proc.stderr  # the host's own exit: no crash
    errors = [m for m in ("\n" + proc.stdout).split("\n[") if m.startswith("plant 3]")]  # fmi2Error, by the logger
    assert len(errors) == 1, proc.stdout
    assert f"{native.ENVIRONMENT_VARIABLE}={named}" in errors[0] and "To fix it" in errors[0]
    assert ("needs Python 3.11 or newer" if choice == "too old" else "No such file") in errors[0]
    assert "instantiate failed: plant" in proc.stdout


# -- Python hosts ------------------------------------------------------------------------


def test_a_python_host_keeps_one_libpython_its_own(pythonfmu_fmus, tmp_path):
    code = (
        "from fmpy import simulate_fmu; import sys; "
        f"simulate_fmu({pythonfmu_fmus['BallPlatePlant']!r}, stop_time=0.01, output_interval=1e-3); "
        f"simulate_fmu({pythonfmu_fmus['TimeStateController']!r}, stop_time=0.01, output_interval=1e-3); "
        "maps = open('/proc/self/maps').read().split(); "
        "print(sorted({p for p in maps if '/libpython3' in p}))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    libs = eval(proc.stdout)
    assert len(libs) <= 1  # the host's (none when its interpreter is linked statically)


_OLD_HOST = """
import ctypes, re, sys
folder, model = sys.argv[1], sys.argv[2]
guid = re.search(r'guid="([^"]+)"', open(folder + "/modelDescription.xml").read()).group(1).encode()
lib = ctypes.CDLL(folder + "/binaries/linux64/" + model + ".so")
LOG = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOG), ("allocate", ctypes.c_void_p), ("free", ctypes.c_void_p),
                ("step_finished", ctypes.c_void_p), ("environment", ctypes.c_void_p)]
messages = []
log = LOG(lambda env, name, status, category, message: messages.append((status, message.decode())))
libc = ctypes.CDLL(None)
callbacks = Callbacks(log, ctypes.cast(libc.calloc, ctypes.c_void_p), ctypes.cast(libc.free, ctypes.c_void_p),
                      None, None)
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
c = lib.fmi2Instantiate(b"old", 1, guid, ("file://" + folder + "/resources").encode(), ctypes.byref(callbacks), 0, 1)
print("instance", c)
for status, message in messages:
    print(status, message)
"""


def test_a_python_host_older_than_the_fmu_needs_gets_one_logged_error_and_no_instance(extracted):
    old = _older_python()
    if old is None:
        pytest.skip("no Python older than 3.11 on this machine")
    proc = subprocess.run(
        [old, "-c", _OLD_HOST, str(extracted["BallPlatePlant"]), "BallPlatePlant"],
        capture_output=True,
        text=True,
        timeout=120,
        env=bare_env(),
    )
    assert proc.returncode == 0 and proc.stderr == "", proc.stdout + proc.stderr  # the host goes on
    lines = proc.stdout.splitlines()
    assert lines[0] == "instance None"  # fmi2Instantiate returned NULL
    errors = [line for line in lines[1:] if line.startswith("3 ")]  # fmi2Error
    assert len(errors) == 1 and "needs Python 3.11 or newer" in errors[0] and "one process cannot hold two" in errors[0]
