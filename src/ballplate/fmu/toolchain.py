"""The C toolchain of the native FMUs: the model written in C (src/ballplate/cmodel/), compiled for an
explicit target, and the audit of what the compiled library needs of the system it is loaded on.

The default toolchain is the `ziglang` package's `zig cc` (clang with the C libraries of many
targets), always with an explicit target: `x86_64-linux-gnu.2.17` links against glibc 2.17's
symbols, so that the library loads wherever manylinux2014 wheels do. `BALLPLATE_CC` names a system
compiler instead (`BALLPLATE_CC=gcc`, may carry flags); it compiles for this machine only, and what
it links against is whatever this machine's C library has (the audit below tells).

The flags keep the C model's floating point the same as CPython's, bit for bit (cmodel/compat.h
mirrors CPython's float and complex operations, its math functions and its formatting):

- `-ffp-contract=off`: no fused multiply-add. The C standard lets a compiler fuse `a*b + c` into one
  fma (one rounding instead of two), and clang does by default wherever the target CPU has an fma
  instruction: aarch64 always, x86_64 when compiled for this very CPU (zig without -target).
  CPython's own float arithmetic never fuses: each operation is one Python-level opcode.
- `-fno-builtin`: every libm call stays a call to the C library, as CPython's calls are. Without it
  clang (and gcc alike) rewrite calls they know: `pow(x, 2.0)` becomes `x*x`, `pow(x, -1.0)` becomes
  `1.0/x`, `pow(2.0, x)` becomes `exp2(x)`, `exp2(n)` becomes `ldexp(1.0, n)`, and calls with constant
  arguments (`sin(0.7)`, `log(DBL_MAX/4)`) are evaluated at compile time by the compiler's own
  arithmetic. glibc's pow is not correctly rounded: pow(x, 2.0) != x*x for about 1 in 1200 random x
  in [-10, 10] (as do pow(x, -1.0) and 1.0/x, pow(2.0, x) and exp2(x)), so each rewrite changes bits
  that Python computes with the library call. Per-function flags (-fno-builtin-pow ...) would do as
  long as the list stays complete; the whole flag cannot miss one. compat.h uses `__builtin_fabs`
  and the like where a builtin is exact.
- `-g0`: no debug information, which zig cc otherwise writes and which carries the build folder's
  paths: without it the same sources give other bytes in another folder.
- `-s` for a Windows target: no PDB (zig's linker writes one, and the DLL names it with a GUID that
  depends on the build folder; without it the same sources give the same DLL bytes in any folder).
- `-std=c11 -O2 -Wall -Wextra` (`-Werror` on request: the tests ask for it; a user's newer compiler
  with new warnings still builds), `-fPIC`, `-fvisibility=hidden` for an FMU (only the FMI functions
  it marks are exported), `-lm`.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import platform
import shlex
import shutil
import struct
import subprocess
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

ENVIRONMENT_VARIABLE = "BALLPLATE_CC"  # a system C compiler instead of zig cc (may carry flags)
OBJECT_CACHE_VARIABLE = "BALLPLATE_OBJECT_CACHE"  # where the compiled objects are kept (object_cache())
LINUX_X86_64 = "x86_64-linux-gnu.2.17"  # zig's target for linux64 binaries: glibc 2.17 (manylinux2014)
MAX_GLIBC = (2, 17)  # the newest glibc symbol version a linux binary may need (manylinux2014)
ALLOWED_LIBRARIES = frozenset({"libc.so.6", "libm.so.6"})  # what a native FMU's binary may link
FLAGS = ("-std=c11", "-O2", "-g0", "-Wall", "-Wextra", "-ffp-contract=off", "-fno-builtin")  # see the docstring
LIBS = ("-lm",)
CMODEL = Path(__file__).resolve().parents[1] / "cmodel"  # the C model's sources (package data)


class ToolchainError(RuntimeError):
    """No C toolchain, a target it cannot build for, or a source that did not compile."""


@dataclass(frozen=True)
class Toolchain:
    """A C compiler driver: `command` runs it (before any flag); `zig` says whether it is zig cc,
    which takes `-target`; a system compiler builds for this machine only."""

    command: tuple[str, ...]
    zig: bool
    home: str | None = None  # zig's folder (the ziglang package): where zig cc runs, see compile_c

    def target_flags(self, target: str) -> list[str]:
        """The flags that select `target`: zig's -target; none for a system compiler, which must be
        asked for this machine's architecture and OS (ToolchainError otherwise)."""
        if self.zig:
            return ["-target", target]
        arch, _, rest = target.partition("-")
        machine = {"amd64": "x86_64", "arm64": "aarch64"}.get(platform.machine().lower(), platform.machine().lower())
        if arch != machine or not rest.startswith(sys.platform.rstrip("0123456789")):
            raise ToolchainError(
                f"{ENVIRONMENT_VARIABLE}={shlex.join(self.command)} builds for this machine ({machine}, "
                f"{sys.platform}) only, not for {target}; unset it to use zig cc (the ziglang package)"
            )
        return []


def find_toolchain(environ: Mapping[str, str] | None = None) -> Toolchain:
    """The C toolchain: $BALLPLATE_CC if set (looked up on PATH), else zig cc of the installed
    ziglang package; ToolchainError with one line saying what to install if there is none."""
    env = os.environ if environ is None else environ
    if env.get(ENVIRONMENT_VARIABLE):
        command = shlex.split(env[ENVIRONMENT_VARIABLE])
        found = shutil.which(command[0], path=env.get("PATH", os.defpath))
        if not found:
            raise ToolchainError(f"{ENVIRONMENT_VARIABLE}={env[ENVIRONMENT_VARIABLE]}: {command[0]} is not on PATH")
        return Toolchain((found, *command[1:]), zig=False)
    spec = importlib.util.find_spec("ziglang")
    if spec is None or spec.origin is None:
        raise ToolchainError(
            "no C toolchain for the native FMUs: install the ziglang package (pip install ziglang) "
            f"or set {ENVIRONMENT_VARIABLE} to a C compiler"
        )
    home = Path(spec.origin).resolve().parent
    zig = home / ("zig.exe" if sys.platform == "win32" else "zig")
    if zig.is_file():
        return Toolchain((str(zig), "cc"), zig=True, home=str(home))
    return Toolchain((sys.executable, "-m", "ziglang", "cc"), zig=True, home=str(home))


def zig_cache() -> Path:
    """zig's global cache folder ($ZIG_GLOBAL_CACHE_DIR, else $XDG_CACHE_HOME/zig, else ~/.cache/zig)."""
    if os.environ.get("ZIG_GLOBAL_CACHE_DIR"):
        return Path(os.environ["ZIG_GLOBAL_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "zig"


def mingw_cached(tc: Toolchain) -> bool:
    """Whether zig has built its MinGW C library on this machine (its first link for Windows does, for
    minutes); True for a system compiler, which never builds one."""
    return not tc.zig or any(zig_cache().glob("o/*/libmingw32.lib"))


def compile_c(
    sources: Iterable[str | os.PathLike],
    out: str | os.PathLike,
    *,
    target: str = LINUX_X86_64,
    shared: bool = True,
    defines: Iterable[str] = (),
    include_dirs: Iterable[str | os.PathLike] = (),
    visibility_hidden: bool = True,
    warnings_as_errors: bool = False,
    toolchain: Toolchain | None = None,
    libs: Iterable[str] = (),
    object_cache: str | os.PathLike | None = None,
) -> Path:
    """Compile and link the C `sources` into `out` (a shared library, else an executable) for
    `target` with the fixed FLAGS; `defines` are NAME or NAME=VALUE (-D), `include_dirs` -I, `libs`
    more libraries to link after libm (-ldl, for a host). With `object_cache` (a folder), each source
    is compiled to an object there, named by a digest of everything it is compiled from (the command,
    the source, every header of the include folders), and an object already there is linked as it is:
    the FMI versions, platforms' repeated builds and build folders share their model files' objects.
    The path of `out`; ToolchainError with the command and the compiler's output if it fails."""
    tc = toolchain or find_toolchain()
    out = Path(os.path.abspath(out))  # absolute: zig cc runs in its own folder (below)
    cmd = [*tc.command, *tc.target_flags(target), *FLAGS]
    cmd += ["-Werror"] if warnings_as_errors else []
    cmd += ["-shared", "-fPIC"] if shared else []
    cmd += ["-fvisibility=hidden"] if visibility_hidden else []
    cmd += ["-s"] if tc.zig and "windows" in target else []  # no PDB: its GUID in the DLL depends on the folder
    include_dirs = [os.path.abspath(d) for d in include_dirs]
    cmd += [f"-D{d}" for d in defines] + [f"-I{d}" for d in include_dirs]
    inputs = [os.path.abspath(s) for s in sources]
    if object_cache is not None:
        cache = Path(os.path.abspath(object_cache))
        inputs = [_cached_object(cmd, source, include_dirs, cache, tc.home) for source in inputs]
    _run([*cmd, "-o", str(out), *inputs, *LIBS, *libs], out, tc.home)
    return out


def _run(cmd: list[str], out: Path, cwd: str | None = None) -> None:
    """Run the compiler; zig cc in its own folder (`cwd`): zig names its C libraries' sources relative to
    the working folder when they lie under it, and the name is part of the cache key of the C library
    it builds, so that a build started in its venv's parent (as .ci/run's are) built zig's MinGW C
    library again (minutes) for what another folder had built."""
    try:
        # 30 min: zig's first Windows link builds its MinGW C library, and another build waits for it
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, cwd=cwd)
    except OSError as exc:
        raise ToolchainError(f"cannot run the C compiler {cmd[0]}: {exc}") from exc
    if proc.returncode != 0 or not out.is_file():
        raise ToolchainError(f"compiling failed ({shlex.join(cmd)}):\n{(proc.stderr or proc.stdout).strip()}")


def _cached_object(
    cmd: list[str], source: str, include_dirs: Iterable[str | os.PathLike], cache: Path, cwd: str | None
) -> str:
    """The object of `source` compiled by `cmd` (without -o), from the cache or compiled into it."""
    flags = [c for c in cmd[1:] if not c.startswith("-I")]  # the folders by their headers, not their paths
    h = hashlib.sha256("\0".join([*flags, Path(source).name]).encode())
    h.update(Path(source).read_bytes())
    for folder in include_dirs:
        for header in sorted(Path(folder).glob("*.h")):
            h.update(header.name.encode() + b"\0" + header.read_bytes())
    obj = cache / f"{h.hexdigest()[:32]}.o"
    if not obj.is_file():
        cache.mkdir(parents=True, exist_ok=True)
        partial = cache / f"{obj.stem}.{os.getpid()}.tmp.o"  # renamed into place when whole
        _run([*cmd, "-c", "-o", str(partial), source], partial, cwd)
        os.replace(partial, obj)
    return str(obj)


def object_cache() -> Path:
    """Where the native build keeps its compiled objects: $BALLPLATE_OBJECT_CACHE, else
    $XDG_CACHE_HOME/ballplate/objects (~/.cache/ballplate/objects). Safe to delete at any time."""
    if os.environ.get(OBJECT_CACHE_VARIABLE):
        return Path(os.environ[OBJECT_CACHE_VARIABLE])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ballplate" / "objects"


@dataclass(frozen=True)
class ElfNeeds:
    """What an ELF shared object or executable needs of the system that loads it: its DT_NEEDED
    libraries in order, the symbol versions it needs of each (`versions`: library -> versions, e.g.
    'libm.so.6' -> ('GLIBC_2.2.5',)), and the undefined symbols that need a version (symbol ->
    version)."""

    needed: tuple[str, ...]
    versions: dict[str, tuple[str, ...]] = field(default_factory=dict)
    symbols: dict[str, str] = field(default_factory=dict)

    def glibc_versions(self) -> list[tuple[int, ...]]:
        """The GLIBC_x.y[.z] versions needed, as sorted tuples of ints."""
        found = {v for vs in self.versions.values() for v in vs if v.startswith("GLIBC_")}
        return sorted(tuple(int(p) for p in v[len("GLIBC_") :].split(".")) for v in found)


_SHT_DYNSYM, _SHT_DYNAMIC, _SHT_VERNEED, _SHT_VERSYM = 11, 6, 0x6FFFFFFE, 0x6FFFFFFF
_DT_NEEDED = 1


def _elf(path: str | os.PathLike) -> tuple[bytes, bool, str, list[tuple]]:
    """The bytes of the ELF file at `path`, whether it is 64-bit, its byte order for struct, and its
    section headers (name type flags addr offset size link info align entsize); ValueError if it
    is no ELF file."""
    data = Path(path).read_bytes()
    if data[:4] != b"\x7fELF" or data[4] not in (1, 2) or data[5] not in (1, 2):
        raise ValueError(f"{path}: not an ELF file")
    wide, end = data[4] == 2, "<" if data[5] == 1 else ">"
    if wide:
        shoff, shentsize, shnum = struct.unpack_from(end + "Q10xHH", data, 0x28)
        section = struct.Struct(end + "IIQQQQIIQQ")
    else:
        shoff, shentsize, shnum = struct.unpack_from(end + "I10xHH", data, 0x20)
        section = struct.Struct(end + "IIIIIIIIII")
    return data, wide, end, [section.unpack_from(data, shoff + i * shentsize) for i in range(shnum)]


def elf_sections(path: str | os.PathLike) -> dict[str, int]:
    """The sections of the ELF file at `path`: name -> size in bytes (in the file's order)."""
    data, _, end, sections = _elf(path)
    shstrndx = struct.unpack_from(end + "H", data, 0x3E if data[4] == 2 else 0x32)[0]
    names = sections[shstrndx]
    strtab = data[names[4] : names[4] + names[5]]
    return {strtab[s[0] : strtab.index(b"\0", s[0])].decode(): s[5] for s in sections[1:]}


def elf_needs(path: str | os.PathLike) -> ElfNeeds:
    """Read what the ELF file at `path` needs (ElfNeeds) from its section headers, .dynamic,
    .gnu.version_r, .dynsym and .gnu.version, in pure Python (no binutils); ValueError if it is no
    ELF file."""
    data, wide, end, sections = _elf(path)

    def body(s):  # a section's bytes
        return data[s[4] : s[4] + s[5]]

    def text(s, offset):  # a NUL-terminated string of the string table that section s links
        strtab = body(sections[s[6]])
        return strtab[offset : strtab.index(b"\0", offset)].decode()

    needed: list[str] = []
    names: dict[int, tuple[str, str]] = {}  # version index -> (library, version name)
    for s in sections:
        if s[1] == _SHT_DYNAMIC:
            entry = struct.Struct(end + ("qQ" if wide else "iI"))
            for i in range(s[5] // entry.size):
                tag, value = entry.unpack_from(body(s), i * entry.size)
                if tag == _DT_NEEDED:
                    needed.append(text(s, value))
        elif s[1] == _SHT_VERNEED:
            names.update(_verneed(body(s), end, lambda off, s=s: text(s, off)))
    versions: dict[str, list[str]] = {}
    for lib, version in names.values():
        versions.setdefault(lib, []).append(version)
    symbols = _versioned_symbols(sections, body, text, names, end, wide)
    return ElfNeeds(tuple(needed), {k: tuple(sorted(v)) for k, v in versions.items()}, symbols)


def _verneed(blob: bytes, end: str, text) -> dict[int, tuple[str, str]]:
    """The entries of a .gnu.version_r section: version index -> (library, version name)."""
    found, offset = {}, 0
    while True:
        _, count, file_name, aux, following = struct.unpack_from(end + "HHIII", blob, offset)
        at = offset + aux
        for _ in range(count):
            _, _, other, name, next_aux = struct.unpack_from(end + "IHHII", blob, at)
            found[other] = (text(file_name), text(name))
            at += next_aux
        if not following:
            return found
        offset += following


def _versioned_symbols(sections, body, text, names, end, wide) -> dict[str, str]:
    """The undefined dynamic symbols that need a version of another library: symbol -> version."""
    dynsym = next((s for s in sections if s[1] == _SHT_DYNSYM), None)
    versym = next((s for s in sections if s[1] == _SHT_VERSYM), None)
    if dynsym is None or versym is None:
        return {}
    entry = struct.Struct(end + ("IBBHQQ" if wide else "IIIBBH"))
    indices = struct.unpack_from(end + f"{versym[5] // 2}H", body(versym))
    found = {}
    for i in range(dynsym[5] // entry.size):
        fields = entry.unpack_from(body(dynsym), i * entry.size)
        name, shndx = fields[0], fields[3] if wide else fields[5]
        index = indices[i] & 0x7FFF if i < len(indices) else 0
        if shndx == 0 and index in names:  # undefined here, defined in a library at a version
            found[text(dynsym, name)] = names[index][1]
    return found


def audit(
    path: str | os.PathLike, max_glibc: tuple[int, ...] = MAX_GLIBC, allowed: Iterable[str] = ALLOWED_LIBRARIES
) -> list[str]:
    """What keeps the ELF binary at `path` from loading on every Linux with glibc `max_glibc` or newer
    (manylinux2014's rule for 2.17): a needed library not in `allowed`, a symbol version newer than
    `max_glibc` (named with the symbols that need it). Empty when there is nothing."""
    needs, allowed = elf_needs(path), set(allowed)
    problems = [f"needs {lib}, not one of {', '.join(sorted(allowed))}" for lib in needs.needed if lib not in allowed]
    for version in needs.glibc_versions():
        if version > tuple(max_glibc):
            name = "GLIBC_" + ".".join(map(str, version))
            users = sorted(s for s, v in needs.symbols.items() if v == name)
            problems.append(f"needs {name} (newer than {'.'.join(map(str, max_glibc))}): {', '.join(users)}")
    return problems
