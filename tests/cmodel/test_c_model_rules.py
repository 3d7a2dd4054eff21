"""The C model's files (the plant's: pantograph.c, orientation.c, sensor.c, plant.c; the controller's:
linalg.c, lq.c, schedule.c, attitude.c ...) and the FMU adapters (plant_fmu.c, timestate_fmu.c) keep
the rules of cmodel/README.md that a compiler or the compiled library can show: no warning with -Wall
-Wextra, no stack frame over 16 KiB, no function over 60 lines, no writable global data, no allocation."""

import re
import subprocess

import pytest

from ballplate.fmu import cbuild, ctables, toolchain
from helpers import cmodel

# the controller's files, dependencies first (all linked together by the last test)
CONTROLLER = ("linalg", "lq", "schedule", "attitude", "contract", "loops", "timestate")
FILES = [toolchain.CMODEL / f"{name}.c" for name in (*cmodel.MODULES, *CONTROLLER)]
ADAPTERS = {model: toolchain.CMODEL / name for model, name in cbuild.ADAPTERS.items()}  # model -> MODEL_fmu.c


@pytest.fixture(scope="module")
def tc(c_toolchain):
    return c_toolchain


@pytest.mark.parametrize("source", FILES, ids=lambda p: p.name)
def test_a_file_compiles_without_warnings_and_no_stack_frame_over_16_kib(tc, source, tmp_path):
    cmd = [*tc.command, *tc.target_flags(toolchain.LINUX_X86_64), *toolchain.FLAGS, "-Werror"]
    cmd += ["-Wframe-larger-than=16384", f"-I{toolchain.CMODEL}", "-c", str(source), "-o", str(tmp_path / "x.o")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr


def function_lengths(text: str) -> dict[str, int]:
    """Lines of each function defined at the top level (from its name's line to its closing brace
    in the first column)."""
    lengths, start, name = {}, None, None
    for number, line in enumerate(text.splitlines(), 1):
        found = re.match(r"^[A-Za-z].*?\b(\w+)\(", line)
        if start is None and found and not line.rstrip().endswith(";") and not line.startswith("typedef"):
            start, name = number, found.group(1)
            if line.rstrip().endswith("}"):  # on one line
                lengths[name], start = 1, None
        elif start is not None and line.startswith("}"):
            lengths[name] = number - start + 1
            start = None
    return lengths


@pytest.mark.parametrize("model", list(ADAPTERS))
def test_an_adapter_compiles_without_warnings_and_no_stack_frame_over_16_kib(tc, model, tmp_path):
    # with the declarations of its generated tables (generated.h, from the model's parts alone)
    adapter = ADAPTERS[model]
    _, headers = cbuild.model_sources(adapter)
    (tmp_path / "generated.h").write_text(ctables.prototypes(cbuild._parts(model), tuple(headers)))
    cmd = [*tc.command, *tc.target_flags(toolchain.LINUX_X86_64), *toolchain.FLAGS, "-Werror"]
    cmd += ["-Wframe-larger-than=16384", f"-I{tmp_path}", f"-I{toolchain.CMODEL}", "-c", str(adapter)]
    proc = subprocess.run([*cmd, "-o", str(tmp_path / "x.o")], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("source", [*FILES, *ADAPTERS.values()], ids=lambda p: p.name)
def test_no_function_is_over_60_lines(source):
    lengths = function_lengths(source.read_text())
    assert len(lengths) >= 5
    assert {name: n for name, n in lengths.items() if n > 60} == {}


def test_the_model_has_no_writable_global_data_and_allocates_nothing(tmp_path):
    sources = [toolchain.CMODEL / "compat.c", toolchain.CMODEL / "errors.c", *FILES]
    out = toolchain.compile_c(sources, tmp_path / "model.so", visibility_hidden=False, warnings_as_errors=True)
    sections = toolchain.elf_sections(out)
    assert {n: size for n, size in sections.items() if n in (".data", ".bss", ".tdata", ".tbss") and size} == {}
    imported = set(toolchain.elf_needs(out).symbols)
    assert {"cos", "sin", "atan2", "pow"} <= imported
    assert imported & {"malloc", "calloc", "realloc", "free", "aligned_alloc", "posix_memalign"} == set()


@pytest.mark.parametrize("platform", ["win64", "aarch64-linux"])
def test_every_file_and_the_fmu_core_compile_without_warnings_for_the_other_platforms(tc, platform, tmp_path):
    from ballplate.fmu import native, platforms

    core = [toolchain.CMODEL / name for name in ("fmu.c", "fmi2.c", "fmi3.c")]
    cmd = [*tc.command, *tc.target_flags(platforms.PLATFORMS[platform].target), *toolchain.FLAGS, "-Werror"]
    cmd += [f"-I{toolchain.CMODEL}", f"-I{native.HERE}", f"-I{native.FMI_HEADERS}", "-c"]
    warned = {}
    for source in FILES + core:  # one at a time: zig cannot write several COFF objects in one call
        proc = subprocess.run([*cmd, str(source)], capture_output=True, text=True, timeout=600, cwd=tmp_path)
        if proc.returncode != 0:
            warned[source.name] = proc.stderr
    assert warned == {}
