"""Each FMU test runs once per kind: the pythonfmu FMUs and the native ones (the model in C), FMI 2.0 as
`fmus` and FMI 3.0 as `fmus3`, the same test on both (the test id holds pythonfmu or native). A test that
takes both `fmus` and `fmus3` gets the two of one kind. A test of what only one kind has (pythonfmu's
runtime, its build, its exit) takes `pythonfmu_fmus`."""

import pytest

KINDS = ("pythonfmu", "native")


@pytest.fixture(scope="session", params=KINDS)
def kind(request) -> str:
    """The kind of FMU the test runs on: "pythonfmu" or "native"."""
    return request.param


@pytest.fixture(scope="session")
def fmus(kind, request) -> dict[str, str]:
    """Both FMUs (FMI 2.0) of the test's kind: model -> path."""
    return request.getfixturevalue(f"{kind}_fmus")


@pytest.fixture(scope="session")
def fmus3(kind, request) -> dict[str, str]:
    """Both FMUs (FMI 3.0) of the test's kind: model -> path."""
    return request.getfixturevalue(f"{kind}_fmus3")
