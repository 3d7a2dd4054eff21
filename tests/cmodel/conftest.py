"""The C model compiled once for the tests that compare it with the Python model."""

import pytest

from helpers import cmodel


@pytest.fixture(scope="session")
def model(tmp_path_factory, c_toolchain) -> cmodel.Model:
    """compat.c, errors.c, the model's C files and tests/cmodel/model_harness.c as one shared library
    (default visibility, warnings are errors)."""
    return cmodel.Model(cmodel.compile_model(tmp_path_factory.mktemp("cmodel") / "model_test.so"))
