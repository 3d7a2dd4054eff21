"""The native FMUs' C toolchain (ballplate.fmu.toolchain): zig cc of the ziglang package for an
explicit target, or the compiler $BALLPLATE_CC names; one clear line when there is none; the flags
that keep CPython's float bits; and the ELF reader behind the manylinux2014-style audit."""

import ctypes
import math
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ballplate.fmu import toolchain


@pytest.fixture(scope="module")
def tc(c_toolchain):
    return c_toolchain


def test_no_toolchain_is_one_line_that_says_what_to_install(monkeypatch):
    monkeypatch.setattr(toolchain.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(toolchain.ToolchainError) as caught:
        toolchain.find_toolchain({"PATH": os.defpath})
    message = str(caught.value)
    assert "\n" not in message and "ziglang" in message and toolchain.ENVIRONMENT_VARIABLE in message


def test_a_named_compiler_that_is_not_on_path_is_one_line():
    with pytest.raises(
        toolchain.ToolchainError, match="^BALLPLATE_CC=no-such-cc-here -O1: no-such-cc-here is not on PATH$"
    ) as caught:
        toolchain.find_toolchain({toolchain.ENVIRONMENT_VARIABLE: "no-such-cc-here -O1", "PATH": os.defpath})
    assert "\n" not in str(caught.value)


def test_a_named_compiler_is_taken_with_its_flags(tmp_path):
    cc = tmp_path / "mycc"
    cc.write_text("#!/bin/sh\n")
    cc.chmod(0o755)
    found = toolchain.find_toolchain({toolchain.ENVIRONMENT_VARIABLE: "mycc -m64", "PATH": str(tmp_path)})
    assert found == toolchain.Toolchain((str(cc), "-m64"), zig=False)


def test_a_system_compiler_builds_for_this_machine_only():
    system = toolchain.Toolchain(("/usr/bin/cc",), zig=False)
    with pytest.raises(toolchain.ToolchainError, match="builds for this machine"):
        system.target_flags("aarch64-linux-gnu.2.17" if os.uname().machine == "x86_64" else "x86_64-linux-gnu.2.17")


def test_zig_is_given_the_target():
    zig = toolchain.Toolchain(("zig", "cc"), zig=True)
    assert zig.target_flags(toolchain.LINUX_X86_64) == ["-target", "x86_64-linux-gnu.2.17"]
    assert zig.target_flags("aarch64-linux-gnu.2.17") == ["-target", "aarch64-linux-gnu.2.17"]


def test_a_compile_error_carries_the_command_and_the_compilers_message(tc, tmp_path):
    bad = tmp_path / "bad.c"
    bad.write_text("int f(void) { return undeclared_name; }\n")
    with pytest.raises(toolchain.ToolchainError, match="undeclared_name") as caught:
        toolchain.compile_c([bad], tmp_path / "bad.so", toolchain=tc)
    assert "-ffp-contract=off" in str(caught.value)


def test_warnings_fail_only_when_asked(tc, tmp_path):
    source = tmp_path / "warn.c"
    source.write_text("int f(int x) { int unused; return x; }\n")
    assert toolchain.compile_c([source], tmp_path / "warn.so", toolchain=tc).is_file()
    with pytest.raises(toolchain.ToolchainError, match="unused"):
        toolchain.compile_c([source], tmp_path / "warn2.so", warnings_as_errors=True, toolchain=tc)


def test_the_flags_keep_libm_calls_as_calls(tc, tmp_path):
    # without -fno-builtin clang makes pow(x, 2.0) x*x and pow(2.0, x) exp2(x), which glibc's pow
    # does not always equal (about 1 in 1200 random x each); Python calls pow
    source = tmp_path / "calls.c"
    source.write_text(
        "#include <math.h>\n"
        "double square(double x) { return pow(x, 2.0); }\n"
        "double two_to(double x) { return pow(2.0, x); }\n"
    )
    lib = ctypes.CDLL(str(toolchain.compile_c([source], tmp_path / "calls.so", visibility_hidden=False, toolchain=tc)))
    for fn in (lib.square, lib.two_to):
        fn.restype, fn.argtypes = ctypes.c_double, [ctypes.c_double]
    r = random.Random(5)
    xs = [r.uniform(-10.0, 10.0) for _ in range(20000)]
    assert any(x**2 != x * x for x in xs) and any(2.0**x != math.exp2(x) for x in xs)
    assert [lib.square(x) for x in xs] == [x**2 for x in xs]
    assert [lib.two_to(x) for x in xs] == [2.0**x for x in xs]


def test_the_same_sources_give_the_same_bytes_in_another_folder(tc, tmp_path):
    built = []
    for folder in ("one", "another/deeper"):
        (tmp_path / folder).mkdir(parents=True)
        source = tmp_path / folder / "same.c"
        source.write_text("#include <math.h>\ndouble f(double x) { return sin(x) + 1.0; }\n")
        built.append(toolchain.compile_c([source], tmp_path / folder / "same.so", toolchain=tc).read_bytes())
    assert built[0] == built[1]


def test_visibility_hidden_exports_only_what_is_marked(tc, tmp_path):
    source = tmp_path / "vis.c"
    source.write_text(
        'int hidden(void) { return 1; }\n__attribute__((visibility("default"))) int shown(void) { return 2; }\n'
    )
    lib = ctypes.CDLL(str(toolchain.compile_c([source], tmp_path / "vis.so", toolchain=tc)))
    assert lib.shown() == 2 and not hasattr(lib, "hidden")


def test_the_audit_names_a_symbol_newer_than_glibc_2_17():
    extension = getattr(math, "__file__", None)
    if extension is None or max(toolchain.elf_needs(extension).glibc_versions()) <= (2, 17):
        pytest.skip("this Python's math module is built in, or needs no glibc newer than 2.17")
    problems = toolchain.audit(extension)
    assert any("newer than 2.17" in p and "pow" in p for p in problems)


def test_the_audit_names_a_library_that_is_not_allowed():
    problems = toolchain.audit(sys.executable, allowed={"libc.so.6"})
    needed = toolchain.elf_needs(sys.executable).needed
    assert [p for p in problems if p.startswith("needs lib")] == [
        f"needs {lib}, not one of libc.so.6" for lib in needed if lib != "libc.so.6"
    ]


@pytest.mark.skipif(shutil.which("readelf") is None, reason="binutils' readelf is not installed")
def test_the_elf_reader_agrees_with_readelf():
    path = Path(sys.executable).resolve()  # any ELF with libraries and versions: the interpreter
    needs = toolchain.elf_needs(path)
    dynamic = subprocess.run(["readelf", "-dW", str(path)], capture_output=True, text=True, check=True).stdout
    assert list(needs.needed) == [
        line.split("[")[1].split("]")[0] for line in dynamic.splitlines() if "(NEEDED)" in line
    ]
    versions = subprocess.run(["readelf", "-VW", str(path)], capture_output=True, text=True, check=True).stdout
    section = versions.split(".gnu.version_r")[1]
    names = {line.split("Name:")[1].split()[0] for line in section.splitlines() if "Name:" in line}
    assert names == {v for vs in needs.versions.values() for v in vs}


def test_a_file_that_is_not_elf_is_refused(tmp_path):
    text = tmp_path / "not.so"
    text.write_text("hello")
    with pytest.raises(ValueError, match="not an ELF file"):
        toolchain.elf_needs(text)
