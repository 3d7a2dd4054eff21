"""Seeded starts of the paper case's robustness box."""

import math

import numpy as np


def random_starts(n: int, seed: int = 20261213) -> list[dict]:
    """Seeded starts in the box: ball +/-3 cm from E, board centre +/-10 cm from the goal, theta_e +/-45 deg."""
    rng = np.random.default_rng(seed)
    return [
        dict(
            xb0=rng.uniform(-0.03, 0.03),
            yb0=rng.uniform(-0.03, 0.03),
            xe0=rng.uniform(-0.10, 0.10),
            ye0=0.35 + rng.uniform(-0.10, 0.10),
            theta_e0=rng.uniform(-math.pi / 4, math.pi / 4),
        )
        for _ in range(n)
    ]
