"""The platforms a native FMU carries a binary for, and what each binary may need of its system.

A native FMU holds one binary per platform, each in the folder the FMI version names it by:

| platform      | FMI 2.0 folder          | FMI 3.0 folder   | zig target               | binary |
|---------------|-------------------------|------------------|--------------------------|--------|
| linux64       | binaries/linux64        | x86_64-linux     | x86_64-linux-gnu.2.17    | .so    |
| win64         | binaries/win64          | x86_64-windows   | x86_64-windows-gnu       | .dll   |
| aarch64-linux | binaries/aarch64-linux  | aarch64-linux    | aarch64-linux-gnu.2.17   | .so    |

FMI 2.0 names six platforms only (win32, win64, linux32, linux64, darwin32, darwin64): none for 64-bit
ARM. Its aarch64 binary goes where FMI 3.0 puts it, `binaries/aarch64-linux`, the name tools that load
FMI 2.0 FMUs on ARM look for besides their own (docs/platforms.md says which do).

What a binary may need: a Linux one, libc.so.6 and libm.so.6 of glibc 2.17 or newer (toolchain.audit);
a Windows one, KERNEL32.dll and the Universal C Runtime's api-ms-win-crt-*.dll (part of Windows 10 and
later, an update on 7 and 8.1), nothing else (audit_pe below, from the PE file's import table, in pure
Python).
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

from . import toolchain


@dataclass(frozen=True)
class Platform:
    """One platform of the native FMUs: its name (the FMI 2.0 folder), its FMI 3.0 folder, the zig
    target that builds for it, the binary's suffix and its machine (ELF e_machine or PE Machine)."""

    name: str
    fmi3: str
    target: str
    suffix: str
    machine: int

    def folder(self, fmi: int) -> str:
        """The folder under binaries/ of an FMU of FMI version `fmi` (2 or 3)."""
        return self.name if fmi == 2 else self.fmi3

    @property
    def windows(self) -> bool:
        return self.suffix == ".dll"


_EM_X86_64, _EM_AARCH64, _PE_AMD64 = 62, 183, 0x8664
PLATFORMS = {
    p.name: p
    for p in (
        Platform("linux64", "x86_64-linux", toolchain.LINUX_X86_64, ".so", _EM_X86_64),
        Platform("win64", "x86_64-windows", "x86_64-windows-gnu", ".dll", _PE_AMD64),
        Platform("aarch64-linux", "aarch64-linux", "aarch64-linux-gnu.2.17", ".so", _EM_AARCH64),
    )
}
DEFAULT = tuple(PLATFORMS)  # what `ballplate build --native` puts in every native FMU
ALLOWED_DLLS = frozenset({"kernel32.dll"})  # besides the Universal C Runtime's api-ms-win-crt-*.dll
UCRT_PREFIX = "api-ms-win-crt-"


def buildable(tc: toolchain.Toolchain) -> tuple[str, ...]:
    """The platforms a toolchain builds for by default: all with zig cc, this machine's (linux64) alone
    with a system compiler ($BALLPLATE_CC)."""
    return DEFAULT if tc.zig else ("linux64",)


def warm_up(names=DEFAULT, tc: toolchain.Toolchain | None = None) -> None:
    """Have zig build the C libraries of the platforms (`names`) into its cache: a one-line library
    compiled with the native build's flags for each (the first for win64 on a machine builds zig's
    MinGW C library, about 4 minutes of CPU; later builds find it). .ci/run does it in the background."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="ballplate_warm_") as tmp:
        source = Path(tmp) / "warm.c"
        source.write_text("int ballplate_warm(int x) { return x + 1; }\n")
        for platform in by_name(names):
            toolchain.compile_c([source], Path(tmp) / f"warm{platform.suffix}", target=platform.target, toolchain=tc)


def by_name(names) -> tuple[Platform, ...]:
    """The platforms named (a comma-separated string or names), in the table's order; ValueError naming
    one that is none."""
    wanted = [n.strip() for n in names.split(",")] if isinstance(names, str) else list(names)
    unknown = [n for n in wanted if n not in PLATFORMS]
    if unknown or not wanted:
        raise ValueError(f"platform {', '.join(unknown) or '(none)'}: must be one of {', '.join(PLATFORMS)}")
    return tuple(p for p in PLATFORMS.values() if p.name in wanted)


@dataclass(frozen=True)
class PeImage:
    """What a PE file (a Windows DLL or executable) says of itself: its machine, the DLLs it imports
    (in order), and the names it exports."""

    machine: int
    imports: tuple[str, ...]
    exports: tuple[str, ...]


def read_pe(path: str | os.PathLike) -> PeImage:
    """The machine, imported DLLs and exported names of the PE file at `path` (PE32+ only); ValueError
    if it is none."""
    data = Path(path).read_bytes()
    if data[:2] != b"MZ":
        raise ValueError(f"{path}: not a PE file")
    pe = struct.unpack_from("<I", data, 0x3C)[0]
    if data[pe : pe + 4] != b"PE\0\0":
        raise ValueError(f"{path}: not a PE file")
    machine, n_sections = struct.unpack_from("<HH", data, pe + 4)
    optional_size = struct.unpack_from("<H", data, pe + 20)[0]
    optional = pe + 24
    if struct.unpack_from("<H", data, optional)[0] != 0x20B:
        raise ValueError(f"{path}: not a 64-bit (PE32+) image")
    export_rva, _, import_rva, _ = struct.unpack_from("<IIII", data, optional + 112)
    sections = [struct.unpack_from("<8sIIII", data, optional + optional_size + 40 * k) for k in range(n_sections)]

    def offset(rva: int) -> int:  # the file offset of a relative virtual address
        for _, size, address, raw_size, raw in sections:
            if address <= rva < address + max(size, raw_size):
                return raw + rva - address
        raise ValueError(f"{path}: address {rva:#x} is in no section")

    def text(rva: int) -> str:
        at = offset(rva)
        return data[at : data.index(b"\0", at)].decode("ascii")

    imports, at = [], offset(import_rva) if import_rva else None
    while at is not None:
        lookup, _, _, name, first = struct.unpack_from("<IIIII", data, at)
        if not (lookup or name or first):
            break
        imports.append(text(name))
        at += 20
    exports = []
    if export_rva:
        n_names, names = struct.unpack_from("<I4xI", data, offset(export_rva) + 24)
        exports = [text(struct.unpack_from("<I", data, offset(names) + 4 * k)[0]) for k in range(n_names)]
    return PeImage(machine, tuple(imports), tuple(exports))


def audit_pe(path: str | os.PathLike, machine: int = _PE_AMD64) -> list[str]:
    """What keeps the Windows DLL at `path` from loading on every 64-bit Windows with the Universal C
    Runtime: another machine, a DLL that is neither KERNEL32 nor the UCRT's. Empty when there is nothing."""
    image = read_pe(path)
    problems = [] if image.machine == machine else [f"is for machine {image.machine:#x}, not {machine:#x}"]
    for dll in image.imports:
        if dll.lower() not in ALLOWED_DLLS and not dll.lower().startswith(UCRT_PREFIX):
            problems.append(f"imports {dll}, not KERNEL32.dll or the Universal C Runtime ({UCRT_PREFIX}*.dll)")
    return problems


def elf_machine(path: str | os.PathLike) -> int:
    """The e_machine of the ELF file at `path` (62 x86_64, 183 aarch64); ValueError if it is none."""
    data = Path(path).read_bytes()[:20]
    if data[:4] != b"\x7fELF":
        raise ValueError(f"{path}: not an ELF file")
    return struct.unpack_from("<H" if data[5] == 1 else ">H", data, 18)[0]


def audit(path: str | os.PathLike, platform: Platform) -> list[str]:
    """What keeps the binary at `path` from loading on every system of `platform`: toolchain.audit's
    findings for a Linux one (and its machine), audit_pe's for a Windows one. Empty when there is nothing."""
    if platform.windows:
        return audit_pe(path, platform.machine)
    problems = [] if elf_machine(path) == platform.machine else [f"is not a binary for {platform.name}"]
    return problems + toolchain.audit(path)


__all__ = [
    "DEFAULT",
    "PLATFORMS",
    "PeImage",
    "Platform",
    "audit",
    "audit_pe",
    "buildable",
    "by_name",
    "elf_machine",
    "read_pe",
    "warm_up",
]
