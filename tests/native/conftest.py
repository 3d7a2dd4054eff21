"""The native FMUs (the model in C: ballplate build --native), built once per test session beside
the session's pythonfmu FMUs, whose model descriptions they copy."""

from pathlib import Path

import pytest

from ballplate.fmu import cbuild, toolchain


@pytest.fixture(scope="session")
def native_fmus(fmus) -> dict[str, str]:
    """model -> the native FMU of every model whose C adapter exists (the plant and the controller); the
    tests skip, saying why, without a C toolchain (the ziglang package, or $BALLPLATE_CC)."""
    try:
        toolchain.find_toolchain()
    except toolchain.ToolchainError as exc:
        pytest.skip(str(exc))
    built = cbuild.build_natives(Path(fmus["BallPlatePlant"]).parent)
    return {model: str(path) for model, path in built.items()}


@pytest.fixture(scope="session")
def native_fmus3(fmus3) -> dict[str, str]:
    """model -> the native FMI 3.0 FMU of every model whose C adapter exists, built beside the session's
    pythonfmu3 FMUs (BUILD_DIR/fmi3: BUILD_DIR/native/fmi3/MODEL.fmu)."""
    try:
        toolchain.find_toolchain()
    except toolchain.ToolchainError as exc:
        pytest.skip(str(exc))
    built = cbuild.build_natives(Path(fmus3["BallPlatePlant"]).parent.parent, fmi=3)
    return {model: str(path) for model, path in built.items()}


@pytest.fixture(scope="session")
def plants(fmus, native_fmus) -> dict[str, str]:
    """The plant of each kind: "pythonfmu" and "native" -> its FMU."""
    return {"pythonfmu": fmus["BallPlatePlant"], "native": native_fmus["BallPlatePlant"]}
