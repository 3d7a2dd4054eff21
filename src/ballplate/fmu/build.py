"""Building the FMUs: pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) FMUs whose Python code is private to
each, behind a binary any host loads.

What an FMU carries (PLATFORM: linux64 for FMI 2.0, x86_64-linux for 3.0):
- `binaries/PLATFORM/MODEL.so`: our loader (`fmu/native`), which gives a host not written in Python
  a Python and forwards the FMI calls to the wrapper of pythonfmu or pythonfmu3,
  `binaries/PLATFORM/MODEL.pythonfmu.so`; for Windows the wrapper as it is (`MODEL.dll`);
- `resources/ballplate_DIGEST/`: the FMU's private copy of what runs inside it: ballplate's
  `__init__`, `model/`, the adapter base (`fmu/` without this module; of the dialects, the FMU's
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
package as `ballplate.fmu.adapters`, so building works from a checkout and from an installed wheel.
"""
from __future__ import annotations

import hashlib
import importlib
import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import tostring

from . import native

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # ballplate/
DEFAULT_DEST = Path("build")
# model identifier -> adapter script
FMUS = {"BallPlatePlant": "ballplate_plant.py", "TimeStateController": "timestate_controller.py"}
DIGEST_NAME = "resources/build_digest.txt"
NAME_DIGITS = 16  # hex digits of the digest in the private names
_COMMON_FMU_MODULES = ("__init__.py", "slave.py", "variables.py", "state.py", "units.py", "structure.py")

# The module the wrapper imports. pythonfmu 0.7.0 runs its code again at every instantiation, in the
# module's namespace, and takes the class whose ancestors reach Fmi2Slave deepest; pythonfmu3 finds
# the class by a line `class NAME(... Fmi3Slave ...):` and imports the module once.
_ENTRY_FMI2 = '''"""The module pythonfmu imports for {model}: its FMI 2.0 class, from this FMU's private package."""
from {package}.fmu.adapters.{adapter} import {model} as _Adapter
from {package}.fmu.fmi2 import Fmi2Adapter


class {model}(_Adapter, Fmi2Adapter):
    """{model} as an FMI 2.0 co-simulation FMU: its adapter on pythonfmu's Fmi2Slave."""


# pythonfmu 0.7.0's findClass runs this code at every instantiation and then releases a reference
# to this module's namespace that it never took (Py_DECREF of PyModule_GetDict's borrowed result):
# take one back each time, or the namespace is freed after a few instantiations.
globals().setdefault("_references_for_pythonfmu", []).append(globals())
'''
_ENTRY_FMI3 = '''"""The module pythonfmu3 imports for {model}: its FMI 3.0 class, from this FMU's private package."""
from {package}.fmu.adapters.{adapter} import {model} as _Adapter
from {package}.fmu.fmi3 import Fmi3Adapter as Fmi3Slave  # pythonfmu3 finds the class by this name in its bases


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
    windows: str  # binaries/WINDOWS/ of the wrapper for Windows
    entry: str  # the module the wrapper imports (a template)
    folder: str  # where it builds by default, under build/

    def module(self):
        return importlib.import_module(f"ballplate.fmu.{self.dialect}")


STANDARDS = {
    2: Standard(2, "fmi2", "Fmi2Adapter", "pythonfmu", "linux64", "win64", _ENTRY_FMI2, ""),
    3: Standard(3, "fmi3", "Fmi3Adapter", "pythonfmu3", "x86_64-linux", "x86_64-windows", _ENTRY_FMI3, "fmi3"),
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
    """The adapter script of a built-in FMU (from the installed package or the source tree)."""
    script = Path(str(resources.files("ballplate.fmu.adapters").joinpath(FMUS[model])))
    if not script.is_file():
        raise FileNotFoundError(f"adapter script {FMUS[model]} of {model} not found at {script}")
    return script


def source_digest(script: Path, build_python: str = sys.executable, fmi: int = 2) -> str:
    """Digest of what decides an FMU: its standard, its script, the bundled files, the pythonfmu
    runtime and its version, the loader's sources and settings, the Python recorded as the build's,
    and this module."""
    standard = STANDARDS[fmi]
    runtime = _runtime_dir(standard)
    h = hashlib.sha256(f"FMI {fmi} {standard.runtime} {_runtime_version(standard)}".encode())
    parts = [(f"adapters/{script.name}", script), ("adapters/__init__.py", script.with_name("__init__.py")),
             *((p.relative_to(PACKAGE_DIR).as_posix(), p) for p in bundled_files(fmi)),
             *((f"_{standard.runtime}/{m}", runtime / m) for m in standard.module().RUNTIME_MODULES),
             *((f"native/{p.name}", p) for p in native.source_files(fmi)), ("build.py", Path(__file__))]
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


def build_fmus(dest: Path | str | None = None, force: bool = False, quiet: bool = True, fmi: int = 2) -> dict[str, Path]:
    """Build (or reuse up-to-date) BallPlatePlant.fmu and TimeStateController.fmu of FMI version `fmi`
    (2 or 3) into dest (default: `default_dest(fmi)`); return their paths.

    Raises BuildError when the loader cannot be compiled (no C compiler, say)."""
    if fmi not in STANDARDS:
        raise BuildError(f"FMI version {fmi!r}: must be one of {sorted(STANDARDS)}")
    dest = Path(dest) if dest is not None else default_dest(fmi)
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    with tempfile.TemporaryDirectory(prefix="ballplate_build_") as tmp:
        loader = None  # compiled once, for the FMUs that need building
        for model in FMUS:
            script = adapter_script(model)
            fmu = dest / f"{model}.fmu"
            digest = source_digest(script, fmi=fmi)
            if force or _built_digest(fmu) != digest:
                if loader is None:
                    try:
                        loader = native.compile_loader(Path(tmp) / "loader.so", fmi)
                    except native.CompilerError as exc:
                        raise BuildError(str(exc)) from None
                _build_one(STANDARDS[fmi], model, script, fmu, digest, loader, Path(tmp) / model)
                if not quiet:
                    print(f"built {fmu}")
            out[model] = fmu
    return out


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
    copies += [(script.with_name("__init__.py"), root / "fmu" / "adapters" / "__init__.py"),
               (script, root / "fmu" / "adapters" / script.name)]
    copies += [(runtime / m, runtime_copy / m) for m in standard.module().RUNTIME_MODULES]
    for source, target in copies:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, target)
    (runtime_copy / "__init__.py").write_text(f'"""{standard.runtime} {_runtime_version(standard)}: its Python '
                                              f'runtime, as this FMU carries it (see ../{standard.dialect}.py)."""\n')
    (res / f"{entry}.py").write_text(standard.entry.format(model=model, package=package, adapter=script.stem))
    (res / "slavemodule.txt").write_text(entry)
    (res / "build_digest.txt").write_text(digest)
    return res


def _model_description(standard: Standard, model: str, res: Path) -> bytes:
    """The model description of the FMU class (instantiated once from the host package, as
    pythonfmu's builder does), as the dialect writes it with its capability flags."""
    slave = fmu_class(model, standard.version)(instance_name="dummyInstance", resources=str(res))
    return parseString(tostring(slave.to_xml(standard.module().CAPABILITIES), "UTF-8")).toprettyxml(encoding="UTF-8")


def _build_one(standard: Standard, model: str, script: Path, fmu: Path, digest: str, loader: Path,
               folder: Path) -> None:
    res = _stage(standard, model, script, digest, folder)
    binaries = _runtime_dir(standard) / "resources" / "binaries"
    built = fmu.parent / f"{fmu.stem}.tmp.fmu"  # renamed into place only when complete
    with zipfile.ZipFile(built, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", _model_description(standard, model, res))
        for path in sorted(res.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                z.write(path, (Path("resources") / path.relative_to(res)).as_posix())
        z.write(loader, f"binaries/{standard.platform}/{model}.so")
        z.write(binaries / standard.platform / "libpythonfmu-export.so",
                f"binaries/{standard.platform}/{model}{native.WRAPPER_SUFFIX}")
        z.write(binaries / standard.windows / "pythonfmu-export.dll", f"binaries/{standard.windows}/{model}.dll")
    built.replace(fmu)
