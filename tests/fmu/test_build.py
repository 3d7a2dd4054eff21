"""Building the FMUs: outputs in place, rebuilt only when stale, carrying only what runs inside them,
under names private to each build, with our loader as the linux64 binary."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from ballplate.fmu import native, runtime
from ballplate.fmu.build import DIGEST_NAME, FMUS, adapter_script, build_fmus, private_names, source_digest

MODELS = tuple(FMUS)
# what an FMU carries of ballplate (under its private package): the package __init__, model/, the
# FMU base, its own adapter script, and pythonfmu's runtime
MODEL_FILES = (
    "__init__",
    "rolling",
    "pantograph",
    "plant",
    "lq",
    "schedule",
    "orientation",
    "sensor",
    "timestate",
    "reference",
    "attitude",
    "linalg",
    "contract",
    "declared",
    "loops",
)
BASE_FILES = ("__init__", "fmi2", "slave", "protocol", "variables", "state", "units", "structure")
PYTHONFMU_FILES = ("__init__", "fmi2slave", "enums", "variables", "logmsg", "default_experiment", "_version")


def bundled(model: str) -> set[str]:
    return {
        "__init__.py",
        *(f"model/{m}.py" for m in MODEL_FILES),
        *(f"fmu/{m}.py" for m in BASE_FILES),
        "fmu/adapters/__init__.py",
        f"fmu/adapters/{FMUS[model]}",
        *(f"fmu/_pythonfmu/{m}.py" for m in PYTHONFMU_FILES),
    }


def names(fmu: str) -> set[str]:
    with zipfile.ZipFile(fmu) as z:
        return set(z.namelist())


def test_build_is_skipped_when_up_to_date_and_redone_when_forced(pythonfmu_fmus, tmp_path):
    first = build_fmus(tmp_path)
    stamps = {m: p.stat().st_mtime_ns for m, p in first.items()}
    again = build_fmus(tmp_path)
    assert {m: p.stat().st_mtime_ns for m, p in again.items()} == stamps
    forced = build_fmus(tmp_path, force=True)
    assert all(p.stat().st_mtime_ns != stamps[m] for m, p in forced.items())


@pytest.mark.parametrize("model", MODELS)
def test_each_fmu_carries_exactly_the_model_the_adapter_base_its_script_and_pythonfmus_runtime(pythonfmu_fmus, model):
    package, _ = private_names(model, source_digest(adapter_script(model)))
    inside = {
        n.removeprefix(f"resources/{package}/")
        for n in names(pythonfmu_fmus[model])
        if n.startswith(f"resources/{package}/")
    }
    assert inside == bundled(model), sorted(inside ^ bundled(model))


@pytest.mark.parametrize("model", MODELS)
def test_nothing_is_bundled_under_a_name_a_host_could_import(pythonfmu_fmus, model):
    package, entry = private_names(model, source_digest(adapter_script(model)))
    top = {n.split("/")[1] for n in names(pythonfmu_fmus[model]) if n.startswith("resources/")}
    assert top == {package, f"{entry}.py", "slavemodule.txt", "build_digest.txt"}
    assert not any("__pycache__" in n for n in names(pythonfmu_fmus[model]))


@pytest.mark.parametrize("model", MODELS)
def test_the_linux64_binary_is_the_loader_and_the_wrapper_sits_beside_it(pythonfmu_fmus, model):
    with zipfile.ZipFile(pythonfmu_fmus[model]) as z:
        loader = z.read(f"binaries/linux64/{model}.so")
        wrapper = z.read(f"binaries/linux64/{model}{native.WRAPPER_SUFFIX}")
        assert not [n for n in z.namelist() if n.startswith("binaries/") and not n.startswith("binaries/linux64/")]
    assert b"fmi2DoStep" in loader and native.ENVIRONMENT_VARIABLE.encode() in loader  # ours: forwards fmi2 ...
    assert b"_Py_NoneStruct" not in loader  # ... and needs no Python symbol to load
    assert b"_Py_NoneStruct" in wrapper  # pythonfmu's wrapper does


def test_the_private_names_differ_between_the_fmus_and_follow_the_digest(pythonfmu_fmus):
    digests = {m: source_digest(adapter_script(m)) for m in MODELS}
    for model in MODELS:
        with zipfile.ZipFile(pythonfmu_fmus[model]) as z:
            assert z.read(DIGEST_NAME).decode() == digests[model]
            assert z.read("resources/slavemodule.txt").decode() == private_names(model, digests[model])[1]
    assert private_names(MODELS[0], digests[MODELS[0]])[0] != private_names(MODELS[1], digests[MODELS[1]])[0]


def test_the_digest_covers_the_build_python_and_the_loader_settings():
    script = adapter_script(MODELS[0])
    assert source_digest(script, "/usr/bin/python3") != source_digest(script, sys.executable)


def _settings() -> native.RuntimeSettings:
    """Settings of a self-contained loader, for compiling it (not for running it)."""
    interp = runtime.build_interpreter()
    return native.RuntimeSettings(
        "python", "libpython.so", interp.zip_name, (2, 17), str(interp.include), runtime.MAX_LIBRARIES
    )


def _compile(out: Path, sources: list[str], extra: list[str]) -> subprocess.CompletedProcess:
    """Compile the loader's sources as compile_loader does, warnings as errors."""
    return subprocess.run(
        [
            *native.find_compiler(),
            *native.FLAGS,
            "-Werror",
            *native.defines(sys.executable),
            *extra,
            "-o",
            str(out),
            *map(str, (native.HERE / s for s in sources)),
            *native.LIBS,
        ],
        capture_output=True,
        text=True,
    )


@pytest.mark.parametrize("kind", ["host-Python", "self-contained"])
@pytest.mark.parametrize("fmi", [2, 3])
def test_the_loader_compiles_without_a_warning(tmp_path, fmi, kind):
    sources, extra = list(native.SOURCES[fmi]), []
    if kind == "self-contained":
        sources.append(native.RUNTIME_SOURCE)
        extra = _settings().defines()
    proc = _compile(tmp_path / "l.so", sources, extra)
    assert proc.returncode == 0, proc.stderr


def test_the_self_contained_loader_does_not_compile_without_the_library_limit_of_runtime_py(tmp_path):
    limit = f"-DPYHOST_MAX_LIBRARIES={runtime.MAX_LIBRARIES}"
    defines = _settings().defines()
    assert limit in defines
    defines.remove(limit)
    proc = _compile(tmp_path / "l.so", [*native.SOURCES[2], native.RUNTIME_SOURCE], defines)
    assert proc.returncode != 0
    assert "#error" in proc.stderr and "PYHOST_MAX_LIBRARIES" in proc.stderr, proc.stderr


def test_without_a_c_compiler_the_build_stops_with_one_clear_line(tmp_path):
    env = {"PATH": str(tmp_path), "HOME": os.environ.get("HOME", "/tmp"), "CC": ""}
    proc = subprocess.run(
        [sys.executable, "-m", "ballplate", "build", "--dest", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ballplate build: error: no C compiler found"), proc.stderr
    assert "apt install gcc" in lines[0] and "CC" in lines[0]
    assert not list((tmp_path / "out").glob("*.fmu"))


def test_a_compiler_named_in_cc_that_does_not_exist_is_named_in_the_error():
    with pytest.raises(native.CompilerError, match="CC=no-such-cc"):
        native.find_compiler({"PATH": "/nonexistent", "CC": "no-such-cc"})


def test_the_digest_is_the_same_however_the_build_interpreter_is_named():
    # a venv's bin/python and its bin/python3.X (a console script's shebang) are one interpreter
    link = Path(sys.executable).with_name("python{}.{}".format(*sys.version_info[:2]))
    if not link.exists() or link == Path(sys.executable):
        pytest.skip(f"no other name for {sys.executable} beside it")
    code = (
        "from ballplate.fmu.build import adapter_script, source_digest; "
        "print(source_digest(adapter_script('BallPlatePlant')))"
    )
    digests = {
        subprocess.run([exe, "-c", code], capture_output=True, text=True, check=True).stdout
        for exe in (sys.executable, str(link))
    }
    assert len(digests) == 1
