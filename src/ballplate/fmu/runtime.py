"""The Python runtime a self-contained FMU carries (linux64), made from the build's interpreter.

In `binaries/PLATFORM/python/` beside the loader:
- `libpython3.X.so.1.0`, the build interpreter's, stripped;
- `python3X.zip`: the standard-library modules the FMUs import, and no others, as bytecode
  (found by running each staged FMU through its lifecycle in the build's interpreter without
  site-packages: `exercise.py`);
- `lib-dynload/`: the extension modules among them, stripped;
- `libs/`: the shared libraries those need that are not part of glibc (libffi for _ctypes, say);
- `modules.txt`: the modules' names, which the FMU imports when it starts, so that a host that
  deletes another FMU's unpacked folder takes nothing from this one that it still needs.

The loader starts it isolated and homed there (native/runtime.c). The oldest glibc it runs on is the
newest symbol version any of these binaries (and the loader and wrapper) asks for.
"""

from __future__ import annotations

import json
import py_compile
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from . import native

FOLDER = "python"  # binaries/PLATFORM/FOLDER/
MODULE_LIST = "modules.txt"
# part of glibc on every system (the extension modules may need them; they are never shipped)
GLIBC_LIBRARIES = frozenset(
    {
        "libc.so.6",
        "libm.so.6",
        "libpthread.so.0",
        "libdl.so.2",
        "librt.so.1",
        "libutil.so.1",
        "ld-linux-x86-64.so.2",
        "libresolv.so.2",
    }
)
_EXERCISE = Path(__file__).with_name("exercise.py")
# the loader loads at most this many from libs/: compiled into it (native.RuntimeSettings,
# -DPYHOST_MAX_LIBRARIES; native/pyhost_start.c), and a runtime that needs more is refused here
MAX_LIBRARIES = 32


class RuntimeBuildError(RuntimeError):
    """The runtime cannot be made (no shared libpython, a module from outside the standard library, ...)."""


@dataclass(frozen=True)
class Interpreter:
    """The build's Python as a runtime is made from it."""

    version: tuple[int, int]
    libpython: Path | None  # its shared library, None if it has none
    stdlib: Path
    dynload: Path
    include: Path

    @property
    def zip_name(self) -> str:
        return f"python{self.version[0]}{self.version[1]}.zip"


def build_interpreter() -> Interpreter:
    """The running interpreter (the build's), with its shared libpython if it has one."""
    var = sysconfig.get_config_var
    lib = None
    if var("Py_ENABLE_SHARED") and var("INSTSONAME") and var("LIBDIR"):
        candidate = Path(var("LIBDIR")) / var("INSTSONAME")
        lib = candidate if candidate.is_file() else None
    return Interpreter(
        sys.version_info[:2],
        lib,
        Path(sysconfig.get_paths()["stdlib"]),
        Path(var("DESTSHARED")),
        Path(sysconfig.get_paths()["include"]),
    )


def why_not_self_contained(interp: Interpreter | None = None) -> str | None:
    """Why a self-contained FMU cannot be made with this interpreter and tools; None if it can."""
    interp = interp or build_interpreter()
    v = "{}.{}".format(*interp.version)
    if interp.libpython is None:
        return (
            f"the build's Python {v} ({sys.executable}) has no shared libpython; rebuild it with "
            f"--enable-shared (pyenv: PYTHON_CONFIGURE_OPTS=--enable-shared pyenv install {v}) or build with "
            "a Python that has one"
        )
    if not (interp.include / "Python.h").is_file():
        return f"the build's Python {v} has no C headers ({interp.include}/Python.h); install its -dev package"
    missing = [tool for tool in ("strip", "readelf") if shutil.which(tool) is None]
    if missing:
        return f"{' and '.join(missing)} not found (binutils; Debian, Ubuntu: apt install binutils)"
    return None


def imported_modules(resources: Path, module: str, python: str = sys.executable) -> dict[str, str | None]:
    """Module name -> file of every module a staged FMU imports through its lifecycle (None: built in
    or frozen), run in `python` without site-packages. RuntimeBuildError if it fails there."""
    proc = subprocess.run(
        [python, "-I", "-S", str(_EXERCISE), str(resources), module],
        capture_output=True,
        text=True,
        cwd=tempfile.gettempdir(),
    )
    if proc.returncode != 0 or not proc.stdout.strip():
        lines = proc.stderr.strip().splitlines()
        raise RuntimeBuildError(
            f"the FMU's code does not run on the standard library alone ({module}): "
            + (lines[-1] if lines else f"exit code {proc.returncode}")
        )
    return json.loads(proc.stdout.splitlines()[-1])


def standard_library(
    modules: dict[str, str | None], interp: Interpreter, resources: Path
) -> tuple[dict[str, Path], dict[str, Path]]:
    """Of an FMU's modules: the pure standard-library ones and the extension modules (name -> file).
    RuntimeBuildError naming any module from elsewhere but the FMU's own `resources`."""
    pure, extensions, foreign = {}, {}, []
    for name, origin in sorted(modules.items()):
        if origin is None:
            continue
        path = Path(origin).resolve()
        if path.is_relative_to(resources.resolve()):
            continue
        inside = (
            path.is_relative_to(interp.dynload.resolve()) or path.is_relative_to(interp.stdlib.resolve())
        ) and "site-packages" not in path.parts
        if not inside:
            foreign.append(f"{name} ({origin})")
        elif path.suffix == ".so":
            extensions[name] = path
        elif path.suffix == ".py":
            pure[name] = path
        else:
            raise RuntimeBuildError(f"standard-library module {name} has no source ({origin}): cannot bundle it")
    if foreign:
        raise RuntimeBuildError(
            "the FMU imports modules from outside the standard library and its own files: " + ", ".join(foreign)
        )
    return pure, extensions


def _tool(*command: str) -> str:
    """A binutils command's output; RuntimeBuildError if it fails."""
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeBuildError(f"{' '.join(command)} failed: {proc.stderr.strip()[-300:]}")
    return proc.stdout


def _needed(binary: Path) -> list[str]:
    return re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", _tool("readelf", "-d", str(binary)))


def versions_needed(binaries: list[Path], prefix: str) -> tuple[int, ...] | None:
    """The newest PREFIX_x.y[.z] symbol version (GLIBC, GLIBCXX) any of the binaries asks for; None if none."""
    newest = None
    for binary in binaries:
        for found in re.findall(rf"\b{prefix}_(\d+(?:\.\d+)+)\b", _tool("readelf", "-V", "--wide", str(binary))):
            version = tuple(int(x) for x in found.split("."))
            newest = version if newest is None else max(newest, version)
    return newest


def glibc_needed(binaries: list[Path]) -> tuple[int, int]:
    """The newest GLIBC_x.y symbol version any of the binaries asks for."""
    return (versions_needed(binaries, "GLIBC") or (2, 2))[:2]


def _resolve_library(extension: Path, soname: str) -> Path:
    out = subprocess.run(["ldd", str(extension)], capture_output=True, text=True).stdout
    found = re.search(rf"^\s*{re.escape(soname)} => (\S+)", out, re.M)
    if not found or not Path(found.group(1)).is_file():
        raise RuntimeBuildError(f"{extension.name} needs {soname}, which is not found on the build system")
    return Path(found.group(1)).resolve()


def _strip(source: Path, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    _tool("strip", "--strip-unneeded", "-o", str(target), str(source))


def _write_zip(pure: dict[str, Path], interp: Interpreter, target: Path) -> None:
    """The modules as bytecode (unchecked hashes: no dependence on file times), stored uncompressed
    (the FMU's own zip compresses them; zipimport then needs no zlib)."""
    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(target, "w", zipfile.ZIP_STORED) as z:
        for _name, source in sorted(pure.items()):
            relative = source.relative_to(interp.stdlib).with_suffix(".pyc")
            pyc = Path(tmp) / "m.pyc"
            py_compile.compile(
                str(source),
                cfile=str(pyc),
                dfile=source.relative_to(interp.stdlib).as_posix(),
                doraise=True,
                optimize=0,
                invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH,
            )
            info = zipfile.ZipInfo(relative.as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            z.writestr(info, pyc.read_bytes())


def assemble(
    pure: dict[str, Path], extensions: dict[str, Path], folder: Path, interp: Interpreter | None = None
) -> list[Path]:
    """Write the runtime of these modules (`standard_library`'s answer) into `folder`; return its binaries."""
    interp = interp or build_interpreter()
    if interp.libpython is None:
        raise RuntimeBuildError(why_not_self_contained(interp))
    folder.mkdir(parents=True, exist_ok=True)
    binaries = [folder / interp.libpython.name]
    _strip(interp.libpython, binaries[0])
    sources = {binaries[0]: interp.libpython}
    for ext in extensions.values():
        target = folder / "lib-dynload" / ext.name
        _strip(ext, target)
        binaries.append(target)
        sources[target] = ext
    todo = list(binaries)
    while todo:  # the libraries they need beyond glibc, and the ones those need
        binary = todo.pop()
        for soname in _needed(binary):
            if soname in GLIBC_LIBRARIES or soname.startswith("libpython"):
                continue
            library = folder / "libs" / soname
            if not library.exists():
                found = _resolve_library(sources[binary], soname)
                _strip(found, library)
                sources[library] = found
                binaries.append(library)
                todo.append(library)
    if len(list((folder / "libs").glob("*"))) > MAX_LIBRARIES:
        raise RuntimeBuildError(
            f"the runtime needs more than {MAX_LIBRARIES} libraries beyond glibc (the loader's limit)"
        )
    _write_zip(pure, interp, folder / interp.zip_name)
    (folder / MODULE_LIST).write_text("".join(f"{name}\n" for name in sorted({*pure, *extensions})))
    return binaries


def dependencies(
    platform: str, wrapper: str, glibc: tuple[int, int] | None, glibcxx: tuple[int, ...] | None = None
) -> str:
    """documentation/externalDependencies.txt: what an FMU needs on the host (binaries/PLATFORM; the
    wrapper pythonfmu or pythonfmu3); glibc None for the host-Python kind."""
    if glibc is None:
        return (
            f"This FMU runs its model in a Python of the host: it needs x86_64 Linux with a Python "
            f"{native.MIN_PYTHON[0]}.{native.MIN_PYTHON[1]} or newer that has a shared libpython (no packages). "
            f"A host written in Python runs it in its own interpreter; any other host gets the one named by "
            f"${native.ENVIRONMENT_VARIABLE}, else the interpreter it was built with, else python3 on PATH, "
            f"/usr/local/bin/python3 or /usr/bin/python3.\nBinaries: binaries/{platform} only.\n"
        )
    cxx = (
        (
            f" and libstdc++ with GLIBCXX_{'.'.join(map(str, glibcxx))} or newer (the C++ runtime of GCC; "
            f"{wrapper}'s wrapper is C++)"
        )
        if glibcxx
        else ""
    )
    return (
        f"This FMU is self-contained: it needs x86_64 Linux with glibc {glibc[0]}.{glibc[1]} or newer{cxx}, and "
        f"nothing else: no Python. It carries its Python {sys.version_info[0]}.{sys.version_info[1]} runtime "
        f"(binaries/"
        f"{platform}/{FOLDER}/: libpython, the standard-library modules it imports, "
        f"their extension modules and libraries). A host written in Python 3.11 or newer runs it in its own "
        f"interpreter instead (no packages needed); ${native.ENVIRONMENT_VARIABLE} names another Python to use.\n"
        f"Binaries: binaries/{platform} only.\n"
    )
