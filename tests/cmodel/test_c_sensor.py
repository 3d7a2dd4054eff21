"""cmodel/sensor.c reads the ball as model/sensor.py does, bit for bit: the counter-based noise of
any seed and sample index (64-bit masking, 2 * n past 2**63), whole runs of readings with noise,
seeds 0, 1 and 2**63 - 1, latencies 0, 1 and 1000 (the ring of readings full and wrapped) and
orientation noise, a state saved as a plain copy of the struct and restored, and the refusals."""

import itertools
import math
import random

import pytest

from ballplate.model import orientation
from ballplate.model.sensor import Sensor, SensorParams, gaussian_pair
from helpers import cmodel

SEED = 20260614
SEEDS = [0, 1, 2**63 - 1]


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


def truths(r: random.Random, count: int) -> list[tuple[float, ...]]:
    """True readings (xb, yb, qw, qx, qy, qz): an offset that wanders and an orientation that turns."""
    q, xb, yb, rows = orientation.IDENTITY, 0.03, -0.02, []
    for _ in range(count):
        xb, yb = xb + r.gauss(0.0, 1e-3), yb + r.gauss(0.0, 1e-3)
        q = orientation.advance(q, tuple(r.gauss(0.0, 0.05) for _ in range(3)))
        rows.append((xb, yb, *q))
    return rows


def python_readings(params: SensorParams, rows, sensor: Sensor | None = None) -> list[tuple]:
    sensor = sensor or Sensor(params)
    return [cmodel.outcome(sensor.read, row[0], row[1], row[2:]) for row in rows]


def test_gaussian_pairs_are_pythons_for_any_seed_and_index(model):
    r = rng("gaussian")
    seeds = [*SEEDS, 2**64 - 1, 0x6F7269656E746174] + [r.getrandbits(64) for _ in range(40)]
    indices = [0, 1, 2, 2**31, 2**32 + 7, 2**62, 2**63 - 1, 2**63, 2**64 - 1] + [r.getrandbits(64) for _ in range(40)]
    indices += list(range(3, 200))
    pairs = list(itertools.product(seeds, indices))
    got = model.gaussian_pairs([s for s, _ in pairs], [n for _, n in pairs])
    expected = [x for s, n in pairs for x in gaussian_pair(s, n)]
    assert cmodel.same(got, expected)


CASES = list(itertools.product([0.0, 2e-3], SEEDS, [0, 1, 1000], [0.0, 2.5]))


@pytest.mark.parametrize(("noise", "seed", "delay", "orientation_noise"), CASES)
def test_a_run_of_readings_is_pythons(model, noise, seed, delay, orientation_noise):
    params = SensorParams(sensor_noise=noise, sensor_seed=seed, sensor_delay=delay, orientation_noise=orientation_noise)
    rows = truths(rng(f"run {noise} {seed} {delay} {orientation_noise}"), 2600)  # a pipe of 1001 wraps twice
    sensor = model.sensor(noise, seed, delay, orientation_noise)
    assert sensor.kind == cmodel.ERR_NONE
    got = sensor.read(rows)
    assert got.differences(python_readings(params, rows)) == []
    assert sensor.samples == len(rows)


def test_the_ideal_sensor_reports_the_truth_bit_for_bit(model):
    rows = [(0.1, -0.0, *q) for q in ((math.nan, 0.0, 1e-300, -5e-324), orientation.IDENTITY)]
    got = model.sensor(0.0, 1, 0, 0.0).read(rows)
    assert got.kinds == [0, 0] and all(cmodel.same(got.value(i), rows[i]) for i in range(2))


def test_a_state_saved_as_a_copy_of_the_struct_goes_on_as_the_pythons_restored_one(model):
    params = SensorParams(sensor_noise=1e-3, sensor_seed=7, sensor_delay=9, orientation_noise=1.0)
    rows = truths(rng("save"), 2000)
    sensor, python = model.sensor(1e-3, 7, 9, 1.0), Sensor(params)
    assert sensor.read(rows[:1500]).differences(python_readings(params, rows[:1500], python)) == []
    saved, saved_python = sensor.save(), python.to_dict()
    first = sensor.read(rows[1500:])
    assert first.differences(python_readings(params, rows[1500:], python)) == []
    sensor.restore(saved)
    restored = Sensor(params)
    restored.restore(saved_python)
    again = sensor.read(rows[1500:])
    assert again.differences(python_readings(params, rows[1500:], restored)) == []
    assert cmodel.same(again.values, first.values) and sensor.samples == 2000


def test_a_reading_refused_by_advance_leaves_the_sensor_as_the_python_leaves_it(model):
    # a zero quaternion turned by the orientation noise: advance divides by |q| = 0 (ZeroDivisionError)
    params = SensorParams(sensor_noise=1e-3, sensor_seed=3, sensor_delay=2, orientation_noise=1.0)
    rows = truths(rng("refused"), 10)
    rows[4] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    sensor = model.sensor(1e-3, 3, 2, 1.0)
    expected = python_readings(params, rows)
    assert [kind for _, kind, _ in expected].count(cmodel.ERR_ARITHMETIC) == 1
    assert sensor.read(rows).differences(expected) == []
    assert sensor.samples == 9


@pytest.mark.parametrize("delay", [-1, 1001, 2**40])
def test_a_latency_outside_its_range_is_refused_with_the_pythons_message(model, delay):
    with pytest.raises(ValueError) as refused:
        SensorParams(sensor_delay=delay)
    sensor = model.sensor(0.0, 1, delay, 0.0)
    assert (sensor.kind, sensor.message) == (cmodel.ERR_VALUE, str(refused.value))
