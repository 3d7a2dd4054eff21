"""Building the FMUs: pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) FMUs whose Python code is private to
each, behind a binary any host loads.

Two kinds, the same otherwise:
- self-contained (the default): the FMU carries its Python runtime (`binaries/PLATFORM/python/`,
  fmu/runtime.py) and needs nothing on the host beyond x86_64 Linux with the glibc the build
  records (`documentation/externalDependencies.txt`; needsExecutionTool="false");
- host-Python (`host_python=True`, or when the build's Python has no shared libpython): the FMU runs
  in a Python 3.11+ of the host (needsExecutionTool="true").

What an FMU carries (PLATFORM: linux64 for FMI 2.0, x86_64-linux for 3.0; Linux binaries only, the
only ones we run):
- `binaries/PLATFORM/MODEL.so`: our loader (`fmu/native`), which gives a host not written in Python
  a Python and forwards the FMI calls to the wrapper of pythonfmu or pythonfmu3,
  `binaries/PLATFORM/MODEL.pythonfmu.so`; in the self-contained kind `binaries/PLATFORM/python/`;
- `resources/ballplate_DIGEST/`: the FMU's private copy of what runs inside it: ballplate's
  `__init__`, `model/`, the FMU base (`fmu/` without this module; of the dialects, the FMU's
  own), the FMU's adapter script (`fmu/adapters/`) and the Python runtime of pythonfmu or
  pythonfmu3 (`fmu/_pythonfmu/` or `fmu/_pythonfmu3/`, the version of the wrapper);
- `resources/MODEL_DIGEST.py`, the module the wrapper imports (named in `resources/slavemodule.txt`):
  it composes the FMU's class from its adapter and the dialect of its standard (fmi2.py, fmi3.py);
- `resources/build_digest.txt`: the digest.

DIGEST is the start of the build digest, a SHA-256 of everything that decides what goes into the
FMU (the files above, the pythonfmu version, the loader's sources and settings, the build's Python,
this module). Named after it, an FMU's code never mixes with the host's `ballplate`, with another
FMU's, or with another build's, whatever was imported first; instances of one FMU share it. An
FMU is rebuilt only when its digest changed.

We write the FMU ourselves rather than with pythonfmu's builder, which bundles the script, the
package and pythonfmu under their own names. The model description is pythonfmu's (`to_xml` of
the FMU class) as the dialect completes it.

The adapter scripts live in the top-level fmu_src/ of the source tree and are installed with the
package as `ballplate.fmu.adapters`, so building works from an installed wheel; in a checkout
(`PYTHONPATH=src`, or installed editable), the stub package src/ballplate/fmu/adapters/ puts
fmu_src/ on its path, so building works there too.
"""

from __future__ import annotations

import hashlib
import importlib
import logging
import shutil
import sys
import tempfile
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import tostring

from . import native
from . import runtime as runtime_module

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # ballplate/
DEFAULT_DEST = Path("build")
# model identifier -> adapter script
FMUS = {"BallPlatePlant": "ballplate_plant.py", "TimeStateController": "timestate_controller.py"}
DIGEST_NAME = "resources/build_digest.txt"
NAME_DIGITS = 16  # hex digits of the digest in the private names
MAX_FMU_BYTES = 4_000_000  # the FMI cross-check rules' limit (and FMPy's validator's)
DEPENDENCIES_NAME = "documentation/externalDependencies.txt"
_COMMON_FMU_MODULES = ("__init__.py", "slave.py", "protocol.py", "variables.py", "state.py", "units.py", "structure.py")

# The module the wrapper imports. pythonfmu 0.7.0 runs its code again at every instantiation, in the
# module's namespace, and takes the class whose ancestors reach Fmi2Slave deepest; pythonfmu3 finds
# the class by a line `class NAME(... Fmi3Slave ...):` and imports the module once.
# Run first in the module the wrapper imports. In a process whose Python is a ballplate FMU's own
# runtime (the loader marks it: -X ballplate_runtime=HOME), this FMU's runtime is put on sys.path too
# when another FMU's runs (another build's may hold other modules; of another Python version it is
# not used), and the standard-library modules this FMU uses are imported now: a host may delete the
# other FMU's folder while this one goes on. In any other process (a Python host) it does nothing.
_BOOT = """import os as _os
import sys as _sys

if _sys._xoptions.get("ballplate_runtime"):
    _runtime = _os.path.realpath(_os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "..", "binaries",
                                               "{platform}", "{folder}"))
    _zip = _os.path.join(_runtime, "python%d%d.zip" % _sys.version_info[:2])
    if _os.path.isfile(_zip) and _runtime != _os.path.realpath(_sys._xoptions["ballplate_runtime"]):
        _sys.path += [p for p in (_zip, _os.path.join(_runtime, "lib-dynload")) if p not in _sys.path]
    try:
        with open(_os.path.join(_runtime, "{modules}")) as _f:
            _names = _f.read().split()
    except OSError:
        _names = []
    for _name in _names:
        try:
            __import__(_name)
        except Exception:
            pass
"""
_ENTRY_FMI2 = '''"""The module pythonfmu imports for {model}: its FMI 2.0 class, from this FMU's private package."""
{boot}
from {package}.fmu.adapters.{adapter} import {model} as _Adapter
from {package}.fmu.fmi2 import Fmi2Dialect


class {model}(_Adapter, Fmi2Dialect):
    """{model} as an FMI 2.0 co-simulation FMU: its adapter on pythonfmu's Fmi2Slave."""


# pythonfmu 0.7.0's findClass runs this code at every instantiation and then releases a reference
# to this module's namespace that it never took (Py_DECREF of PyModule_GetDict's borrowed result):
# take one back each time, or the namespace is freed after a few instantiations.
globals().setdefault("_references_for_pythonfmu", []).append(globals())
'''
_ENTRY_FMI3 = '''"""The module pythonfmu3 imports for {model}: its FMI 3.0 class, from this FMU's private package."""
{boot}
from {package}.fmu.adapters.{adapter} import {model} as _Adapter
from {package}.fmu.fmi3 import Fmi3Dialect as Fmi3Slave  # pythonfmu3 finds the class by this name in its bases


class {model}(_Adapter, Fmi3Slave):
    """{model} as an FMI 3.0 co-simulation FMU: its adapter on pythonfmu3's Fmi3Slave."""
'''


@dataclass(frozen=True)
class Standard:
    """What an FMU of one FMI version is built from and where its files go."""

    version: int
    dialect: str  # module of ballplate.fmu: fmi2, fmi3
    adapter_base: str  # its class the FMU class is composed with
    runtime: str  # pythonfmu's package: pythonfmu, pythonfmu3
    platform: str  # binaries/PLATFORM/ of the wrapper in the runtime's package and of our loader
    entry: str  # the module the wrapper imports (a template)
    folder: str  # where it builds by default, under build/

    def module(self):
        return importlib.import_module(f"ballplate.fmu.{self.dialect}")


STANDARDS = {
    2: Standard(2, "fmi2", "Fmi2Dialect", "pythonfmu", "linux64", _ENTRY_FMI2, ""),
    3: Standard(3, "fmi3", "Fmi3Dialect", "pythonfmu3", "x86_64-linux", _ENTRY_FMI3, "fmi3"),
}


class BuildError(RuntimeError):
    """An FMU could not be built (no C compiler, the loader did not compile, ...)."""


def bundled_files(fmi: int = 2) -> list[Path]:
    """The package files every FMU of FMI version `fmi` carries besides its adapter script and the
    pythonfmu runtime (absolute paths), in a fixed order."""
    files = [PACKAGE_DIR / "__init__.py", *sorted((PACKAGE_DIR / "model").glob("*.py"))]
    files += [PACKAGE_DIR / "fmu" / name for name in (*_COMMON_FMU_MODULES, f"{STANDARDS[fmi].dialect}.py")]
    return files


def _runtime_dir(standard: Standard) -> Path:
    """The installed pythonfmu (or pythonfmu3) package folder."""
    return Path(importlib.import_module(standard.runtime).__file__).resolve().parent


def _runtime_version(standard: Standard) -> str:
    return importlib.import_module(standard.runtime).__version__


def adapter_script(model: str) -> Path:
    """The adapter script of a built-in FMU: the file `ballplate.fmu.adapters.NAME` imports, the first
    along the package's path (an installed wheel's folder; in a checkout, fmu_src/)."""
    folders = list(importlib.import_module("ballplate.fmu.adapters").__path__)
    for folder in folders:
        script = Path(folder) / FMUS[model]
        if script.is_file():
            return script
    raise FileNotFoundError(f"adapter script {FMUS[model]} of {model} not found in {', '.join(folders)}")


def source_digest(
    script: Path, build_python: str = native.BUILD_PYTHON, fmi: int = 2, host_python: bool = False
) -> str:
    """Digest of what decides an FMU: its standard and kind, its script, the bundled files, the
    pythonfmu runtime and its version, the loader's sources and settings, the Python recorded as the
    build's (and, for the self-contained kind, its version and libpython, which it carries), and the
    modules that build it."""
    standard = STANDARDS[fmi]
    runtime = _runtime_dir(standard)
    kind = (
        "host-python" if host_python else f"self-contained {sys.version} {runtime_module.build_interpreter().libpython}"
    )
    h = hashlib.sha256(f"FMI {fmi} {standard.runtime} {_runtime_version(standard)} {kind}".encode())
    parts = [
        (f"adapters/{script.name}", script),
        ("adapters/__init__.py", script.with_name("__init__.py")),
        *((p.relative_to(PACKAGE_DIR).as_posix(), p) for p in bundled_files(fmi)),
        *((f"_{standard.runtime}/{m}", runtime / m) for m in standard.module().RUNTIME_MODULES),
        *((f"native/{p.name}", p) for p in native.source_files(fmi)),
        ("build.py", Path(__file__)),
        ("runtime.py", Path(runtime_module.__file__)),
        ("exercise.py", runtime_module._EXERCISE),
    ]
    for name, path in parts:
        h.update(name.encode())
        h.update(path.read_bytes())
    h.update(" ".join([*native.FLAGS, *native.defines(build_python)]).encode())
    return h.hexdigest()


def private_names(model: str, digest: str) -> tuple[str, str]:
    """(the FMU's private package, the module pythonfmu imports) for a build digest."""
    return f"ballplate_{digest[:NAME_DIGITS]}", f"{model}_{digest[:NAME_DIGITS]}"


def _built_digest(fmu: Path) -> str | None:
    try:
        with zipfile.ZipFile(fmu) as z:
            return z.read(DIGEST_NAME).decode()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def default_dest(fmi: int = 2) -> Path:
    """Where `ballplate build` puts the FMUs of FMI version `fmi`: build/, build/fmi3/."""
    return DEFAULT_DEST / STANDARDS[fmi].folder


_LOG = logging.getLogger(__name__)  # "building ...": one line before a build, for the command line to show


class HostPythonWarning(UserWarning):
    """The build made host-Python FMUs because a self-contained one cannot be made here."""


def build_fmus(
    dest: Path | str | None = None,
    force: bool = False,
    quiet: bool = True,
    fmi: int = 2,
    host_python: bool | None = None,
) -> dict[str, Path]:
    """Build (or reuse up-to-date) BallPlatePlant.fmu and TimeStateController.fmu of FMI version `fmi`
    (2 or 3) into dest (default: `default_dest(fmi)`); return their paths.

    Self-contained FMUs with `host_python` False, host-Python ones with True; None (the default)
    keeps up-to-date host-Python FMUs and otherwise makes self-contained ones. Where this build
    cannot make self-contained FMUs it makes host-Python ones, with one HostPythonWarning saying why
    and how to fix it. Raises BuildError when the loader cannot be compiled (no C compiler, say), or
    an FMU would be over 4 MB. Before it builds, it logs one line saying what it builds (INFO, on the
    logger ballplate.fmu.build; the command line shows it on stderr); with quiet False it prints a line
    for each FMU built."""
    if fmi not in STANDARDS:
        raise BuildError(f"FMI version {fmi!r}: must be one of {sorted(STANDARDS)}")
    dest = Path(dest) if dest is not None else default_dest(fmi)
    if host_python is None:
        host_python = not force and all(
            _built_digest(dest / f"{m}.fmu") == source_digest(adapter_script(m), fmi=fmi, host_python=True)
            for m in FMUS
        )
    why = None if host_python else runtime_module.why_not_self_contained()
    host_python = host_python or why is not None
    dest.mkdir(parents=True, exist_ok=True)
    digests = {m: source_digest(adapter_script(m), fmi=fmi, host_python=host_python) for m in FMUS}
    stale = [m for m in FMUS if force or _built_digest(dest / f"{m}.fmu") != digests[m]]
    if stale:
        try:
            native.find_compiler()
        except native.CompilerError as exc:
            raise BuildError(str(exc)) from None
        if why:
            warnings.warn(
                f"building host-Python FMUs (they need a Python 3.11+ on the host), not self-contained ones: {why}",
                HostPythonWarning,
                stacklevel=2,
            )
        kind = "host-Python" if host_python else "self-contained"
        _LOG.info("building %s (%s, FMI %d.0) into %s", " and ".join(f"{m}.fmu" for m in stale), kind, fmi, dest)
    with tempfile.TemporaryDirectory(prefix="ballplate_build_") as tmp:
        for model in stale:
            fmu = dest / f"{model}.fmu"
            _build_one(
                STANDARDS[fmi], model, adapter_script(model), fmu, digests[model], Path(tmp) / model, host_python
            )
            if not quiet:
                print(
                    f"built {fmu} ({'host-Python' if host_python else 'self-contained'}, "
                    f"{fmu.stat().st_size / 1e6:.2f} MB)"
                )
    out = {m: dest / f"{m}.fmu" for m in FMUS}
    return out


def fmu_kind(fmu: Path | str) -> str:
    """Which kind a built FMU is: 'native' (the model in C, no Python in it: ballplate build --native), or
    a pythonfmu FMU that is 'self-contained' (it carries its Python runtime) or 'host-Python'."""
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
    if not any(n.startswith("resources/") for n in names):
        return "native"
    carries = any(f"/{runtime_module.FOLDER}/{runtime_module.MODULE_LIST}" in n for n in names)
    return "self-contained" if carries else "host-Python"


def fmu_class(model: str, fmi: int = 2) -> type:
    """The FMU class of a built-in FMU in the host package: its adapter and the dialect of FMI `fmi`,
    composed as the FMU's entry module composes them."""
    standard = STANDARDS[fmi]
    adapter = getattr(importlib.import_module(f"ballplate.fmu.adapters.{Path(FMUS[model]).stem}"), model)
    return type(model, (adapter, getattr(standard.module(), standard.adapter_base)), {})


def _stage(standard: Standard, model: str, script: Path, digest: str, folder: Path) -> Path:
    """The FMU's resources/ folder: the private package, the module the wrapper imports, its name."""
    package, entry = private_names(model, digest)
    res = folder / "resources"
    root = res / package
    runtime, runtime_copy = _runtime_dir(standard), root / "fmu" / f"_{standard.runtime}"
    copies = [(p, root / p.relative_to(PACKAGE_DIR)) for p in bundled_files(standard.version)]
    copies += [
        (script.with_name("__init__.py"), root / "fmu" / "adapters" / "__init__.py"),
        (script, root / "fmu" / "adapters" / script.name),
    ]
    copies += [(runtime / m, runtime_copy / m) for m in standard.module().RUNTIME_MODULES]
    for source, target in copies:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, target)
    (runtime_copy / "__init__.py").write_text(
        f'"""{standard.runtime} {_runtime_version(standard)}: its Python '
        f'runtime, as this FMU carries it (see ../{standard.dialect}.py)."""\n'
    )
    boot = _BOOT.format(platform=standard.platform, folder=runtime_module.FOLDER, modules=runtime_module.MODULE_LIST)
    (res / f"{entry}.py").write_text(
        standard.entry.format(model=model, package=package, adapter=script.stem, boot=boot)
    )
    (res / "slavemodule.txt").write_text(entry)
    (res / "build_digest.txt").write_text(digest)
    return res


def _model_description(standard: Standard, model: str, res: Path, host_python: bool) -> bytes:
    """The model description of the FMU class (instantiated once from the host package, as
    pythonfmu's builder does), as the dialect writes it with its capability flags (a host-Python FMU
    needs an execution tool: a Python)."""
    slave = fmu_class(model, standard.version)(instance_name="dummyInstance", resources=str(res))
    capabilities = {**standard.module().CAPABILITIES, "needsExecutionTool": host_python}
    return parseString(tostring(slave.to_xml(capabilities), "UTF-8")).toprettyxml(encoding="UTF-8")


def _build_one(
    standard: Standard, model: str, script: Path, fmu: Path, digest: str, folder: Path, host_python: bool
) -> None:
    res = _stage(standard, model, script, digest, folder)
    platform = folder / "binaries" / standard.platform
    wrapper = _runtime_dir(standard) / "resources" / "binaries" / standard.platform / "libpythonfmu-export.so"
    settings, glibc, glibcxx = None, None, None
    if not host_python:
        interp = runtime_module.build_interpreter()
        try:
            modules = runtime_module.imported_modules(res, private_names(model, digest)[1])
            pure, extensions = runtime_module.standard_library(modules, interp, res)
            binaries = runtime_module.assemble(pure, extensions, platform / runtime_module.FOLDER, interp)
            glibc = runtime_module.glibc_needed([*binaries, wrapper])
            glibcxx = runtime_module.versions_needed([wrapper], "GLIBCXX")
        except runtime_module.RuntimeBuildError as exc:
            raise BuildError(f"{model}: {exc}") from None
        settings = native.RuntimeSettings(
            runtime_module.FOLDER,
            interp.libpython.name,
            interp.zip_name,
            glibc,
            str(interp.include),
            runtime_module.MAX_LIBRARIES,
        )
    loader = folder / "loader.so"
    try:
        native.compile_loader(loader, standard.version, runtime=settings)
    except native.CompilerError as exc:
        raise BuildError(str(exc)) from None
    if glibc is not None:
        try:
            glibc = max(glibc, runtime_module.glibc_needed([loader]))
        except runtime_module.RuntimeBuildError as exc:
            raise BuildError(f"{model}: {exc}") from None
    built = fmu.parent / f"{fmu.stem}.tmp.fmu"  # renamed into place only when complete
    with zipfile.ZipFile(built, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as z:

        def add(name: str, data: bytes, executable: bool = False) -> None:  # fixed dates: the same bytes every build
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type, info.external_attr = zipfile.ZIP_DEFLATED, (0o755 if executable else 0o644) << 16
            z.writestr(info, data, compresslevel=9)

        add("modelDescription.xml", _model_description(standard, model, res, host_python))
        add(
            DEPENDENCIES_NAME, runtime_module.dependencies(standard.platform, standard.runtime, glibc, glibcxx).encode()
        )
        for path in sorted(res.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                add((Path("resources") / path.relative_to(res)).as_posix(), path.read_bytes())
        add(f"binaries/{standard.platform}/{model}.so", loader.read_bytes(), True)
        add(f"binaries/{standard.platform}/{model}{native.WRAPPER_SUFFIX}", wrapper.read_bytes(), True)
        for path in sorted(platform.rglob("*")):
            if path.is_file():
                add(
                    (Path("binaries") / standard.platform / path.relative_to(platform)).as_posix(),
                    path.read_bytes(),
                    path.suffix != ".txt" and path.suffix != ".zip",
                )
    size = built.stat().st_size
    if size > MAX_FMU_BYTES:
        built.unlink()
        raise BuildError(
            f"{fmu.name} would be {size:,} bytes, over the {MAX_FMU_BYTES:,} bytes an FMU may have "
            "(FMI cross-check rules); it was not written"
        )
    built.replace(fmu)
