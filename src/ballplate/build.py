"""Building the FMUs from fmu_src/ with pythonfmu, bundling the ballplate package inside each.

An FMU is rebuilt only when its adapter script, a module of the ballplate package or the
pythonfmu version changed: a digest of them is stored in the FMU (resources/build_digest.txt).
"""
from __future__ import annotations

import hashlib
import sys
import zipfile
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
FMU_SRC = PACKAGE_DIR.parents[1] / "fmu_src"
DEFAULT_DEST = PACKAGE_DIR.parents[1] / "build"
# model identifier -> adapter script (distinct module names: pythonfmu caches slave modules by name)
FMUS = {"BallPlatePlant": "ballplate_plant.py", "TimeStateController": "timestate_controller.py"}
CAPABILITIES = dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True)
DIGEST_NAME = "resources/build_digest.txt"


def source_digest(script: Path) -> str:
    """Digest of what goes into an FMU: the script, every module of ballplate, the pythonfmu version."""
    import pythonfmu

    h = hashlib.sha256(pythonfmu.__version__.encode())
    for path in [script, *sorted(PACKAGE_DIR.rglob("*.py"))]:
        h.update(path.name.encode())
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
    if not FMU_SRC.is_dir():
        raise FileNotFoundError(f"adapter scripts not found at {FMU_SRC}: building needs the source checkout")
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    for model, script_name in FMUS.items():
        script = FMU_SRC / script_name
        fmu = dest / f"{model}.fmu"
        digest = source_digest(script)
        if force or _built_digest(fmu) != digest:
            _build_one(script, fmu, digest)
            if not quiet:
                print(f"built {fmu}")
        out[model] = fmu
    return out


def _build_one(script: Path, fmu: Path, digest: str) -> None:
    import logging

    from pythonfmu.builder import FmuBuilder

    logging.getLogger("pythonfmu").setLevel(logging.WARNING)
    src_root = str(PACKAGE_DIR.parent)
    added = src_root not in sys.path
    if added:
        sys.path.insert(0, src_root)  # the builder imports the script, which imports ballplate
    built = fmu.parent / f"{fmu.stem}.tmp.fmu"  # renamed into place only when complete
    try:
        FmuBuilder.build_FMU(script, dest=built, project_files=[PACKAGE_DIR], **CAPABILITIES)
        with zipfile.ZipFile(built, "a") as z:
            z.writestr(DIGEST_NAME, digest)
        built.replace(fmu)
    finally:
        sys.modules.pop(script.stem, None)
        if added:
            sys.path.remove(src_root)
