"""Each FMU test runs once per kind: the pythonfmu FMUs and the native ones (the model in C), FMI 2.0 as
`fmus` and FMI 3.0 as `fmus3`, the same test on both (the test id ends in [pythonfmu] or [native]).
A test of what only one kind has (pythonfmu's runtime, its build, its exit) takes `pythonfmu_fmus`."""

import pytest

KINDS = ("pythonfmu", "native")


@pytest.fixture(scope="session", params=KINDS)
def fmus(request) -> dict[str, str]:
    """Both FMUs (FMI 2.0) of the test's kind: model -> path."""
    return request.getfixturevalue(f"{request.param}_fmus")


@pytest.fixture(scope="session", params=KINDS)
def fmus3(request) -> dict[str, str]:
    """Both FMUs (FMI 3.0) of the test's kind: model -> path."""
    return request.getfixturevalue(f"{request.param}_fmus3")
