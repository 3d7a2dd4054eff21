"""The ball sensor: what the controller is told of the ball offset (xb, yb) and of the ball's
orientation, with noise and latency.

The sensor stands for a board-mounted ball detector (touch panel or camera) whose reading is
turned into world axes with the exact encoder angles, so noise and latency act on the offset
(xb, yb) from E (m, world axes) and on the orientation (a camera's estimate of the ball's
markings) only; the joint encoders are exact. Ideal by default: the reading is the truth, bit for bit.

- noise: independent zero-mean Gaussian samples of standard deviation sensor_noise (m) on xb and yb,
  drawn from a counter-based generator (splitmix64 of the seed and the sample index, Box-Muller),
  so the n-th reading's noise depends on (seed, n) only: reruns, rollback and checkpoints repeat it
  bit for bit, and the sensor's whole state is the sample index and the readings in the pipe.
- orientation noise: the reading is the true orientation turned by a small world rotation whose
  rotation vector has independent zero-mean Gaussian components of standard deviation
  orientation_noise (deg), from a second stream of the same generator (the position noise is the
  same with or without it).
- latency: sensor_delay whole communication steps, the same for the whole reading; until that many
  readings exist the sensor repeats its first one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, NamedTuple

from . import orientation
from .declared import NOT_NEGATIVE, Array, Interval, Signal, check, signal_docs, var

_MASK = (1 << 64) - 1
_TWO_PI = 2.0 * math.pi
_ORIENTATION_STREAM = 0x6F7269656E746174  # xor-ed into the seed for the orientation's noise


@dataclass(frozen=True)
class SensorParams:
    """Ball sensor: noise standard deviation (m) on each axis of the offset, its seed, latency
    (communication steps), noise standard deviation (deg) of the orientation about each world axis."""

    sensor_noise: float = var(0.0, "m", "standard deviation of the ball sensor's noise, each axis", NOT_NEGATIVE)
    sensor_seed: int = var(
        1, None, "seed of the ball sensor's noise", Interval(0, 2**63, high_open=True), unsigned=True
    )
    sensor_delay: int = var(
        0,
        None,
        "latency of the ball sensor, communication steps",
        Interval(0, 1000, text="a whole number of steps in [0, 1000]"),
    )
    orientation_noise: float = var(
        0.0, "deg", "standard deviation of the sensed orientation's error about each world axis", Interval(0.0, 10.0)
    )

    def __post_init__(self) -> None:
        check(self)

    @property
    def ideal(self) -> bool:
        return self.sensor_noise == 0.0 and self.sensor_delay == 0 and self.orientation_noise == 0.0


BALL_Q_SENSED = Array("ball_q_sensed", "ball orientation quaternion as the sensor reports it (noise, latency)")
_NOISE = ("sensor_noise", "sensor_seed")  # the parameters an initial reading is calculated from, besides the truth


class SensorOutputs(NamedTuple):
    """The ball offset (m, world axes) and orientation (body to world, scalar first) as the sensor
    reports them."""

    xb_sensed: Annotated[
        float,
        Signal(
            "m",
            "ball centre relative to E, world x, as the ball sensor reports it (noise, latency)",
            initial=("xb0", *_NOISE),
        ),
    ]
    yb_sensed: Annotated[
        float,
        Signal(
            "m",
            "ball centre relative to E, world y, as the ball sensor reports it (noise, latency)",
            initial=("yb0", *_NOISE),
        ),
    ]
    ball_qw_sensed: Annotated[
        float, Signal("1", f"{BALL_Q_SENSED.description}, w", BALL_Q_SENSED, ("orientation_noise", "sensor_seed"))
    ] = 1.0
    ball_qx_sensed: Annotated[
        float,
        Signal(
            "1",
            "ball orientation quaternion as the sensor reports it, x",
            BALL_Q_SENSED,
            ("orientation_noise", "sensor_seed"),
        ),
    ] = 0.0
    ball_qy_sensed: Annotated[
        float,
        Signal(
            "1",
            "ball orientation quaternion as the sensor reports it, y",
            BALL_Q_SENSED,
            ("orientation_noise", "sensor_seed"),
        ),
    ] = 0.0
    ball_qz_sensed: Annotated[
        float,
        Signal(
            "1",
            "ball orientation quaternion as the sensor reports it, z",
            BALL_Q_SENSED,
            ("orientation_noise", "sensor_seed"),
        ),
    ] = 0.0


SENSOR_DOC = signal_docs(SensorOutputs)  # unit and description of each field


def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def gaussian_pair(seed: int, n: int) -> tuple[float, float]:
    """Two independent standard normal samples, a function of (seed, n) only."""
    a = _splitmix64(_splitmix64(seed) ^ (2 * n))
    b = _splitmix64(a ^ (2 * n + 1))
    u1 = ((a >> 11) + 1) * 2.0**-53  # in (0, 1]
    u2 = (b >> 11) * 2.0**-53  # in [0, 1)
    r = math.sqrt(-2.0 * math.log(u1))
    return r * math.cos(_TWO_PI * u2), r * math.sin(_TWO_PI * u2)


class Sensor:
    """The sensor's state: readings taken so far and those still in the pipe."""

    def __init__(self, params: SensorParams | None = None) -> None:
        self.params = params or SensorParams()
        self.samples = 0  # readings taken
        self.pipe: list[tuple] = []  # the last sensor_delay + 1 noisy readings (xb, yb, qw, qx, qy, qz), oldest first

    def read(self, xb: float, yb: float, q: tuple = orientation.IDENTITY) -> SensorOutputs:
        """Take the reading of the true offset (m) and orientation q at this sample and report the one due now."""
        p = self.params
        if p.ideal:
            self.samples += 1
            return SensorOutputs(xb, yb, *q)
        if p.sensor_noise > 0.0:
            nx, ny = gaussian_pair(p.sensor_seed, self.samples)
            xb, yb = xb + p.sensor_noise * nx, yb + p.sensor_noise * ny
        if p.orientation_noise > 0.0:
            stream, k = p.sensor_seed ^ _ORIENTATION_STREAM, math.radians(p.orientation_noise)
            (n1, n2), (n3, _) = gaussian_pair(stream, 2 * self.samples), gaussian_pair(stream, 2 * self.samples + 1)
            q = orientation.advance(q, (k * n1, k * n2, k * n3))
        self.samples += 1
        self.pipe.append((xb, yb, *q))
        if len(self.pipe) > p.sensor_delay + 1:
            del self.pipe[0]
        return SensorOutputs(*self.pipe[0])

    def to_dict(self) -> dict:
        return {"samples": self.samples, "pipe": [list(r) for r in self.pipe]}

    def restore(self, state: dict) -> None:
        """Go on from the state saved by to_dict (readings of offset only, as saved before the
        orientation was read, get the identity)."""
        self.samples = int(state["samples"])
        self.pipe = [tuple(float(v) for v in (*r, *orientation.IDENTITY[len(r) - 2 :])) for r in state["pipe"]]


__all__ = ["BALL_Q_SENSED", "SENSOR_DOC", "Sensor", "SensorOutputs", "SensorParams", "gaussian_pair"]
