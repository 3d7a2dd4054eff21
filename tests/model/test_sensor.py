"""Ball sensor: ideal by default, seeded noise of the stated size, whole-step latency, restorable."""

import math

import numpy as np
import pytest

from ballplate.model import orientation
from ballplate.model.sensor import Sensor, SensorParams, gaussian_pair

TRUE = [(0.01 * k, -0.002 * k) for k in range(50)]
TURNING = [orientation.from_rotation_vector(0.1 * k, -0.05 * k, 0.02 * k) for k in range(50)]


def readings(params, values=TRUE):
    """The offsets the sensor reports."""
    sensor = Sensor(params)
    return [tuple(sensor.read(x, y)[:2]) for x, y in values]


def attitudes(params, values=TURNING):
    """The orientations the sensor reports of a ball at rest at E turning through `values`."""
    sensor = Sensor(params)
    return [tuple(sensor.read(0.0, 0.0, q)[2:]) for q in values]


def test_the_ideal_sensor_reports_the_true_offset_bit_for_bit():
    assert readings(SensorParams()) == TRUE


def test_the_ideal_sensor_reports_the_true_orientation_bit_for_bit():
    assert attitudes(SensorParams()) == [tuple(q) for q in TURNING]


def test_orientation_noise_is_a_rotation_of_the_stated_size_about_each_world_axis_and_unbiased():
    n, sigma = 20000, 0.1  # deg
    q = TURNING[7]
    err = np.array(
        [
            orientation.rotation_vector(orientation.multiply(r, orientation.conjugate(q)))
            for r in attitudes(SensorParams(orientation_noise=sigma, sensor_seed=5), [q] * n)
        ]
    )
    assert abs(err.std(axis=0) / math.radians(sigma) - 1).max() < 0.03  # the std's standard error is 0.5 %
    assert abs(err.mean(axis=0)).max() < 4 * math.radians(sigma) / np.sqrt(n)
    assert abs(np.corrcoef(err.T) - np.eye(3)).max() < 0.03


def test_orientation_noise_leaves_the_offset_noise_as_it_is():
    plain = SensorParams(sensor_noise=1e-4, sensor_seed=9)
    assert readings(plain) == readings(SensorParams(sensor_noise=1e-4, sensor_seed=9, orientation_noise=0.5))


def test_latency_delays_the_orientation_with_the_offset():
    sensor = Sensor(SensorParams(sensor_delay=2))
    r = [sensor.read(x, y, q) for (x, y), q in zip(TRUE, TURNING)]
    assert [tuple(v) for v in r[2:]] == [(*TRUE[k], *TURNING[k]) for k in range(len(TRUE) - 2)]


def test_a_sensor_state_saved_before_orientations_were_read_restores_with_the_identity():
    sensor = Sensor(SensorParams(sensor_delay=1))
    sensor.restore({"samples": 3, "pipe": [[0.01, 0.02]]})
    assert tuple(sensor.read(0.0, 0.0, TURNING[3])) == (0.01, 0.02, *orientation.IDENTITY)


def test_noise_is_reproducible_from_its_seed_and_differs_between_seeds():
    a, b = (
        readings(SensorParams(sensor_noise=1e-4, sensor_seed=7)),
        readings(SensorParams(sensor_noise=1e-4, sensor_seed=7)),
    )
    assert a == b
    assert a != readings(SensorParams(sensor_noise=1e-4, sensor_seed=8))


def test_noise_has_the_stated_standard_deviation_and_no_bias():
    n, sigma = 40000, 1e-4
    err = np.array([r for r in readings(SensorParams(sensor_noise=sigma, sensor_seed=3), [(0.0, 0.0)] * n)])
    assert abs(err.std(axis=0) / sigma - 1).max() < 0.02  # the std's standard error is 0.35 %
    assert abs(err.mean(axis=0)).max() < 4 * sigma / np.sqrt(n)
    assert abs(np.corrcoef(err[:, 0], err[:, 1])[0, 1]) < 0.02
    assert abs(np.corrcoef(err[:-1, 0], err[1:, 0])[0, 1]) < 0.02  # white


def test_gaussian_pairs_depend_on_the_seed_and_the_sample_only():
    assert gaussian_pair(5, 123) == gaussian_pair(5, 123)
    assert gaussian_pair(5, 123) != gaussian_pair(5, 124)


@pytest.mark.parametrize("delay", [1, 3])
def test_latency_reports_the_reading_of_delay_steps_ago_and_the_first_one_until_then(delay):
    r = readings(SensorParams(sensor_delay=delay))
    assert r[: delay + 1] == [TRUE[0]] * (delay + 1)
    assert r[delay:] == TRUE[: len(TRUE) - delay]


def test_a_restored_sensor_continues_exactly_as_the_original():
    params = SensorParams(sensor_noise=1e-3, sensor_seed=11, sensor_delay=2)
    original = Sensor(params)
    first = [tuple(original.read(x, y)[:2]) for x, y in TRUE[:20]]
    copy = Sensor(params)
    copy.restore(original.to_dict())
    assert [copy.read(x, y) for x, y in TRUE[20:]] == [original.read(x, y) for x, y in TRUE[20:]]
    assert copy.to_dict() == original.to_dict()
    assert first == readings(params, TRUE[:20])


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(sensor_noise=-1e-3),
        dict(sensor_noise=float("inf")),
        dict(sensor_delay=-1),
        dict(sensor_seed=-1),
        dict(orientation_noise=-0.1),
        dict(orientation_noise=math.nan),
        dict(orientation_noise=11.0),
    ],
)
def test_a_sensor_setting_out_of_range_is_a_clear_error(kwargs):
    with pytest.raises(ValueError, match="must be"):
        SensorParams(**kwargs)
