"""Self-contained FMUs (the default build): each carries its Python runtime and runs where no Python is.

Proved in a machine with no Python (tests/helpers/no_python.py: a private mount namespace, as root,
that hides every interpreter, libpython, standard library, pyenv and virtual environment): the FMU
Compliance Checker on each FMU with its defaults, the C host on the paper case (also on a thread
with a 256 KiB stack, with one FMU's folder deleted while the other steps on, and with FMUs of two
builds). Without root those tests skip and say why. Also: at most 4 MB, what each kind says it
needs, the host-Python kind on request or when the build's Python has no shared libpython.
"""

import os
import re
import shutil
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from ballplate.fmu import build, runtime
from helpers import no_python
from helpers.checker import CHECKER, needs_checker
from helpers.fmu import compile_c_host

MODELS = ("BallPlatePlant", "TimeStateController")
ROOT = Path(__file__).resolve().parents[2]
needs_namespace = pytest.mark.skipif(no_python.why_not() is not None, reason=str(no_python.why_not()))
BARE = {"PATH": "/usr/bin:/bin", "HOME": "/tmp"}


def names(fmu) -> list[str]:
    with zipfile.ZipFile(fmu) as z:
        return z.namelist()


def read(fmu, name: str) -> str:
    with zipfile.ZipFile(fmu) as z:
        return z.read(name).decode()


# -- what the FMUs carry and say -------------------------------------------------------------


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("fmi", [2, 3])
def test_each_fmu_is_self_contained_and_at_most_4_mb(pythonfmu_fmus, pythonfmu_fmus3, model, fmi):
    fmu = (pythonfmu_fmus if fmi == 2 else pythonfmu_fmus3)[model]
    assert build.fmu_kind(fmu) == "self-contained"
    assert os.path.getsize(fmu) <= 4_000_000


@pytest.mark.parametrize("model", MODELS)
def test_the_fmu_says_it_needs_no_tool_and_names_the_glibc_it_needs(pythonfmu_fmus, model):
    assert read_model_description(pythonfmu_fmus[model]).coSimulation.needsExecutionTool is False
    text = read(pythonfmu_fmus[model], build.DEPENDENCIES_NAME)
    glibc = re.search(r"glibc (\d+)\.(\d+) or newer", text)
    assert glibc and "nothing else" in text
    with zipfile.ZipFile(pythonfmu_fmus[model]) as z:
        loader = z.read(f"binaries/linux64/{model}.so")
    assert b"glibc %d.%d or newer" in loader  # the loader checks it (the numbers are compiled in)
    assert (
        (2, 17)
        <= (int(glibc.group(1)), int(glibc.group(2)))
        <= tuple(map(int, os.confstr("CS_GNU_LIBC_VERSION").split()[1].split(".")[:2]))
    )


@pytest.mark.parametrize("model", MODELS)
def test_the_runtime_holds_only_standard_library_modules_and_no_numpy(pythonfmu_fmus, model):
    modules = read(pythonfmu_fmus[model], "binaries/linux64/python/modules.txt").split()
    assert "json" in modules and "encodings" in modules
    assert not [m for m in modules if m.split(".")[0] in ("numpy", "scipy", "control", "fmpy", "ballplate")]
    with zipfile.ZipFile(pythonfmu_fmus[model]) as z:
        inner = zipfile.ZipFile(z.open(f"binaries/linux64/python/python{sys.version_info[0]}{sys.version_info[1]}.zip"))
        pyc = {n.removesuffix(".pyc").removesuffix("/__init__").replace("/", ".") for n in inner.namelist()}
    assert pyc <= set(modules) and "json" in pyc


@pytest.mark.parametrize("model", MODELS)
def test_only_linux_binaries_are_shipped(pythonfmu_fmus, pythonfmu_fmus3, model):
    assert {n.split("/")[1] for n in names(pythonfmu_fmus[model]) if n.startswith("binaries/")} == {"linux64"}
    assert {n.split("/")[1] for n in names(pythonfmu_fmus3[model]) if n.startswith("binaries/")} == {"x86_64-linux"}


@pytest.fixture(scope="module")
def host_python_fmus(tmp_path_factory):
    return build.build_fmus(tmp_path_factory.mktemp("host_python"), host_python=True)


def test_the_host_python_kind_on_request_says_it_needs_a_python(host_python_fmus):
    fmu = host_python_fmus["BallPlatePlant"]
    assert build.fmu_kind(fmu) == "host-Python"
    assert read_model_description(str(fmu)).coSimulation.needsExecutionTool is True
    assert "Python 3.11 or newer" in read(fmu, build.DEPENDENCIES_NAME)
    assert not [n for n in names(fmu) if "/python/" in n]


def test_without_a_shared_libpython_the_build_makes_the_host_python_kind_with_one_warning(monkeypatch, tmp_path):
    real = runtime.build_interpreter()
    monkeypatch.setattr(
        runtime,
        "build_interpreter",
        lambda: runtime.Interpreter(real.version, None, real.stdlib, real.dynload, real.include),
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = build.build_fmus(tmp_path)
    messages = [str(w.message) for w in caught if issubclass(w.category, build.HostPythonWarning)]
    assert len(messages) == 1 and "no shared libpython" in messages[0] and "--enable-shared" in messages[0]
    assert build.fmu_kind(out["BallPlatePlant"]) == "host-Python"


def test_an_fmu_over_4_mb_is_not_written_and_the_build_says_why(monkeypatch, tmp_path):
    monkeypatch.setattr(build, "MAX_FMU_BYTES", 1_000_000)
    with pytest.raises(build.BuildError, match=r"over the 1,000,000 bytes"):
        build.build_fmus(tmp_path, fmi=2)
    assert not list(tmp_path.glob("*.fmu"))


def test_the_build_refuses_fmu_code_that_needs_more_than_the_standard_library(tmp_path):
    res = tmp_path / "resources"
    res.mkdir()
    (res / "needs_numpy.py").write_text("import numpy\n")
    with pytest.raises(runtime.RuntimeBuildError, match="numpy"):
        runtime.imported_modules(res, "needs_numpy")


def test_python_hosts_give_the_same_bits_with_either_kind(pythonfmu_fmus, host_python_fmus, tmp_path):
    from ballplate.cosim.master import simulate
    from helpers.systems import paper_system

    csvs = []
    for i, fmu_set in enumerate((pythonfmu_fmus, {k: str(v) for k, v in host_python_fmus.items()})):
        sc = paper_system(fmu_set)
        csvs.append(tmp_path / f"run{i}.csv")
        simulate(sc.components, sc.connections, stop_time=2.0, step=1e-3, order=sc.order, csv=csvs[-1], keep=False)
    assert csvs[0].read_bytes() == csvs[1].read_bytes()


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_simulate_fmu_gives_the_same_bits_with_either_kind(pythonfmu_fmus, host_python_fmus, model):
    from fmpy import simulate_fmu

    runs = [
        simulate_fmu(str(f), stop_time=0.5, output_interval=1e-3)
        for f in (pythonfmu_fmus[model], host_python_fmus[model])
    ]
    assert runs[0].dtype == runs[1].dtype and runs[0].tobytes() == runs[1].tobytes()


# -- in a machine with no Python ------------------------------------------------------------


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    return compile_c_host("c_host", tmp_path_factory.mktemp("c_host_np"))


def extract(pythonfmu_fmus: dict, folder: Path) -> dict[str, Path]:
    for model in MODELS:
        with zipfile.ZipFile(pythonfmu_fmus[model]) as z:
            z.extractall(folder / model)
    return {m: folder / m for m in MODELS}


def in_no_python(command: list, keep: tuple, env: dict | None = None) -> subprocess.CompletedProcess:
    proc = no_python.run([str(c) for c in command], keep, env={**BARE, **(env or {})}, timeout=900)
    assert proc.stdout.startswith("no-python: hidden\n"), proc.stdout[-2000:] + proc.stderr[-2000:]
    return proc


@needs_namespace
def test_the_namespace_really_has_no_python(tmp_path):
    proc = no_python.run(["sh", "-c", "python3 -c 1; echo rc=$?"], (tmp_path,), env=BARE)
    assert proc.stdout.startswith("no-python: hidden\n") and "rc=0" not in proc.stdout, proc.stdout + proc.stderr


@needs_namespace
@needs_checker
@pytest.mark.parametrize("model", MODELS)
def test_with_no_python_the_checker_runs_each_fmu_with_its_defaults(pythonfmu_fmus, model, tmp_path):
    keep = (tmp_path, Path(pythonfmu_fmus[model]).parent, Path(CHECKER))
    proc = in_no_python(
        [
            CHECKER,
            "-e",
            tmp_path / "log.txt",
            "-h",
            "1e-3",
            "-s",
            "10",
            "-l",
            "3",
            "-o",
            tmp_path / "out.csv",
            pythonfmu_fmus[model],
        ],
        keep,
        env={"TMPDIR": str(tmp_path)},
    )
    log = (tmp_path / "log.txt").read_text()
    assert proc.returncode == 0 and proc.stderr == "", log[-3000:] + proc.stderr
    assert "FMU Error" not in log and "[FMU][logError" not in log
    if model == "BallPlatePlant":
        assert "0 warning(s) and error(s)" in log, log[-3000:]


@pytest.fixture(scope="module")
def extracted(pythonfmu_fmus, tmp_path_factory):
    return extract(pythonfmu_fmus, tmp_path_factory.mktemp("extracted_np"))


def c_host_in_no_python(c_host, dirs, stop_time, more, env=None):
    keep = (c_host.parent, *(d.parent for d in dirs.values()))
    return in_no_python(
        [c_host, dirs["BallPlatePlant"], dirs["TimeStateController"], stop_time, "0.001", more], keep, env
    )


@needs_namespace
def test_with_no_python_the_c_host_settles_at_the_paper_time_and_reopens(c_host, extracted, paper_run):
    proc = c_host_in_no_python(c_host, extracted, 12.0, 200)
    assert proc.returncode == 0 and proc.stderr == "", proc.stdout[-3000:] + proc.stderr
    settled = float(re.search(r"^settled (\S+)$", proc.stdout, re.M).group(1))
    assert settled == paper_run.trajectory.time_to(1e-6)  # 9.524 s, the same sample as the in-process loop
    assert "converged 1" in proc.stdout and "reopened steps 200" in proc.stdout
    assert "started the Python runtime this FMU carries" in proc.stdout


@needs_namespace
def test_with_no_python_the_c_host_runs_on_a_thread_with_a_256_kib_stack(c_host, extracted):
    proc = c_host_in_no_python(c_host, extracted, 1.0, 50, env={"C_HOST_STACK_KIB": "256"})
    assert proc.returncode == 0 and proc.stderr == "", proc.stdout[-3000:] + proc.stderr
    assert "steps 1000" in proc.stdout and "reopened steps 50" in proc.stdout


@needs_namespace
def test_with_no_python_the_controller_steps_on_after_the_plant_and_its_folder_are_gone(
    c_host, pythonfmu_fmus, tmp_path
):
    dirs = extract(pythonfmu_fmus, tmp_path)  # the plant's loader started the runtime from the plant's folder
    proc = c_host_in_no_python(c_host, dirs, 0.5, 400, env={"C_HOST_DELETE_PLANT": "1"})
    assert proc.returncode == 0 and proc.stderr == "", proc.stdout[-3000:] + proc.stderr
    assert "alone steps 400" in proc.stdout and not dirs["BallPlatePlant"].exists()


@pytest.fixture(scope="module")
def other_build(tmp_path_factory):
    """Both FMUs of another build (a variant of this checkout: another default ball start), built in a
    process of its own."""
    tmp = tmp_path_factory.mktemp("other_build")
    src = tmp / "src"
    shutil.copytree(ROOT / "src" / "ballplate", src / "ballplate", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(  # over the checkout's stub package (src/ballplate/fmu/adapters/), as a wheel lays them
        ROOT / "fmu_src",
        src / "ballplate" / "fmu" / "adapters",
        ignore=shutil.ignore_patterns("__pycache__"),
        dirs_exist_ok=True,
    )
    plant_py = src / "ballplate" / "model" / "plant.py"
    plant_py.write_text(plant_py.read_text() + "\n# another build\n")
    code = f"from ballplate.fmu.build import build_fmus; build_fmus({str(tmp / 'v')!r})"
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp, env=dict(os.environ, PYTHONPATH=str(src))
    )
    assert proc.returncode == 0, proc.stderr
    return {m: str(tmp / "v" / f"{m}.fmu") for m in MODELS}


@needs_namespace
def test_with_no_python_fmus_of_two_builds_run_together(c_host, pythonfmu_fmus, other_build, tmp_path, paper_run):
    assert read(pythonfmu_fmus["BallPlatePlant"], build.DIGEST_NAME) != read(
        other_build["BallPlatePlant"], build.DIGEST_NAME
    )
    dirs = {
        **extract(
            {
                "BallPlatePlant": other_build["BallPlatePlant"],
                "TimeStateController": pythonfmu_fmus["TimeStateController"],
            },
            tmp_path,
        )
    }
    proc = c_host_in_no_python(c_host, dirs, 12.0, 20)
    assert proc.returncode == 0 and proc.stderr == "", proc.stdout[-3000:] + proc.stderr
    settled = float(re.search(r"^settled (\S+)$", proc.stdout, re.M).group(1))
    assert settled == paper_run.trajectory.time_to(1e-6) and "converged 1" in proc.stdout


@needs_namespace
def test_with_no_python_the_fmi3_pair_runs_the_paper_case_in_a_c_host(pythonfmu_fmus3, tmp_path, paper_run):
    exe = compile_c_host("c_host3", tmp_path)
    dirs = extract(pythonfmu_fmus3, tmp_path)
    proc = in_no_python([exe, dirs["BallPlatePlant"], dirs["TimeStateController"], 12, "0.001", 50], (tmp_path,))
    assert proc.returncode == 0 and proc.stderr == "", proc.stdout[-3000:] + proc.stderr
    settled = float(re.search(r"^settled (\S+)$", proc.stdout, re.M).group(1))
    assert settled == paper_run.trajectory.time_to(1e-6) and "reopened steps 50" in proc.stdout


@needs_namespace
def test_a_path_gone_before_the_namespace_covers_it_is_passed_over_without_a_word(tmp_path, monkeypatch):
    """Tests on other workers unpack FMUs into the temporary folder and remove them at any time."""
    found = no_python.hidden
    gone = [str(tmp_path / "removed-folder")], [str(tmp_path / "removed" / "libpython3.11.so.1.0")]
    monkeypatch.setattr(no_python, "hidden", lambda keep: (found(keep)[0] + gone[0], found(keep)[1] + gone[1]))
    proc = no_python.run(["true"], (tmp_path,), timeout=300)
    assert proc.returncode == 0 and proc.stderr == "" and proc.stdout == "no-python: hidden\n"
