"""Building the FMUs from the adapter scripts with pythonfmu, bundling what runs inside them.

An FMU carries its adapter script and, under resources/ballplate/, only the files that run inside
it: the package `__init__`, `model/` and the adapter base (`fmu/` without this module). An FMU is
rebuilt only when one of those files, its script or the pythonfmu version changed: a digest of
them is stored in the FMU (resources/build_digest.txt).

The adapter scripts live in the top-level fmu_src/ of the source tree and are installed with the
package as `ballplate.fmu.adapters`, so building works from a checkout and from an installed wheel.
"""
from __future__ import annotations

import hashlib
import shutil
import sys
import tempfile
import zipfile
from importlib import resources
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # ballplate/
DEFAULT_DEST = Path("build")
# model identifier -> adapter script (distinct module names: pythonfmu caches slave modules by name)
FMUS = {"BallPlatePlant": "ballplate_plant.py", "TimeStateController": "timestate_controller.py"}
# what the FMUs can do, checked against the implementation (tests/fmu/test_capabilities.py): variable steps,
# state get/set and serialisation; no input interpolation; no external tool (a Python interpreter, not a tool)
CAPABILITIES = dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True, needsExecutionTool=False,
                    canHandleVariableCommunicationStepSize=True, canInterpolateInputs=False,
                    canBeInstantiatedOnlyOncePerProcess=False)
DIGEST_NAME = "resources/build_digest.txt"
_RUNTIME_FMU_MODULES = ("__init__.py", "slave.py", "variables.py", "state.py", "units.py", "exit_guard.py",
                        "structure.py")


def bundled_files() -> list[Path]:
    """The package files an FMU carries (absolute paths), in a fixed order."""
    files = [PACKAGE_DIR / "__init__.py", *sorted((PACKAGE_DIR / "model").glob("*.py"))]
    files += [PACKAGE_DIR / "fmu" / name for name in _RUNTIME_FMU_MODULES]
    return files


def adapter_script(model: str) -> Path:
    """The adapter script of a built-in FMU (from the installed package or the source tree)."""
    script = Path(str(resources.files("ballplate.fmu.adapters").joinpath(FMUS[model])))
    if not script.is_file():
        raise FileNotFoundError(f"adapter script {FMUS[model]} of {model} not found at {script}")
    return script


def source_digest(script: Path) -> str:
    """Digest of what goes into an FMU: the script, every bundled file, the pythonfmu version."""
    import pythonfmu

    h = hashlib.sha256(pythonfmu.__version__.encode())
    h.update(script.name.encode())
    h.update(script.read_bytes())
    for path in bundled_files():
        h.update(path.relative_to(PACKAGE_DIR).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _built_digest(fmu: Path) -> str | None:
    try:
        with zipfile.ZipFile(fmu) as z:
            return z.read(DIGEST_NAME).decode()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def build_fmus(dest: Path | str = DEFAULT_DEST, force: bool = False, quiet: bool = True) -> dict[str, Path]:
    """Build (or reuse up-to-date) BallPlatePlant.fmu and TimeStateController.fmu into dest; return their paths."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    for model in FMUS:
        script = adapter_script(model)
        fmu = dest / f"{model}.fmu"
        digest = source_digest(script)
        if force or _built_digest(fmu) != digest:
            _build_one(script, fmu, digest)
            if not quiet:
                print(f"built {fmu}")
        out[model] = fmu
    return out


def _stage_package(folder: Path) -> Path:
    """A copy of the bundled files as a `ballplate` package folder (no caches, nothing else)."""
    root = folder / "ballplate"
    for path in bundled_files():
        target = root / path.relative_to(PACKAGE_DIR)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target)
    return root


def _build_one(script: Path, fmu: Path, digest: str) -> None:
    import logging

    from pythonfmu.builder import FmuBuilder

    logging.getLogger("pythonfmu").setLevel(logging.WARNING)
    built = fmu.parent / f"{fmu.stem}.tmp.fmu"  # renamed into place only when complete
    with tempfile.TemporaryDirectory(prefix="ballplate_build_") as tmp:
        staged = Path(tmp) / "script" / script.name
        staged.parent.mkdir()
        shutil.copyfile(script, staged)  # the builder puts the script's folder on sys.path: keep it alone
        try:
            FmuBuilder.build_FMU(staged, dest=built, project_files=[_stage_package(Path(tmp) / "package")],
                                 **CAPABILITIES)
            with zipfile.ZipFile(built, "a") as z:
                z.writestr(DIGEST_NAME, digest)
            built.replace(fmu)
        finally:
            sys.modules.pop(script.stem, None)
            if str(staged.parent) in sys.path:
                sys.path.remove(str(staged.parent))
