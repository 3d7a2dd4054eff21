import math

import numpy as np
import pytest

from ballplate import reference


@pytest.fixture(scope="session")
def paper_run():
    """The paper case in the in-process reference loop, h = 1 ms, 30 s."""
    return reference.run(h=1e-3, t_stop=30.0)


def random_starts(n: int, seed: int = 20261213) -> list[dict]:
    """Seeded starts in the box: ball +/-3 cm from E, board centre +/-10 cm from the goal, theta_e +/-45 deg."""
    rng = np.random.default_rng(seed)
    return [
        dict(
            xb0=rng.uniform(-0.03, 0.03), yb0=rng.uniform(-0.03, 0.03),
            xe0=rng.uniform(-0.10, 0.10), ye0=0.35 + rng.uniform(-0.10, 0.10),
            theta_e0=rng.uniform(-math.pi / 4, math.pi / 4),
        )
        for _ in range(n)
    ]


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """Both FMUs, built once per test session into a temporary folder."""
    from ballplate.build import build_fmus

    paths = build_fmus(tmp_path_factory.mktemp("fmus"))
    return {name: str(path) for name, path in paths.items()}
