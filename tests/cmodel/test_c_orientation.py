"""cmodel/orientation.c computes the ball's orientation as model/orientation.py does, bit for bit,
and raises where it raises (a float division by zero, math.sin and math.cos of an infinite angle)
with the same message: each function on seeded random quaternions (unit, not unit, of either sign)
and vectors of many magnitudes, at the thresholds of its series (angles of 1e-8, vectors of
1e-12), and on zeros, infinities and NaNs."""

import math
import random

import pytest

from ballplate.model import orientation
from helpers import cmodel

SEED = 20260613
SPECIAL = [0.0, -0.0, math.nan, math.inf, -math.inf, 1e-300, 1e300, 5e-324, 1.0, -1.0]


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


def unit(r: random.Random) -> tuple[float, ...]:
    q = [r.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(x * x for x in q))
    return tuple(x / n for x in q)


def quaternions(r: random.Random, count: int) -> list[tuple[float, ...]]:
    """Unit quaternions, near-unit ones (a step's rounding), any 4-vectors, tiny vector parts (the
    series of rotation_vector), a negative, zero or NaN scalar part, special values."""
    found = []
    for _ in range(count):
        kind = r.random()
        if kind < 0.4:
            found.append(unit(r))
        elif kind < 0.55:
            found.append(tuple(x * (1.0 + r.uniform(-1e-15, 1e-15)) for x in unit(r)))
        elif kind < 0.7:
            found.append(tuple(r.uniform(-3.0, 3.0) for _ in range(4)))
        elif kind < 0.85:
            tiny = 10.0 ** r.uniform(-16.0, -10.0)
            found.append((r.choice([1.0, -1.0, 0.5, 0.0, -0.0]), *(tiny * r.uniform(-1, 1) for _ in range(3))))
        else:
            found.append(tuple(r.choice(SPECIAL + [r.uniform(-1, 1)]) for _ in range(4)))
    return found + [(0.0, 0.0, 0.0, 0.0), orientation.IDENTITY, (-1.0, 0.0, 0.0, 0.0)]


def vectors(r: random.Random, count: int) -> list[tuple[float, float, float]]:
    """3-vectors of magnitudes 1e-14 to 1e3, around |v| = 1e-8, axis-aligned, and special values."""
    found = []
    for _ in range(count):
        kind = r.random()
        if kind < 0.5:
            size = 10.0 ** r.uniform(-14.0, 3.0)
            found.append(tuple(size * r.gauss(0.0, 1.0) for _ in range(3)))
        elif kind < 0.75:
            v = [r.gauss(0.0, 1.0) for _ in range(3)]
            n = math.sqrt(sum(x * x for x in v))
            size = 1e-8 * (1.0 + r.choice([0.0, 1e-16, -1e-16, 2e-16, -2e-16, r.uniform(-1e-6, 1e-6)]))
            found.append(tuple(size * x / n for x in v))
        elif kind < 0.85:
            found.append(tuple(r.choice([0.0, -0.0, r.uniform(-2.0, 2.0)]) for _ in range(3)))
        else:
            found.append(tuple(r.choice(SPECIAL + [r.uniform(-1, 1)]) for _ in range(3)))
    return found + [(0.0, 0.0, 0.0), (1e-8, 0.0, 0.0), (math.nextafter(1e-8, 0.0), 0.0, 0.0), (1e200, 1e200, 0.0)]


def compare(model, name: str, function, rows: list[tuple], to_row=tuple) -> list[str]:
    """What differs between the C operation `name` and the Python `function` on the rows."""
    expected = [cmodel.outcome(function, *row) for row in rows]
    flat_rows = [[float(v) for part in row for v in (part if isinstance(part, tuple) else (part,))] for row in rows]
    return model.orientation(name, flat_rows).differences(expected, to_row)


def scalar(x: float) -> tuple[float]:
    return (x,)


def test_the_constants_are_the_pythons(model):
    assert cmodel.same(model.orientation("COMMUTATOR_WEIGHT", [()]).value(0)[:1], [orientation.COMMUTATOR_WEIGHT])
    assert cmodel.same(model.orientation("IDENTITY", [()]).value(0), orientation.IDENTITY)


@pytest.mark.parametrize("name", ["angular_velocity", "integral_of_omega"])
def test_velocity_and_its_integral_are_pythons_and_divide_by_zero_as_python_does(model, name):
    r = rng(name)
    rows = [(*v, r.choice([0.02, r.uniform(1e-3, 1.0), 0.0, -0.0, math.inf, math.nan])) for v in vectors(r, 8000)]
    assert compare(model, name, getattr(orientation, name), rows) == []
    assert any(row[3] == 0.0 for row in rows)


def test_commutator_term_is_pythons(model):
    r = rng("commutator")
    vs = vectors(r, 9000)
    rows = [
        (vs[3 * k], vs[3 * k + 1], vs[3 * k + 2], r.choice([1e-3, r.uniform(0, 0.01), math.inf])) for k in range(3000)
    ]
    assert compare(model, "commutator_term", orientation.commutator_term, rows) == []


def test_from_rotation_vector_is_pythons_on_both_sides_of_its_series(model):
    r = rng("from rotation vector")
    rows = vectors(r, 20000)
    assert compare(model, "from_rotation_vector", orientation.from_rotation_vector, rows) == []


@pytest.mark.parametrize("name", ["multiply", "angle_between", "tilt_between"])
def test_products_and_angles_of_two_quaternions_are_pythons(model, name):
    r = rng(name)
    qs = quaternions(r, 20000)
    rows = list(zip(qs, qs[::-1]))
    to_row = tuple if name == "multiply" else scalar
    assert compare(model, name, getattr(orientation, name), rows, to_row) == []


@pytest.mark.parametrize("name", ["normalised", "conjugate", "rotation_vector", "body_z"])
def test_functions_of_one_quaternion_are_pythons(model, name):
    qs = quaternions(rng(name), 20000)
    assert compare(model, name, getattr(orientation, name), [(q,) for q in qs]) == []


def test_normalised_and_rotation_vector_divide_by_zero_where_python_does(model):
    rows = [((0.0, 0.0, 0.0, 0.0),), ((0.0, 1e-13, 0.0, 0.0),), ((-0.0, 0.0, 0.0, 0.0),), ((1.0, 0.0, 0.0, 0.0),)]
    for name in ("normalised", "rotation_vector"):
        expected = [cmodel.outcome(getattr(orientation, name), *row) for row in rows]
        assert {kind for _, kind, _ in expected} == {cmodel.ERR_NONE, cmodel.ERR_ARITHMETIC}
        assert compare(model, name, getattr(orientation, name), rows) == []


def test_advance_is_pythons_and_refuses_an_infinite_angle_as_python_does(model):
    r = rng("advance")
    qs, vs = quaternions(r, 20000), vectors(r, 20000)
    rows = list(zip(qs, vs)) + [((1.0, 0.0, 0.0, 0.0), (math.inf, 0.0, 0.0)), ((0.0, 0.0, 0.0, 0.0), (0.1, 0.0, 0.0))]
    expected = [cmodel.outcome(orientation.advance, *row) for row in rows]
    assert {cmodel.ERR_VALUE, cmodel.ERR_ARITHMETIC} <= {kind for _, kind, _ in expected}
    assert compare(model, "advance", orientation.advance, rows) == []


def test_advance_over_a_whole_run_of_small_rotations_is_pythons(model):
    # a chain: each result is the next input, as the plant's orientation goes
    r = rng("advance chain")
    q, rows = orientation.IDENTITY, []
    for _ in range(5000):
        v = tuple(r.gauss(0.0, 0.02) for _ in range(3))
        rows.append((q, v))
        q = orientation.advance(q, v)
    assert compare(model, "advance", orientation.advance, rows) == []


def test_rotate_is_pythons(model):
    r = rng("rotate")
    rows = list(zip(quaternions(r, 20000), vectors(r, 20000)))
    assert compare(model, "rotate", orientation.rotate, rows) == []


def opposite_and_parallel_goals(r: random.Random) -> list[tuple]:
    """Goals whose body z axis is q's (parallel), or opposite to it, about a horizontal or the
    vertical axis (the fallback axis (1, 0, 0) where q's body z is vertical)."""
    rows = []
    for _ in range(300):
        q = unit(r)
        spin = orientation.from_rotation_vector(0.0, 0.0, r.uniform(-3, 3))
        body = orientation.body_z(q)
        axis = (body[1], -body[0], 0.0) if math.hypot(body[0], body[1]) > 1e-9 else (1.0, 0.0, 0.0)
        n = math.sqrt(sum(a * a for a in axis))
        flip = orientation.from_rotation_vector(*(math.pi * a / n for a in axis))
        rows += [(q, tuple(orientation.multiply(q, spin)), 1.0), (q, tuple(orientation.multiply(flip, q)), 1.0)]
    rows += [(orientation.IDENTITY, (0.0, 1.0, 0.0, 0.0), 1.0), (orientation.IDENTITY, orientation.IDENTITY, 1.0)]
    return rows


@pytest.mark.parametrize("tilt_only", [False, True])
def test_rotation_to_is_pythons(model, tilt_only):
    r = rng(f"rotation to {tilt_only}")
    qs, goals = quaternions(r, 15000), [unit(r) for _ in range(15000)]
    rows = [(q, goal, float(tilt_only)) for q, goal in zip(qs, goals)]
    rows += [(q, goal, float(tilt_only)) for q, goal, _ in opposite_and_parallel_goals(r)]

    def python(q, goal, flag):
        return orientation.rotation_to(q, goal, bool(flag))

    assert compare(model, "rotation_to", python, rows) == []
