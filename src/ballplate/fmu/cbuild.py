"""Building the native FMUs: FMI 2.0 and 3.0 FMUs (co-simulation; the plant also Model Exchange) whose
binary is the C model (src/ballplate/cmodel/) under the FMU core in C, no Python inside or needed.

A native FMU is the pythonfmu FMU's twin: the same model description (every variable's name, value
reference, causality, variability, initial, start, unit and description, the units, the log
categories, the model structure), but for its generationTool and guid (FMI 3.0: instantiationToken)
and, for the plant, its Model Exchange interface (mexchange.py), and one binary per platform
(platforms.py: `binaries/linux64/MODEL.so`, `binaries/win64/MODEL.dll`, `binaries/aarch64-linux/MODEL.so`;
FMI 3.0: x86_64-linux, x86_64-windows, aarch64-linux), each linked from
- the core: `fmi2.c` (the FMI 2.0 functions) or `fmi3.c` (FMI 3.0; the functions it does not support
  answered as the pythonfmu3 kind's loader answers them, fmu/native/fmi3_unsupported.h) over `fmu.c`
  (fmu.h: modes, variables, messages, states);
- the model adapter `ADAPTERS[model]` (`plant_fmu.c`, `timestate_fmu.c`), which defines FMU_MODEL;
- the variable tables, generated at build time by ctables from the model description and the
  adapter script's `PARTS` (tables.c and generated.h, in the build's temporary folder);
- the C model files the adapter needs: every `name.c` beside a `"name.h"` that the adapter
  includes, directly or through those headers and sources (so an adapter is one file: what it
  includes decides what is linked).
The standard's headers are fmu/native/vendor/fmi's. The compiler is toolchain.py's (zig cc, with each
platform's target), so a Linux binary needs libc and libm of glibc 2.17 or newer, a Windows one KERNEL32
and the Universal C Runtime, and nothing else (platforms.audit checks each;
documentation/externalDependencies.txt says so). zig builds its MinGW C library the first time it links
for Windows (minutes, once per zig installation: a venv's ziglang; then it is in zig's cache): the build
says so when it may.

The pythonfmu FMU of the same FMI version is built first if missing or stale (build.build_fmus into
the same build folder, FMI 3.0 into its fmi3/): its model description is the native one's source.
The guid is a digest of everything that decides the native FMU (that model description without its
guid, the C sources, the flags, the toolchain), so that the same sources give the same FMU bytes.
"""

from __future__ import annotations

import hashlib
import importlib
import re
import tempfile
import time
import uuid
import zipfile
from collections.abc import Sequence
from pathlib import Path

from . import build, ctables, mexchange, native, platforms, toolchain

FOLDER = "native"  # under the build folder: BUILD_DIR/native/MODEL.fmu, FMI 3.0 BUILD_DIR/native/fmi3/MODEL.fmu
ADAPTERS = {"BallPlatePlant": "plant_fmu.c", "TimeStateController": "timestate_fmu.c"}  # model -> its C adapter
CORE = {2: ("fmi2.c", "fmu.c"), 3: ("fmi3.c", "fmu.c")}  # by FMI version
SHARED_HEADERS = {2: (), 3: ("fmi3_unsupported.h",)}  # of fmu/native/, shared with the pythonfmu kind's loader
GENERATION_TOOL = "ballplate native (C model, FMI {fmi}.0 core in C)"
PLATFORM = {2: "linux64", 3: "x86_64-linux"}  # the folder of this machine's kind of binary (x86_64 Linux)
TOKEN = {2: "guid", 3: "instantiationToken"}  # the model description's attribute that identifies the FMU
DEPENDENCIES = (
    "This FMU is native: each of its binaries is the model in C and needs only the C library of its platform. "
    "No Python, no C++ runtime, nothing else.\n"
)
NEEDS = {  # what a binary needs, by platform (platforms.audit checks it); {glibc}: the newest symbol version
    "linux64": "x86_64 Linux, glibc 2.17 or newer: libc.so.6 and libm.so.6 (symbol versions up to GLIBC_{glibc})",
    "win64": "64-bit Windows: KERNEL32.dll and the Universal C Runtime (api-ms-win-crt-*.dll, part of Windows 10 "
    "and later, an update on Windows 7 and 8.1)",
    "aarch64-linux": "64-bit ARM Linux, glibc 2.17 or newer: libc.so.6 and libm.so.6 (symbol versions up to "
    "GLIBC_{glibc}); FMI 2.0 names no ARM platform, so its folder is FMI 3.0's name",
}
_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.MULTILINE)


class NativeBuildError(build.BuildError):
    """A native FMU could not be built (no toolchain, a source that did not compile, a binary that
    needs more than libc and libm of glibc 2.17)."""


def available(model: str, cmodel: Path = toolchain.CMODEL) -> bool:
    """Whether the C adapter of `model` exists (cmodel/ADAPTERS[model])."""
    return model in ADAPTERS and (cmodel / ADAPTERS[model]).is_file()


def model_sources(adapter: Path) -> tuple[list[Path], list[str]]:
    """The C model files an adapter needs (every name.c of a "name.h" it includes, transitively
    through those headers and sources) and the model headers it includes itself (for the tables), in
    the order first met."""
    cmodel = adapter.parent
    own = [h for h in _INCLUDE.findall(adapter.read_text()) if h not in ("fmu.h", "generated.h")]
    sources, seen, todo = [], set(), [adapter]
    while todo:
        for header in _INCLUDE.findall(todo.pop(0).read_text()):
            if header in seen or not (cmodel / header).is_file():
                continue
            seen.add(header)
            todo.append(cmodel / header)
            source = cmodel / header.replace(".h", ".c")
            if source.is_file() and not any(source.name in core for core in CORE.values()):
                sources.append(source)
                todo.append(source)
    return sources, own


def _parts(model: str):
    script = Path(build.FMUS[model]).stem
    return importlib.import_module(f"ballplate.fmu.adapters.{script}").PARTS


def native_description(python_xml: bytes, guid: str, fmi: int = 2) -> bytes:
    """The pythonfmu FMU's model description with the native FMU's generationTool and guid (FMI 3.0:
    instantiationToken)."""
    text = python_xml.decode("utf-8")
    tool = GENERATION_TOOL.format(fmi=fmi)
    text, n_tool = re.subn(r'generationTool="[^"]*"', f'generationTool="{tool}"', text, count=1)
    text, n_guid = re.subn(rf'\b{TOKEN[fmi]}="[^"]*"', f'{TOKEN[fmi]}="{guid}"', text, count=1)
    if n_tool != 1 or n_guid != 1:
        raise NativeBuildError(f"the pythonfmu model description has no generationTool or {TOKEN[fmi]} to replace")
    return text.encode("utf-8")


def _guid(python_xml: bytes, files: list[Path], tc: toolchain.Toolchain, targets: list[str]) -> str:
    h = hashlib.sha256(re.sub(rb'\b(guid|instantiationToken|generationDateAndTime)="[^"]*"', b"", python_xml))
    for path in files:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    h.update(" ".join([*tc.command[1:], *toolchain.FLAGS, *targets]).encode())
    h.update(Path(__file__).read_bytes())
    return str(uuid.UUID(bytes=h.digest()[:16], version=4))


def _python_description(model: str, build_dir: Path, fmi: int) -> bytes:
    """The model description of the pythonfmu FMU of `model` and FMI version `fmi` under build_dir (built
    first if missing or stale)."""
    fmus = build.build_fmus(build_dir / build.STANDARDS[fmi].folder, fmi=fmi)
    with zipfile.ZipFile(fmus[model]) as z:
        return z.read("modelDescription.xml")


def native_folder(build_dir: Path | str, fmi: int = 2) -> Path:
    """Where the native FMUs of FMI version `fmi` are built under a build folder: BUILD_DIR/native(/fmi3)."""
    return Path(build_dir) / FOLDER / build.STANDARDS[fmi].folder


def _built_token(fmu: Path, fmi: int) -> str | None:
    """The guid (FMI 3.0: instantiationToken) of a native FMU already built, None if there is none."""
    try:
        with zipfile.ZipFile(fmu) as z:
            found = re.search(rf'\b{TOKEN[fmi]}="([^"]*)"', z.read("modelDescription.xml").decode("utf-8"))
    except (OSError, KeyError, zipfile.BadZipFile, UnicodeDecodeError):
        return None
    return found.group(1) if found else None


def build_native(
    model: str,
    build_dir: Path | str = build.DEFAULT_DEST,
    quiet: bool = True,
    fmi: int = 2,
    adapter: Path | None = None,
    out: Path | None = None,
    platform_names: Sequence[str] | None = None,
) -> Path:
    """Build the native FMU of `model` and FMI version `fmi` (2 or 3) into BUILD_DIR/native/MODEL.fmu
    (FMI 3.0: BUILD_DIR/native/fmi3/MODEL.fmu), with a binary for each of `platform_names`
    (platforms.PLATFORMS; None: all of them with zig cc, this machine's alone with $BALLPLATE_CC); its
    path. NativeBuildError if it cannot be built (one line: what is missing, or the compiler's output).
    `adapter` and `out`: another C adapter over the same variables (the bench's pass-through one,
    analysis/passthrough_fmu.c) and where its FMU goes."""
    build_dir = Path(build_dir)
    if fmi not in CORE:
        raise NativeBuildError(f"FMI version {fmi!r}: must be one of {sorted(CORE)}")
    if not available(model):
        raise NativeBuildError(f"{model}: no C adapter cmodel/{ADAPTERS.get(model, '?')} yet")
    try:
        tc = toolchain.find_toolchain()
        chosen = platforms.by_name(platform_names if platform_names is not None else platforms.buildable(tc))
    except (toolchain.ToolchainError, ValueError) as exc:
        raise NativeBuildError(str(exc)) from None
    started = time.perf_counter()
    sources, headers = model_sources(toolchain.CMODEL / ADAPTERS[model])
    adapter = Path(adapter) if adapter is not None else toolchain.CMODEL / ADAPTERS[model]
    core = [toolchain.CMODEL / name for name in CORE[fmi]]
    shared = [native.HERE / name for name in SHARED_HEADERS[fmi]]
    header_files = sorted(toolchain.CMODEL.glob("*.h"))
    python_xml = _python_description(model, build_dir, fmi)
    own = (ctables.__file__, mexchange.__file__, platforms.__file__)
    files = [*core, adapter, *sources, *header_files, *shared, *map(Path, own)]
    guid = _guid(python_xml, files, tc, [p.target for p in chosen])
    xml = mexchange.described(model, native_description(python_xml, guid, fmi), fmi)  # the plant: + Model Exchange
    parts = _parts(model)
    out = Path(out) if out is not None else native_folder(build_dir, fmi) / f"{model}.fmu"
    if _built_token(out, fmi) == guid:  # up to date: the token is a digest of everything it is built from
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    if not quiet and any(p.windows for p in chosen) and not toolchain.mingw_cached(tc):
        print("win64: zig builds its MinGW C library first, once per zig installation (about 4 minutes of CPU)")
    with tempfile.TemporaryDirectory(prefix="ballplate_native_") as tmp:
        tmp = Path(tmp)
        (tmp / "tables.c").write_text(ctables.generate(model, xml, parts, tuple(headers)))
        (tmp / "generated.h").write_text(ctables.prototypes(parts, tuple(headers)))
        binaries, needs = {}, []
        for platform in chosen:
            binary = _compile(model, platform, [*core, adapter, *sources, tmp / "tables.c"], tmp, tc)
            binaries[f"binaries/{platform.folder(fmi)}/{model}{platform.suffix}"] = binary.read_bytes()
            glibc = "" if platform.windows else _newest_glibc(binary)
            needs.append(f"binaries/{platform.folder(fmi)}: {NEEDS[platform.name].format(glibc=glibc)}.")
        dependencies = DEPENDENCIES + "\n".join(needs) + "\n"
        _zip(out, xml, binaries, dependencies)
    if not quiet:
        names, size = ", ".join(p.name for p in chosen), out.stat().st_size / 1e3
        print(f"built {out} (native: {names}; {size:.0f} kB, {time.perf_counter() - started:.1f} s)")
    return out


def _compile(model: str, platform: platforms.Platform, sources: list[Path], tmp: Path, tc) -> Path:
    """The binary of `model` for `platform`, compiled in tmp/PLATFORM/ and audited."""
    binary = tmp / platform.name / f"{model}{platform.suffix}"
    binary.parent.mkdir()
    try:
        toolchain.compile_c(
            sources,
            binary,
            target=platform.target,
            include_dirs=[tmp, toolchain.CMODEL, native.HERE, native.FMI_HEADERS],
            toolchain=tc,
            object_cache=toolchain.object_cache(),
        )
    except toolchain.ToolchainError as exc:
        raise NativeBuildError(f"{model} ({platform.name}): {exc}") from None
    problems = platforms.audit(binary, platform)
    if problems:
        raise NativeBuildError(f"{model}: the {platform.name} binary {'; '.join(problems)}")
    return binary


def _newest_glibc(binary: Path) -> str:
    return ".".join(map(str, max(toolchain.elf_needs(binary).glibc_versions(), default=(2, 2, 5))))


def _zip(out: Path, xml: bytes, binaries: dict[str, bytes], dependencies: str) -> None:
    built = out.with_name(f"{out.stem}.tmp.fmu")  # renamed into place only when complete
    with zipfile.ZipFile(built, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as z:
        files = [("modelDescription.xml", xml, 0o644), (build.DEPENDENCIES_NAME, dependencies.encode(), 0o644)]
        for name, data, mode in files + [(name, data, 0o755) for name, data in binaries.items()]:
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))  # fixed dates: the same bytes every build
            info.compress_type, info.external_attr = zipfile.ZIP_DEFLATED, mode << 16
            z.writestr(info, data, compresslevel=9)
    built.replace(out)


def build_natives(
    build_dir: Path | str = build.DEFAULT_DEST,
    quiet: bool = True,
    fmi: int = 2,
    platform_names: Sequence[str] | None = None,
) -> dict[str, Path]:
    """Build the native FMU of FMI version `fmi` of every model whose C adapter exists, with a binary
    for each of `platform_names`; model -> path."""
    return {
        m: build_native(m, build_dir, quiet, fmi, platform_names=platform_names) for m in build.FMUS if available(m)
    }


__all__ = [
    "ADAPTERS",
    "FOLDER",
    "NativeBuildError",
    "available",
    "build_native",
    "build_natives",
    "model_sources",
    "native_folder",
]
