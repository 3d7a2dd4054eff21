"""cmodel/pantograph.c computes the pantograph as model/pantograph.py does, bit for bit, and refuses
what it refuses with the same exception kind and message: seeded random angles and points over the
workspace and beyond it, its edges (elbows 2 l apart, the arms' roots, near-singular poses), the
non-finite values, and the rule across the geometry's fields."""

import math
import random

import pytest

from ballplate.model import pantograph
from ballplate.model.pantograph import Geometry, Pose
from helpers import cmodel

SEED = 20260612
GEOMETRIES = [Geometry(), Geometry(0.238, 0.0), Geometry(1.0, 1.9), Geometry(0.05, 0.001), Geometry(3.0, 0.5)]
NON_FINITE = [math.nan, math.inf, -math.inf]


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


def random_geometries(r: random.Random, count: int) -> list[Geometry]:
    """Random geometries (the Python's check of each is slow: tests choose among a few hundred)."""
    found = []
    for _ in range(count):
        l = r.choice([0.238, r.uniform(0.03, 2.0)])
        found.append(Geometry(l, r.choice([0.05, 0.0, r.uniform(0.0, 1.99 * l)])))
    return found


POOL = random_geometries(random.Random(SEED), 300)


def random_geometry(r: random.Random) -> Geometry:
    return r.choice(POOL)


def check_forward(model, cases: list[tuple[Geometry, float, float]], expected: list | None = None) -> list[str]:
    got = model.forward([(g.l, g.d, q1, q2) for g, q1, q2 in cases])
    return got.differences(expected or [cmodel.outcome(pantograph.forward, g, q1, q2) for g, q1, q2 in cases])


def edge_angles(g: Geometry, q1: float, r: random.Random) -> list[float]:
    """Angles q2 where the linkage just closes for this q1 (elbows 2 l apart: found by bisection on
    the Python's forward), and their neighbours one and a few units in the last place away."""

    def closes(q2):
        return pantograph.forward_or_none(g, q1, q2) is not None

    found = []
    lo, hi = q1 - math.pi, q1 + math.pi
    grid = [lo + (hi - lo) * k / 64 for k in range(65)]
    for a, b in zip(grid, grid[1:]):
        if closes(a) == closes(b):
            continue
        inside, outside = (a, b) if closes(a) else (b, a)
        for _ in range(80):
            mid = 0.5 * (inside + outside)
            inside, outside = (mid, outside) if closes(mid) else (inside, mid)
        for x in (inside, outside):
            found.append(x)
            for k in range(1, 4):
                found += [x + k * math.ulp(x), x - k * math.ulp(x), x + r.uniform(-1e-9, 1e-9)]
    return found


def test_forward_is_pythons_over_the_workspace_and_beyond(model):
    r = rng("forward")
    cases = [(random_geometry(r), r.uniform(-7.0, 7.0), r.uniform(-7.0, 7.0)) for _ in range(20000)]
    cases += [(g, r.uniform(-4.0, 4.0), r.uniform(-4.0, 4.0)) for g in GEOMETRIES for _ in range(3000)]
    expected = [cmodel.outcome(pantograph.forward, *c) for c in cases]
    assert sum(kind == cmodel.ERR_KINEMATICS for _, kind, _ in expected) > 3000
    assert check_forward(model, cases, expected) == []


def test_forward_is_pythons_where_the_elbows_are_2_l_apart(model):
    r = rng("forward edge")
    cases = []
    for g in GEOMETRIES:
        for _ in range(12):
            q1 = r.uniform(-math.pi, math.pi)
            cases += [(g, q1, q2) for q2 in edge_angles(g, q1, r)]
    expected = [cmodel.outcome(pantograph.forward, *c) for c in cases]
    assert min(p.margin for p, _, _ in expected if p is not None) < 1e-6  # near-singular poses are among them
    assert check_forward(model, cases, expected) == []


def test_forward_refuses_coinciding_elbows_as_python_does(model):
    # d = 0 and q1 == q2: the elbows coincide (c_sq == 0)
    cases = [(Geometry(0.238, 0.0), q, q) for q in (0.0, 1.0, -2.5, math.pi)]
    assert {cmodel.outcome(pantograph.forward, *c)[1] for c in cases} == {cmodel.ERR_KINEMATICS}
    assert check_forward(model, cases) == []


def test_forward_refuses_angles_that_are_not_finite_as_python_does(model):
    # a NaN angle: the links cannot meet (KinematicsError); an infinite one: math.cos raises ValueError
    values = [*NON_FINITE, 1.0, -0.0]
    cases = [(Geometry(), a, b) for a in values for b in values]
    kinds = {cmodel.outcome(pantograph.forward, *c)[1] for c in cases}
    assert kinds == {cmodel.ERR_NONE, cmodel.ERR_KINEMATICS, cmodel.ERR_VALUE}
    assert check_forward(model, cases) == []


def test_forward_or_none_catches_kinematics_errors_only(model):
    r = rng("forward or none")
    cases = [(random_geometry(r), r.uniform(-7.0, 7.0), r.uniform(-7.0, 7.0)) for _ in range(5000)]
    values = [*NON_FINITE, 0.5]
    cases += [(Geometry(), a, b) for a in values for b in values]
    got = model.forward([(g.l, g.d, q1, q2) for g, q1, q2 in cases], or_none=True)
    expected = [cmodel.outcome(pantograph.forward_or_none, *c) for c in cases]
    assert got.found == [int(v is not None) for v, kind, _ in expected]
    assert 0 < sum(got.found) < len(cases) and cmodel.ERR_VALUE in got.kinds
    # the pose where there is one, the ValueError the Python does not catch, and no error else
    assert got.differences(expected) == []


def test_inverse_is_pythons_inside_and_outside_the_reach(model):
    r = rng("inverse")
    cases = []
    for _ in range(30000):
        g = random_geometry(r)
        cases.append((g, r.uniform(-2.5 * g.l, 2.5 * g.l + g.d), r.uniform(-2.5 * g.l, 2.5 * g.l)))
    expected = [cmodel.outcome(pantograph.inverse, *c) for c in cases]
    assert sum(kind == cmodel.ERR_KINEMATICS for _, kind, _ in expected) > 5000
    assert model.inverse([(g.l, g.d, x, y) for g, x, y in cases]).differences(expected) == []


def test_inverse_is_pythons_at_the_edges_of_the_reach(model):
    # at the roots (distance 0), at 2 l from either root and a few units in the last place either side
    r = rng("inverse edge")
    cases = []
    for g in GEOMETRIES:
        cases += [(g, 0.0, 0.0), (g, g.d, 0.0), (g, -0.0, -0.0), (g, 0.5 * g.d, 0.0)]
        for _ in range(200):
            a, root = r.uniform(0.0, math.pi), r.choice([0.0, g.d])
            reach = 2.0 * g.l
            for dist in (reach, math.nextafter(reach, 0.0), math.nextafter(reach, math.inf), reach * (1 - 1e-12)):
                cases.append((g, root + dist * math.cos(a), dist * math.sin(a)))
    values = [*NON_FINITE, 0.1, 1e300]
    cases += [(Geometry(), x, y) for x in values for y in values]
    got = model.inverse([(g.l, g.d, x, y) for g, x, y in cases])
    assert got.differences([cmodel.outcome(pantograph.inverse, *c) for c in cases]) == []


def reachable_poses(r: random.Random, count: int) -> list[Pose]:
    poses = []
    while len(poses) < count:
        g = random_geometry(r)
        pose = pantograph.forward_or_none(g, r.uniform(-4.0, 4.0), r.uniform(-4.0, 4.0))
        if pose is not None:
            poses.append(pose)
    return poses


def check_joint_speeds(model, poses: list[Pose], rows: list[tuple[float, float, float]]) -> list[str]:
    got = model.joint_speeds(poses, rows)
    return got.differences([cmodel.outcome(pantograph.joint_speeds, p, *row) for p, row in zip(poses, rows)])


def test_joint_speeds_are_pythons_and_refused_near_a_singularity_as_python_does(model):
    r = rng("joint speeds")
    poses = reachable_poses(r, 20000)
    rows = [(r.uniform(-2.0, 2.0), r.uniform(-2.0, 2.0), r.choice([0.0, 1e-3, 0.05, 0.3])) for _ in poses]
    expected = [cmodel.outcome(pantograph.joint_speeds, p, *row) for p, row in zip(poses, rows)]
    assert sum(kind == cmodel.ERR_SINGULARITY for _, kind, _ in expected) > 1000
    assert model.joint_speeds(poses, rows).differences(expected) == []


def test_joint_speeds_at_the_edges_of_the_workspace_are_pythons(model):
    r = rng("joint speeds edge")
    poses = []
    for g in GEOMETRIES:
        q1 = r.uniform(-math.pi, math.pi)
        poses += [p for q2 in edge_angles(g, q1, r) if (p := pantograph.forward_or_none(g, q1, q2)) is not None]
    rows = [(r.uniform(-1.0, 1.0), r.uniform(-1.0, 1.0), r.choice([0.0, 1e-9, 1e-3])) for _ in poses]
    assert check_joint_speeds(model, poses, rows) == []


def test_joint_speeds_refuse_a_serial_singularity_and_divide_by_a_zero_determinant_as_python_does(model):
    base = pantograph.forward(Geometry(), 2.3, 1.0)
    poses = [
        base._replace(serial_1=0.0),
        base._replace(serial_2=0.0),
        base._replace(j11=0.0, j12=0.0),  # det == 0: ZeroDivisionError
        base._replace(margin=math.nan),
        base._replace(j11=math.nan),
        base._replace(xe=-1.5e-7, ye=123456789.0, parallel=2.5e-5),
    ]
    rows = [(0.1, -0.2, 0.0)] * len(poses) + [(0.0, 0.0, -1.0), (math.inf, 1.0, 0.0), (0.1, 0.1, math.nan)]
    poses += [base] * 3
    kinds = {cmodel.outcome(pantograph.joint_speeds, p, *row)[1] for p, row in zip(poses, rows)}
    assert kinds == {cmodel.ERR_NONE, cmodel.ERR_SINGULARITY, cmodel.ERR_ARITHMETIC}
    assert check_joint_speeds(model, poses, rows) == []


def test_the_geometry_rule_d_below_two_l_is_pythons(model):
    r = rng("rule")
    rows = [(l, d) for l in (0.238, 1.0, 0.1) for d in (0.0, 0.05, 2 * l, math.nextafter(2 * l, 0.0), 3 * l)]
    rows += [(r.uniform(0.01, 1.0), r.uniform(0.0, 3.0)) for _ in range(2000)] + [(0.238, math.nan), (math.inf, 1.0)]
    got = model.d_below_two_l([(l, d, 0.0, 0.0) for l, d in rows])
    messages = [_rule(l, d) for l, d in rows]
    expected = [(None, cmodel.ERR_VALUE if m else cmodel.ERR_NONE, m or "") for m in messages]
    assert sum(kind != 0 for _, kind, _ in expected) > 100
    assert got.differences(expected) == []


def _rule(l: float, d: float) -> str | None:
    """pantograph.d_below_two_l of a geometry with these fields (not checked: the rule alone)."""
    g = object.__new__(Geometry)
    object.__setattr__(g, "l", l)
    object.__setattr__(g, "d", d)
    return pantograph.d_below_two_l(g)


@pytest.mark.parametrize("g", GEOMETRIES)
def test_the_paper_goal_is_reached_by_the_same_angles_or_refused_alike(model, g: Geometry):
    got = model.inverse([(g.l, g.d, 0.0, 0.35)])
    assert got.differences([cmodel.outcome(pantograph.inverse, g, 0.0, 0.35)]) == []
