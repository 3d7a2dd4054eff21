"""Session fixtures: the paper case in the in-process loop, and both FMUs built once. A test run
writes only to temporary folders: the session fails if it left a new file in the checkout."""

import os
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings
from hypothesis.configuration import set_hypothesis_home_dir

from ballplate.model import reference

ROOT = Path(__file__).resolve().parents[1]
# no .hypothesis/ folder in the checkout: no example database, and its other caches in a temporary folder
set_hypothesis_home_dir(tempfile.mkdtemp(prefix="ballplate_hypothesis_"))
settings.register_profile("ballplate", database=None)
settings.load_profile("ballplate")


def _checkout_files() -> set[str]:
    """Every file of the checkout but git's, the virtual environments' and Python's bytecode caches."""
    found = set()
    for folder, subfolders, names in os.walk(ROOT):
        subfolders[:] = [d for d in subfolders if d not in (".git", "__pycache__") and not d.startswith(".venv")]
        found.update(os.path.join(folder, n) for n in names)
    return found


def _is_worker(config) -> bool:
    """A pytest-xdist worker: the controlling process alone checks the checkout, before and after all."""
    return hasattr(config, "workerinput")


def pytest_sessionstart(session):
    if not _is_worker(session.config):
        session.config.stash[_BEFORE] = _checkout_files()


def pytest_sessionfinish(session, exitstatus):
    if _is_worker(session.config):
        return
    new = sorted(_checkout_files() - session.config.stash.get(_BEFORE, set()))
    if new:
        print(f"\nthe tests left {len(new)} new file(s) in the checkout, e.g. {new[:5]}", file=sys.stderr)
        session.exitstatus = 1


_BEFORE = pytest.StashKey[set]()


@pytest.fixture(scope="session")
def c_toolchain():
    """The C toolchain of the native build (ballplate.fmu.toolchain: $BALLPLATE_CC, else the ziglang
    package, a dependency); the tests that compile skip, saying what to install, only without one."""
    from ballplate.fmu import toolchain

    try:
        return toolchain.find_toolchain()
    except toolchain.ToolchainError as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="session")
def paper_run():
    """The paper case in the in-process reference loop, h = 1 ms, 30 s."""
    return reference.run(h=1e-3, t_stop=30.0)


@pytest.fixture(scope="session")
def pythonfmu_fmus(tmp_path_factory) -> dict[str, str]:
    """Both pythonfmu FMUs (FMI 2.0), built once per test session into a temporary folder: model -> path."""
    from ballplate.fmu.build import build_fmus

    paths = build_fmus(tmp_path_factory.mktemp("fmus"))
    return {name: str(path) for name, path in paths.items()}


@pytest.fixture(scope="session")
def pythonfmu_fmus3(tmp_path_factory) -> dict[str, str]:
    """Both FMUs as FMI 3.0 FMUs (pythonfmu3), built once per test session into BUILD_DIR/fmi3 of a
    temporary folder, as `ballplate build --fmi 3` puts them."""
    from ballplate.fmu.build import build_fmus

    paths = build_fmus(tmp_path_factory.mktemp("fmus3") / "fmi3", fmi=3)
    return {name: str(path) for name, path in paths.items()}


@pytest.fixture(scope="session")
def fmus(pythonfmu_fmus) -> dict[str, str]:
    """Both FMUs of the pythonfmu kind (FMI 2.0). In tests/fmu it is overridden: each of those tests
    runs once per kind (tests/fmu/conftest.py)."""
    return pythonfmu_fmus


@pytest.fixture(scope="session")
def fmus3(pythonfmu_fmus3) -> dict[str, str]:
    """Both FMUs of the pythonfmu kind as FMI 3.0 FMUs; overridden in tests/fmu as `fmus` is."""
    return pythonfmu_fmus3


def _native_build(build_dir: Path, fmi: int) -> dict[str, str]:
    """The native FMUs of FMI version `fmi` (every platform's binary: what `ballplate build --native`
    ships) in build_dir/native(/fmi3), beside the pythonfmu FMUs whose descriptions they copy. Each
    pytest-xdist worker builds its own (from its own pythonfmu FMUs, whose generationDateAndTime the
    native descriptions keep); the object cache makes the second build a link (seconds)."""
    from ballplate.fmu import cbuild

    return {model: str(path) for model, path in cbuild.build_natives(build_dir, fmi=fmi).items()}


@pytest.fixture(scope="session")
def native_fmus(pythonfmu_fmus, c_toolchain) -> dict[str, str]:
    """model -> the native FMU (the model in C: ballplate build --native, a binary per platform) of every
    model whose C adapter exists (the plant and the controller), built beside the session's pythonfmu
    FMUs, whose model descriptions they copy (BUILD_DIR/native/MODEL.fmu); skips without a C toolchain."""
    return _native_build(Path(pythonfmu_fmus["BallPlatePlant"]).parent, 2)


@pytest.fixture(scope="session")
def native_fmus3(pythonfmu_fmus3, c_toolchain) -> dict[str, str]:
    """model -> the native FMI 3.0 FMU of every model whose C adapter exists, built beside the session's
    pythonfmu3 FMUs (BUILD_DIR/native/fmi3/MODEL.fmu)."""
    return _native_build(Path(pythonfmu_fmus3["BallPlatePlant"]).parent.parent, 3)
