"""platforms.audit: what a native binary may need of its platform, read from the file itself (the PE
import table of a Windows DLL, the ELF's machine, needed libraries and symbol versions)."""

from pathlib import Path

import pytest

from ballplate.fmu import platforms, toolchain


@pytest.fixture(scope="module")
def dlls(tmp_path_factory, c_toolchain) -> dict[str, Path]:
    """Two win64 DLLs: one that needs only the C library, one that also calls USER32's MessageBoxA."""
    folder = tmp_path_factory.mktemp("dlls")
    plain, gui = folder / "plain.c", folder / "gui.c"
    plain.write_text('#include <stdio.h>\n__declspec(dllexport) int f(char *s) { return sprintf(s, "%d", 1); }\n')
    gui.write_text(
        '#include <windows.h>\n__declspec(dllexport) int f(void) { return MessageBoxA(NULL, "x", "y", 0); }\n'
    )
    win64 = platforms.PLATFORMS["win64"].target
    return {
        "plain": toolchain.compile_c([plain], folder / "plain.dll", target=win64, toolchain=c_toolchain),
        "gui": toolchain.compile_c([gui], folder / "gui.dll", target=win64, toolchain=c_toolchain, libs=["-luser32"]),
    }


def test_a_dll_that_needs_only_kernel32_and_the_ucrt_passes(dlls):
    image = platforms.read_pe(dlls["plain"])
    assert "KERNEL32.dll" in image.imports and image.exports == ("f",)
    assert platforms.audit(dlls["plain"], platforms.PLATFORMS["win64"]) == []


def test_a_dll_that_imports_another_library_is_named_with_it(dlls):
    problems = platforms.audit(dlls["gui"], platforms.PLATFORMS["win64"])
    assert problems == ["imports USER32.dll, not KERNEL32.dll or the Universal C Runtime (api-ms-win-crt-*.dll)"]


def test_a_linux_binary_of_another_machine_is_refused_for_the_platform(dlls, tmp_path, c_toolchain):
    source = tmp_path / "f.c"
    source.write_text("int f(int x) { return x + 1; }\n")
    x86 = toolchain.compile_c([source], tmp_path / "f.so", toolchain=c_toolchain)
    assert platforms.audit(x86, platforms.PLATFORMS["linux64"]) == []
    assert platforms.audit(x86, platforms.PLATFORMS["aarch64-linux"]) == ["is not a binary for aarch64-linux"]
    with pytest.raises(ValueError, match="not a PE file"):
        platforms.read_pe(x86)
