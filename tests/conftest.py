"""Session fixtures: the paper case in the in-process loop, and both FMUs built once."""
import pytest

from ballplate.model import reference


@pytest.fixture(scope="session")
def paper_run():
    """The paper case in the in-process reference loop, h = 1 ms, 30 s."""
    return reference.run(h=1e-3, t_stop=30.0)


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """Both FMUs, built once per test session into a temporary folder."""
    from ballplate.fmu.build import build_fmus

    paths = build_fmus(tmp_path_factory.mktemp("fmus"))
    return {name: str(path) for name, path in paths.items()}
