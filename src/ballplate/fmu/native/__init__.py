"""The C side of the FMUs: the linux64 binary every ballplate FMU ships as binaries/linux64/MODEL.so.

pythonfmu's wrapper library (which runs the FMU's Python code) does not link libpython, so a host
not written in Python cannot load it. Our binary is a small loader in front of it: pyhost gives
the process a Python (the host's own, or one it finds and starts, pinned to that Python's home)
and makes the process exit safe, in three files that share `pyhost_internal.h` (`pyhost.h` is what
the rest sees): `pyhost.c` the entry path (the locks, which Python, the wrapper, the exit),
`pyhost_find.c` finding a Python of the host, `pyhost_start.c` the Python in the process and
starting one (the FMU's own runtime too); `fmi2.c` forwards every FMI 2.0 function to pythonfmu's
wrapper, `fmi3.c` every FMI 3.0 function pythonfmu3's implements (and answers the others itself),
each wrapper shipping beside the loader as MODEL.pythonfmu.so, and `wrapper.c` is what the two share
(the wrapper's functions looked up once). Both include the FMI standard's headers, kept in
`vendor/fmi/` (its README says from where), which declare every function they define. In the
self-contained kind, `runtime.c` starts the Python runtime the FMU carries (fmu/runtime.py),
compiled with that Python's headers. Every one of these files uses `pyhost_common.c` (and `.h`),
the leaf that uses none of them: the messages for the host's logger (`pyhost_put`, `pyhost_append`,
`pyhost_fail`) and the one way a table of symbols is looked up in a library, each missing one named
(`pyhost_lookup`). `compile_loader` builds it with the system C compiler.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

PYHOST_SOURCES = ("pyhost_common.c", "pyhost.c", "pyhost_find.c", "pyhost_start.c")
SOURCES = {2: (*PYHOST_SOURCES, "wrapper.c", "fmi2.c"), 3: (*PYHOST_SOURCES, "wrapper.c", "fmi3.c")}  # by FMI version
HEADERS = ("pyhost_common.h", "pyhost.h", "pyhost_internal.h", "wrapper.h", "fmi3_unsupported.h")
STANDARD_HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),  # in FMI_HEADERS
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
FLAGS = (
    "-std=c11",
    "-O2",
    "-Wall",
    "-Wextra",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-Wl,-z,nodelete",
    "-Wl,-z,defs",
)  # nodelete: a host's dlclose never unloads it (nor the wrapper)
LIBS = ("-ldl", "-lpthread")
WRAPPER_SUFFIX = ".pythonfmu.so"  # pythonfmu's wrapper beside the loader: MODEL.pythonfmu.so
ENVIRONMENT_VARIABLE = "BALLPLATE_PYTHON"  # the user's choice of Python (pyhost.c)
MIN_PYTHON = (3, 11)  # the FMUs' Python code needs this or newer (requires-python)
HERE = Path(__file__).resolve().parent
FMI_HEADERS = HERE / "vendor" / "fmi"  # the FMI standard's (STANDARD_HEADERS); the C hosts compile with -I it
# the build's interpreter as the loader records it: resolved, so that however it was named (a venv's
# bin/python, its python3.11, a console script's shebang) the same interpreter gives the same FMU
BUILD_PYTHON = os.path.realpath(sys.executable)
RUNTIME_SOURCE = "runtime.c"  # the self-contained kind's: starts the runtime the FMU carries


@dataclass(frozen=True)
class RuntimeSettings:
    """What the loader of a self-contained FMU is compiled with: where the runtime lies beside it
    (binaries/PLATFORM/FOLDER/), its libpython and zip file names, the oldest glibc it runs on, the
    include folder of its Python (for PyConfig's layout), and how many libraries of the runtime's
    libs/ it loads at most (runtime.MAX_LIBRARIES, the one place that number is written)."""

    folder: str
    libpython: str
    zip: str
    glibc: tuple[int, int]
    include: str
    max_libraries: int

    def defines(self) -> list[str]:
        return [
            f"-DPYHOST_RUNTIME={_c_string(self.folder)}",
            f"-DPYHOST_RUNTIME_LIB={_c_string(self.libpython)}",
            f"-DPYHOST_RUNTIME_ZIP={_c_string(self.zip)}",
            f"-DPYHOST_GLIBC_MAJOR={self.glibc[0]}",
            f"-DPYHOST_GLIBC_MINOR={self.glibc[1]}",
            f"-DPYHOST_MAX_LIBRARIES={self.max_libraries}",
            f"-I{self.include}",
        ]


class CompilerError(RuntimeError):
    """No C compiler, or the loader did not compile."""


def source_files(fmi: int) -> list[Path]:
    """The C sources and headers of the loader for FMI version `fmi` (either kind), the standard's
    included, in a fixed order."""
    return [
        *(HERE / name for name in (*HEADERS, *SOURCES[fmi], RUNTIME_SOURCE)),
        *(FMI_HEADERS / name for name in STANDARD_HEADERS[fmi]),
    ]


def find_compiler(environ: dict[str, str] | None = None) -> list[str]:
    """The C compiler command: $CC (may carry flags), else cc, else gcc on PATH."""
    env = os.environ if environ is None else environ
    path = env.get("PATH", "")
    tried = []
    if env.get("CC"):
        command = shlex.split(env["CC"])
        found = shutil.which(command[0], path=path)
        if found:
            return [found, *command[1:]]
        tried.append(f"CC={env['CC']} (not found)")
    for name in ("cc", "gcc"):
        found = shutil.which(name, path=path)
        if found:
            return [found]
        tried.append(f"{name} (not on PATH)")
    raise CompilerError(
        "no C compiler found to build the FMUs' linux64 loader (tried " + ", ".join(tried) + "). It lets hosts "
        "not written in Python load the FMUs; install gcc (Debian, Ubuntu: apt install gcc) or set CC."
    )


def _c_string(text: str) -> str:
    """text as a C string literal (octal escapes for anything but printable ASCII)."""
    out = []
    for byte in os.fsencode(text):
        ch = chr(byte)
        out.append(ch if 32 <= byte < 127 and ch not in '"\\?' else f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def defines(build_python: str) -> list[str]:
    """The compile-time settings of the loader: the build's interpreter, the oldest Python allowed,
    the variable that names the user's choice, the wrapper's file name."""
    if MIN_PYTHON[0] != 3:
        raise ValueError(f"MIN_PYTHON {MIN_PYTHON}: the loader knows Python 3 only")
    return [
        f"-DPYHOST_BUILD_PYTHON={_c_string(build_python)}",
        f"-DPYHOST_MIN_MINOR={MIN_PYTHON[1]}",
        f"-DPYHOST_ENV={_c_string(ENVIRONMENT_VARIABLE)}",
        f"-DPYHOST_WRAPPER_SUFFIX={_c_string(WRAPPER_SUFFIX)}",
    ]


def compile_loader(
    out: Path,
    fmi: int = 2,
    build_python: str = BUILD_PYTHON,
    compiler: list[str] | None = None,
    runtime: RuntimeSettings | None = None,
) -> Path:
    """Compile the loader of FMI version `fmi` into the shared library `out`: of the self-contained
    kind with `runtime`, else of the host-Python kind; CompilerError with the compiler's output if it
    fails."""
    if not sys.platform.startswith("linux"):
        raise CompilerError(f"the FMUs' linux64 loader can be built on Linux only (this is {sys.platform})")
    cc = compiler or find_compiler()
    sources = [*SOURCES[fmi], *((RUNTIME_SOURCE,) if runtime else ())]
    extra = runtime.defines() if runtime else []
    cmd = [*cc, *FLAGS, *defines(build_python), *extra, "-o", str(out), *(str(HERE / s) for s in sources), *LIBS]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or not out.is_file():
        raise CompilerError(f"compiling the FMUs' loader failed ({shlex.join(cmd)}):\n{proc.stderr.strip()}")
    return out
