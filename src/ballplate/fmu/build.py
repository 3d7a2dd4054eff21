"""Building the FMUs: pythonfmu FMUs whose Python code is private to each, behind a binary any host loads.

What an FMU carries:
- `binaries/linux64/MODEL.so`: our loader (`fmu/native`), which gives a host not written in Python
  a Python and forwards every FMI call to pythonfmu's wrapper, `binaries/linux64/MODEL.pythonfmu.so`;
  `binaries/win64/MODEL.dll`: pythonfmu's wrapper as it is;
- `resources/ballplate_DIGEST/`: the FMU's private copy of what runs inside it: ballplate's
  `__init__`, `model/`, the adapter base (`fmu/` without this module), the FMU's adapter script
  (`fmu/adapters/`) and pythonfmu's Python runtime (`fmu/_pythonfmu/`, the version of the wrapper);
- `resources/MODEL_DIGEST.py`, the module pythonfmu imports (named in `resources/slavemodule.txt`):
  it takes the adapter's class from the private package;
- `resources/build_digest.txt`: the digest.

DIGEST is the start of the build digest, a SHA-256 of everything that decides what goes into the
FMU (the files above, pythonfmu's version, the loader's sources and settings, the build's Python,
this module). Named after it, an FMU's code never mixes with the host's `ballplate`, with another
FMU's, or with another build's, whatever was imported first; instances of one FMU share it. An
FMU is rebuilt only when its digest changed.

We write the FMU ourselves rather than with pythonfmu's builder, which bundles the script, the
package and pythonfmu under their own names. The model description is pythonfmu's (`to_xml` of
the adapter class) with our capability flags.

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
from importlib import resources
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import tostring

from . import native
from .fmi2 import RUNTIME_MODULES

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # ballplate/
DEFAULT_DEST = Path("build")
# model identifier -> adapter script
FMUS = {"BallPlatePlant": "ballplate_plant.py", "TimeStateController": "timestate_controller.py"}
# what the FMUs can do, checked against the implementation (tests/fmu/test_capabilities.py): variable steps,
# state get/set and serialisation; no input interpolation; no external tool (a Python interpreter, not a tool)
CAPABILITIES = dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True, needsExecutionTool=False,
                    canHandleVariableCommunicationStepSize=True, canInterpolateInputs=False,
                    canBeInstantiatedOnlyOncePerProcess=False)
DIGEST_NAME = "resources/build_digest.txt"
NAME_DIGITS = 16  # hex digits of the digest in the private names
_RUNTIME_FMU_MODULES = ("__init__.py", "fmi2.py", "slave.py", "variables.py", "state.py", "units.py", "structure.py")
# the module pythonfmu imports by name (resources/slavemodule.txt); pythonfmu's wrapper then runs its
# code again at every instantiation, in the module's namespace, and looks for the slave class there
ENTRY_MODULE = '''"""The module pythonfmu imports for {model}: its adapter, from this FMU's private package."""
from {package}.fmu.adapters.{adapter} import {model}  # noqa: F401

# pythonfmu 0.7.0's findClass runs this code at every instantiation and then releases a reference
# to this module's namespace that it never took (Py_DECREF of PyModule_GetDict's borrowed result):
# take one back each time, or the namespace is freed after a few instantiations.
globals().setdefault("_references_for_pythonfmu", []).append(globals())
'''


class BuildError(RuntimeError):
    """An FMU could not be built (no C compiler, the loader did not compile, ...)."""


def bundled_files() -> list[Path]:
    """The package files every FMU carries besides its adapter script (absolute paths), in a fixed order."""
    files = [PACKAGE_DIR / "__init__.py", *sorted((PACKAGE_DIR / "model").glob("*.py"))]
    files += [PACKAGE_DIR / "fmu" / name for name in _RUNTIME_FMU_MODULES]
    return files


def _pythonfmu_dir() -> Path:
    import pythonfmu

    return Path(pythonfmu.__file__).resolve().parent


def adapter_script(model: str) -> Path:
    """The adapter script of a built-in FMU (from the installed package or the source tree)."""
    script = Path(str(resources.files("ballplate.fmu.adapters").joinpath(FMUS[model])))
    if not script.is_file():
        raise FileNotFoundError(f"adapter script {FMUS[model]} of {model} not found at {script}")
    return script


def source_digest(script: Path, build_python: str = sys.executable) -> str:
    """Digest of what decides an FMU: its script, the bundled files, pythonfmu's runtime and version, the
    loader's sources and settings, the Python recorded as the build's, and this module."""
    import pythonfmu

    h = hashlib.sha256(pythonfmu.__version__.encode())
    parts = [(f"adapters/{script.name}", script), ("adapters/__init__.py", script.with_name("__init__.py")), *((p.relative_to(PACKAGE_DIR).as_posix(), p) for p in bundled_files()),
             *((f"_pythonfmu/{m}", _pythonfmu_dir() / m) for m in RUNTIME_MODULES),
             *((f"native/{p.name}", p) for p in native.source_files()), ("build.py", Path(__file__))]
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


def build_fmus(dest: Path | str = DEFAULT_DEST, force: bool = False, quiet: bool = True) -> dict[str, Path]:
    """Build (or reuse up-to-date) BallPlatePlant.fmu and TimeStateController.fmu into dest; return their paths.

    Raises BuildError when the loader cannot be compiled (no C compiler, say)."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    with tempfile.TemporaryDirectory(prefix="ballplate_build_") as tmp:
        loader = None  # compiled once, for the FMUs that need building
        for model in FMUS:
            script = adapter_script(model)
            fmu = dest / f"{model}.fmu"
            digest = source_digest(script)
            if force or _built_digest(fmu) != digest:
                if loader is None:
                    try:
                        loader = native.compile_loader(Path(tmp) / "loader.so")
                    except native.CompilerError as exc:
                        raise BuildError(str(exc)) from None
                _build_one(model, script, fmu, digest, loader, Path(tmp) / model)
                if not quiet:
                    print(f"built {fmu}")
            out[model] = fmu
    return out


def _stage(model: str, script: Path, digest: str, folder: Path) -> Path:
    """The FMU's resources/ folder: the private package, the module pythonfmu imports, its name."""
    package, entry = private_names(model, digest)
    res = folder / "resources"
    root = res / package
    copies = [(p, root / p.relative_to(PACKAGE_DIR)) for p in bundled_files()]
    copies += [(script.with_name("__init__.py"), root / "fmu" / "adapters" / "__init__.py"),
               (script, root / "fmu" / "adapters" / script.name)]
    copies += [(_pythonfmu_dir() / m, root / "fmu" / "_pythonfmu" / m) for m in RUNTIME_MODULES]
    for source, target in copies:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, target)
    import pythonfmu

    (root / "fmu" / "_pythonfmu" / "__init__.py").write_text(
        f'"""pythonfmu {pythonfmu.__version__}: its Python runtime, as this FMU carries it (see ../fmi2.py)."""\n')
    (res / f"{entry}.py").write_text(ENTRY_MODULE.format(model=model, package=package, adapter=script.stem))
    (res / "slavemodule.txt").write_text(entry)
    (res / "build_digest.txt").write_text(digest)
    return res


def _model_description(model: str, script: Path, res: Path) -> bytes:
    """pythonfmu's model description of the adapter's class (instantiated once from the host package,
    as pythonfmu's builder does), with our capability flags."""
    module = importlib.import_module(f"ballplate.fmu.adapters.{script.stem}")
    slave = getattr(module, model)(instance_name="dummyInstance", resources=str(res))
    return parseString(tostring(slave.to_xml(CAPABILITIES), "UTF-8")).toprettyxml(encoding="UTF-8")


def _build_one(model: str, script: Path, fmu: Path, digest: str, loader: Path, folder: Path) -> None:
    res = _stage(model, script, digest, folder)
    binaries = _pythonfmu_dir() / "resources" / "binaries"
    built = fmu.parent / f"{fmu.stem}.tmp.fmu"  # renamed into place only when complete
    with zipfile.ZipFile(built, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", _model_description(model, script, res))
        for path in sorted(res.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                z.write(path, (Path("resources") / path.relative_to(res)).as_posix())
        z.write(loader, f"binaries/linux64/{model}.so")
        z.write(binaries / "linux64" / "libpythonfmu-export.so", f"binaries/linux64/{model}{native.WRAPPER_SUFFIX}")
        z.write(binaries / "win64" / "pythonfmu-export.dll", f"binaries/win64/{model}.dll")
    built.replace(fmu)
