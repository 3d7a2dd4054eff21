"""cmodel/attitude.c computes what model/attitude.py computes, bit for bit, and refuses with the same
messages: APPROACHES and HEADINGS, leg_rotation, circle_rotation and loop_rotation (a radius of 0),
Loop.duration, _profile, position (every piece, before, between and after them, a piece of no time
reached at a negative t, an infinite arc), _timed (a speed or step of 0, a NaN step, an infinite
circle), _rho (math.sqrt's and **'s errors), sampled (every point; a step of 0, an infinite or NaN
piece, and the C's own bound on a piece's steps), check (margins and safety over the workspace, an
infinite board angle), candidates (their order, ties kept as the Python's stable sort keeps them,
a vertical axis's eight headings, no rotation, rotations beyond pi, each refusal) and plan (the
first safe loop, else the gentlest; None). The binding is tests/helpers/attitude_cases.py."""

import math
import random

import pytest

from ballplate.fmu import toolchain
from ballplate.model import attitude, schedule
from ballplate.model.pantograph import Geometry
from helpers import attitude_cases as cases
from helpers.cmodel import ERR_ARITHMETIC, ERR_VALUE, outcome, same

SEED = 20261225
R, SPEED, H = 0.02, 0.25, 0.01  # the controller's defaults: ball radius, loop speed, a step


@pytest.fixture(scope="module")
def lib(tmp_path_factory, c_toolchain):
    return cases.Lib(cases.compile_library(tmp_path_factory.mktemp("attitude") / "attitude_test.so", toolchain))


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


def random_rotation(r: random.Random, largest: float = math.pi) -> tuple[float, float, float]:
    axis = [r.gauss(0.0, 1.0) for _ in range(3)]
    n = math.sqrt(sum(a * a for a in axis))
    angle = r.uniform(0.0, largest)
    return tuple(a / n * angle for a in axis)


def random_loops(r: random.Random, count: int) -> list[attitude.Loop]:
    """Timed candidates of random rotations, and some made up field by field."""
    out = []
    for _ in range(count // 2):
        options = attitude.candidates(random_rotation(r), R, SPEED, H)
        out.append(options[r.randrange(len(options))])
    for _ in range(count - count // 2):
        a = r.uniform(-0.05, 0.05), r.uniform(-0.05, 0.05)
        leg = r.uniform(-0.05, 0.05), r.uniform(-0.05, 0.05)
        phi = r.uniform(-math.pi, math.pi)
        loop = attitude.Loop(
            *a, *leg, r.uniform(0.0, 0.05), r.choice((1.0, -1.0)), math.cos(phi), math.sin(phi), r.choice((1.0, 2.0))
        )
        out.append(attitude._timed(loop, r.uniform(0.05, 1.0), r.choice((0.01, 0.005, 0.02, 0.013))))
    return out


def test_approaches_headings_and_constants(lib):
    c = lib.constants()
    assert same(c[:32], [v for a in attitude.APPROACHES for v in a])
    assert same(c[32:48], [v for a in attitude.HEADINGS for v in a])
    assert c[48:50] == [attitude.STEPS_PER_TURN, attitude.PEAK]
    assert len(attitude.APPROACHES) * len(attitude.HEADINGS) * 3 * 2 * 2 * 2 * 2 == c[50]


def test_leg_and_circle_rotations(lib):
    r = rng("rotations")
    legs = [[r.gauss(0.0, 0.05), r.gauss(0.0, 0.05), r.uniform(0.005, 0.05)] for _ in range(200)]
    legs += [
        [0.0, -0.0, 0.02],
        [0.01, 0.02, 0.0],
        [0.01, 0.02, -0.0],
        [math.inf, math.nan, 0.02],
        [1e300, -1e300, 1e-300],
    ]
    assert lib.bulk("leg_rotation", legs, 3).differences([outcome(attitude.leg_rotation, *row) for row in legs]) == []
    circles = [
        [
            r.uniform(0.0, 0.1),
            r.choice((1.0, -1.0)),
            r.gauss(0.0, 1.0),
            r.gauss(0.0, 1.0),
            r.choice((1.0, 2.0, 3.0)),
            r.uniform(0.005, 0.05),
        ]
        for _ in range(200)
    ]
    circles += [
        [0.01, 1.0, 1.0, 0.0, 1.0, 0.0],
        [math.inf, -1.0, 0.0, 1.0, 2.0, 0.02],
        [0.01, 1.0, 1.0, 0.0, math.nan, 0.02],
        [0.0, -1.0, -0.0, 0.0, 1.0, 1e-320],
    ]
    expected = [outcome(attitude.circle_rotation, *row) for row in circles]
    assert lib.bulk("circle_rotation", circles, 3).differences(expected) == []


def test_loop_rotation(lib):
    r = rng("loop_rotation")
    loops = random_loops(r, 100)
    rows = [[*cases.loop_row(loop), r.choice((R, 0.015, 0.03))] for loop in loops]
    rows += [[*cases.loop_row(loops[0]), 0.0], [*cases.loop_row(loops[1]), -0.0]]  # radius 0: leg_rotation divides
    rows += [[*cases.loop_row(loops[2]._replace(turns=math.inf)), R]]  # an infinite angle: math domain error
    rows += [[*cases.loop_row(attitude.Loop(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0)), R]]  # a full turn about z
    expected = [outcome(lambda row: attitude.loop_rotation(cases.loop_of(row[:14]), row[14]), row) for row in rows]
    got = lib.bulk("loop_rotation", rows, 4)
    assert got.differences(expected) == []
    assert {k for _, k, _ in expected} == {0, ERR_ARITHMETIC, ERR_VALUE}


def test_duration_and_profile(lib):
    r = rng("duration")
    loops = random_loops(r, 40) + [attitude.Loop(*[0.0] * 9, times=(1e308, 1e308, -1e308, 0.1, 5e-324))]
    got = lib.bulk("duration", [cases.loop_row(loop) for loop in loops], 1)
    assert got.differences([(loop.duration, 0, "") for loop in loops], to_row=lambda v: [v]) == []
    us = [[r.uniform(-0.5, 1.5)] for _ in range(500)] + [
        [0.0],
        [-0.0],
        [1.0],
        [0.5],
        [1e-300],
        [math.inf],
        [-math.inf],
        [math.nan],
        [1e103],
    ]
    assert (
        lib.bulk("profile", us, 1).differences([(attitude._profile(u), 0, "") for (u,) in us], to_row=lambda v: [v])
        == []
    )


def times_to_try(loop: attitude.Loop, r: random.Random) -> list[float]:
    total = loop.duration
    edges, t = [], 0.0
    for d in loop.times:
        edges += [t, t + d, math.nextafter(t + d, -math.inf), t + 0.5 * d]
        t += d
    return [r.uniform(-0.1, total + 0.1) for _ in range(20)] + edges + [total, -0.0, math.inf, -math.inf, math.nan]


def test_position(lib):
    r = rng("position")
    loops = random_loops(r, 60)
    rows = [[*cases.loop_row(loop), t] for loop in loops for t in times_to_try(loop, r)]
    # a piece of no time reached at a negative t (t / 0.0), an arc swept infinitely far (math.cos(inf))
    no_time = loops[0]._replace(times=(0.0, 0.5, 1.0, 0.5, 0.0))
    rows += [[*cases.loop_row(no_time), -0.25], [*cases.loop_row(no_time), 0.0], [*cases.loop_row(no_time), 2.0]]
    infinite = loops[1]._replace(turns=math.inf, times=(0.0, 0.0, 1.0, 0.0, 0.0))
    rows += [[*cases.loop_row(infinite), 0.5], [*cases.loop_row(infinite), 0.0]]
    expected = [outcome(lambda row: attitude.position(cases.loop_of(row[:14]), row[14]), row) for row in rows]
    assert lib.bulk("position", rows, 2).differences(expected) == []
    assert {k for _, k, _ in expected} == {0, ERR_ARITHMETIC, ERR_VALUE}


def test_timed(lib):
    r = rng("timed")
    raw = [loop._replace(times=(0.0,) * 5) for loop in random_loops(r, 80)]
    rows = [
        [*cases.loop_row(loop), r.choice((SPEED, 0.05, 1.0, 3.0)), r.choice((H, 0.005, 0.02, 0.0137, 1e-5))]
        for loop in raw
    ]
    base = raw[0]
    rows += [
        [*cases.loop_row(base), 0.0, H],  # a speed of 0: ZeroDivisionError
        [*cases.loop_row(base), SPEED, 0.0],  # a step of 0
        [*cases.loop_row(base), SPEED, math.nan],  # math.ceil(nan)
        [*cases.loop_row(base), math.inf, H],  # no time for any piece
        [*cases.loop_row(base), SPEED, math.inf],
        [*cases.loop_row(base), SPEED, -H],  # pieces of negative time (and -0.0)
        [*cases.loop_row(base), -SPEED, H],
        [*cases.loop_row(base._replace(radius=math.inf)), SPEED, H],  # math.ceil(inf)
        [*cases.loop_row(base._replace(turns=math.nan)), SPEED, H],  # no circle time: nan > 0 is False
        [
            *cases.loop_row(base._replace(ax=0.0, ay=0.0, lx=0.0, ly=-0.0, radius=0.0)),
            0.0,
            H,
        ],  # nothing to fly: no division
        [*cases.loop_row(base._replace(ax=1e300)), SPEED, 1e-300],  # a count beyond int64: the float still exact
        [*cases.loop_row(base), SPEED, 5e-324],
    ]
    expected = [
        outcome(lambda row: cases.loop_row(attitude._timed(cases.loop_of(row[:14]), row[14], row[15])), row)
        for row in rows
    ]
    assert lib.bulk("timed", rows, 14).differences(expected) == []
    assert {k for _, k, _ in expected} == {0, ERR_ARITHMETIC, ERR_VALUE}


def test_rho(lib):
    r = rng("rho")
    rows = [[r.uniform(0.0, 2.0 * math.pi), r.choice((1, 2, 3))] for _ in range(300)]
    rows += [[0.0, 1], [-0.0, 2], [1e-300, 1], [2.0 * math.pi, 1], [-1.0, 1], [-4.0 * math.pi, 1], [-5.0 * math.pi, 2]]
    rows += [[1e200, 1], [1e155, 2], [math.inf, 1], [-math.inf, 1], [math.nan, 1]]
    expected = [outcome(attitude._rho, angle, int(turns)) for angle, turns in rows]
    assert lib.bulk("rho", rows, 1).differences(expected, to_row=lambda v: [v]) == []
    assert {k for _, k, _ in expected} == {0, ERR_ARITHMETIC, ERR_VALUE}


def compare_sampled(lib, loop, h):
    want = outcome(attitude.sampled, loop, h)
    got = lib.sampled(loop, h)
    assert got[1:] == want[1:], (loop, h)
    if want[0] is not None:
        assert len(got[0]) == len(want[0]) and all(same(a, b) for a, b in zip(got[0], want[0])), (loop, h)
    return want


def test_sampled(lib):
    r = rng("sampled")
    for loop in random_loops(r, 40):
        for h in (H, 0.007, 0.0301, loop.times[2] / 3.0 if loop.times[2] else H):
            compare_sampled(lib, loop, h)
    base = random_loops(r, 2)[1]
    kinds = set()
    for loop, h in (
        (base, 0.0),  # ZeroDivisionError
        (base, -H),  # every piece's count negative: only the start
        (base, math.inf),  # every count 0
        (base._replace(times=(0.1, math.inf, 0.1, 0.1, 0.1)), H),  # round(inf)
        (base._replace(times=(0.1, 0.1, math.nan, 0.1, 0.1)), H),  # round(nan)
        (base._replace(times=(0.1, -0.5, 0.1, 0.0, 0.1)), H),
        (base._replace(turns=math.inf), H),  # math.cos(inf) on the circle's first point
        (base._replace(times=(0.015, 0.025, 0.035, 0.045, 0.005)), H),  # counts rounded half to even
    ):
        kinds.add(compare_sampled(lib, loop, h)[1])
    assert kinds == {0, ERR_ARITHMETIC, ERR_VALUE}


def test_sampled_refuses_a_count_beyond_int64(lib):
    """Where the Python would make more points than memory holds, the C refuses, naming the count."""
    loop = attitude.Loop(*[0.0] * 9, times=(1e300, 0.0, 0.0, 0.0, 0.0))
    got = lib.sampled(loop, 1.0, capacity=1)
    assert got == (None, ERR_VALUE, "sampled: round(1e+300) steps of a piece: beyond the C's int64")


def test_check(lib):
    r = rng("check")
    g = Geometry()
    limits = (
        schedule.Limits(),
        schedule.Limits(safe_margin=0.5, ball_edge=0.1, max_board_speed=0.3),
        schedule.Limits(safe_margin=0.0, max_joint_speed=1e3, max_board_speed=1e3),
    )
    rows, expected = [], []
    for loop in random_loops(r, 60):
        for _ in range(3):
            e0 = (r.uniform(-0.15, 0.15), 0.35 + r.uniform(-0.15, 0.3))
            z0 = (r.uniform(-0.14, 0.14), r.uniform(-0.14, 0.14))
            lim = r.choice(limits)
            theta, h = r.uniform(-10.0, 10.0), r.choice((H, 0.005, 0.02))
            rows.append(
                [
                    *cases.loop_row(loop),
                    *cases.geometry_row(g),
                    *cases.schedule_cases.limits_row(lim),
                    *e0,
                    *z0,
                    theta,
                    h,
                ]
            )
            expected.append(outcome(lambda *a: cases.choice_row(attitude.check(*a)), loop, g, lim, e0, z0, theta, h))
    loop = rows[0][:14]
    edges = [  # a singular start, unreachable ones, an infinite board angle, a step of 0 (sampled's first)
        ((0.0, 0.0), (0.0, 0.0), 0.0, H),
        ((g.d, 0.0), (0.0, 0.0), 0.0, H),
        ((0.0, 2.0 * g.l), (0.0, 0.0), 0.0, H),
        ((0.0, 0.35), (0.0, 0.0), math.inf, H),
        ((0.0, 0.35), (0.0, 0.0), math.inf, 0.0),
        ((0.0, 0.35), (math.nan, 0.0), 1.0, H),
        ((0.0, 0.35), (0.13, -0.13), -0.0, H),
    ]
    for e0, z0, theta, h in edges:
        rows.append([*loop, *cases.geometry_row(g), *cases.schedule_cases.limits_row(limits[0]), *e0, *z0, theta, h])
        expected.append(
            outcome(
                lambda *a: cases.choice_row(attitude.check(*a)), cases.loop_of(loop), g, limits[0], e0, z0, theta, h
            )
        )
    got = lib.bulk("check", rows, 16)
    assert got.differences(expected) == []
    assert {k for _, k, _ in expected} == {0, ERR_ARITHMETIC, ERR_VALUE}
    assert {v[-1] for v, k, _ in expected if k == 0} == {0.0, 1.0}  # safe and unsafe paths both


def compare_candidates(lib, rotation, r=R, speed=SPEED, h=H):
    want = outcome(attitude.candidates, rotation, r, speed, h)
    got = lib.candidates(rotation, r, speed, h)
    assert got[1:] == want[1:], (rotation, r, speed, h)
    if want[0] is not None:
        assert len(got[0]) == len(want[0]), rotation
        for k, (a, b) in enumerate(zip(got[0], want[0])):
            assert same(cases.loop_row(a), cases.loop_row(b)), (rotation, k)
    return want


def test_candidates_in_the_pythons_order(lib):
    r = rng("candidates")
    counts = set()
    for _ in range(12):
        counts.add(len(compare_candidates(lib, random_rotation(r))[0]))
    for rotation in (
        (0.0, 0.0, 1.0),  # a vertical axis: the eight headings where no approach tilts it
        (0.0, 0.0, -math.pi),
        (math.pi, 0.0, 0.0),
        (0.0, -math.pi, 0.0),
        (1e-3, 0.0, 0.0),
        (1e-11, 0.0, 0.0),
        (0.0, 5e-13, 0.0),  # no rotation: []
        (0.0, 0.0, 0.0),
        (math.nan, 0.0, 0.0),  # theta NaN is not < 1e-12: loops of NaN
        (0.0, math.inf, 0.0),
    ):
        counts.add(len(compare_candidates(lib, rotation)[0] or []))
    for r_, speed, h in ((0.03, 1.0, 0.005), (0.01, 0.05, 0.02), (R, SPEED, 1e-4)):
        compare_candidates(lib, random_rotation(r), r_, speed, h)
    assert 0 in counts and max(counts) > 768


def test_candidates_refusals(lib):
    kinds = set()
    for rotation, r, speed, h in (
        ((0.0, 0.0, 4.0), R, SPEED, H),  # 2 pi - theta < 0: math.sqrt of a negative number
        ((0.0, 0.0, 10.0), R, SPEED, H),
        ((0.3, 0.2, 0.1), 0.0, SPEED, H),  # leg_rotation's division
        ((0.3, 0.2, 0.1), R, 0.0, H),  # _timed's
        ((0.3, 0.2, 0.1), R, SPEED, 0.0),
        ((0.3, 0.2, 0.1), R, SPEED, math.nan),  # math.ceil(nan)
        ((0.3, 0.2, 0.1), math.inf, SPEED, H),  # a ball of infinite radius: no error, loops of NaN
        ((1e200, 0.0, 0.0), R, SPEED, H),  # ** overflows
    ):
        kinds.add(compare_candidates(lib, rotation, r, speed, h)[1])
    assert kinds == {0, ERR_ARITHMETIC, ERR_VALUE}


def compare_plan(lib, *args):
    want = outcome(attitude.plan, *args)
    got = lib.plan(*args)
    assert got[1:] == want[1:], args
    assert (got[0] is None) == (want[0] is None), args
    if want[0] is not None:
        assert same(cases.choice_row(got[0]), cases.choice_row(want[0])), args
    return want


def test_plan(lib):
    r = rng("plan")
    g = Geometry()
    outcomes = []
    for j in range(10):
        rotation = random_rotation(r)
        e0 = (r.uniform(-0.1, 0.1), 0.35 + r.uniform(-0.1, 0.1))
        z0 = (r.uniform(-0.03, 0.03), r.uniform(-0.03, 0.03))
        lim = schedule.Limits() if j % 3 else schedule.Limits(safe_margin=0.6, ball_edge=0.1)
        outcomes.append(compare_plan(lib, rotation, R, g, lim, e0, z0, r.uniform(-1.0, 1.0), SPEED, H))
    # near the edge of the board and of the workspace: no loop is safe, the gentlest is chosen
    outcomes.append(
        compare_plan(
            lib, (0.0, 2.0, 0.5), R, g, schedule.Limits(safe_margin=0.99), (0.0, 0.35), (0.0, 0.0), 0.0, SPEED, H
        )
    )
    outcomes.append(
        compare_plan(lib, (1.0, 0.0, 0.0), R, g, schedule.Limits(), (0.2, 0.25), (0.12, 0.0), 0.4, SPEED, H)
    )
    assert {w[0].safe for w in outcomes if w[0] is not None} == {True, False}
    assert compare_plan(lib, (0.0, 0.0, 1e-13), R, g, schedule.Limits(), (0.0, 0.35), (0.0, 0.0), 0.0, SPEED, H) == (
        None,
        0,
        "",
    )
    # refusals: check's math.cos(inf) at the first candidate, candidates' division
    for args in (
        ((0.5, 0.0, 0.0), R, g, schedule.Limits(), (0.0, 0.35), (0.0, 0.0), math.inf, SPEED, H),
        ((0.5, 0.0, 0.0), 0.0, g, schedule.Limits(), (0.0, 0.35), (0.0, 0.0), 0.0, SPEED, H),
    ):
        assert compare_plan(lib, *args)[1] != 0
