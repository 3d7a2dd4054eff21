"""The C model compiled once for the tests that compare it with the Python model."""

import pytest

from ballplate.fmu import toolchain
from helpers import cmodel


@pytest.fixture(scope="session")
def model(tmp_path_factory) -> cmodel.Model:
    """compat.c, errors.c, the model's C files and tests/cmodel/model_harness.c as one shared library
    (default visibility, warnings are errors)."""
    try:
        toolchain.find_toolchain()
    except toolchain.ToolchainError as exc:
        pytest.skip(str(exc))
    return cmodel.Model(cmodel.compile_model(tmp_path_factory.mktemp("cmodel") / "model_test.so"))
