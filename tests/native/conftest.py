"""The native FMUs' fixtures (native_fmus, native_fmus3) are the session's, in tests/conftest.py; here
the plant of each kind side by side."""

import pytest


@pytest.fixture(scope="session")
def plants(pythonfmu_fmus, native_fmus) -> dict[str, str]:
    """The plant of each kind: "pythonfmu" and "native" -> its FMU."""
    return {"pythonfmu": pythonfmu_fmus["BallPlatePlant"], "native": native_fmus["BallPlatePlant"]}
