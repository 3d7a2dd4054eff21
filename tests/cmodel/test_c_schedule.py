"""cmodel/schedule.c computes what model/schedule.py computes, bit for bit, and refuses with the same
messages: the designs of the family and the fixed one (gains, eigen-decompositions, norms), Modes of
random closed loops, coordinates, _modal, at, path and apply (exp overflowing), reach (each branch,
a zero and an underflowing threshold), _point, margins and keeps_limits over the workspace and
beyond, _check, predict (both directions, tau_max finite, small and inf, tau0 beyond the turn, NaN
and infinite inputs, the bound SCHEDULE_MAX_ROWS), plan (seeded starts, one design, one direction,
None) and Limits' rule. The binding is tests/helpers/schedule_cases.py."""

import math
import random

import pytest

from ballplate.fmu import toolchain
from ballplate.model import lq, schedule
from ballplate.model.pantograph import Geometry
from helpers import schedule_cases as cases
from helpers.cmodel import outcome, same
from helpers.starts import random_starts

SEED = 20261224
WEIGHTS = [lq.LqWeights(), *schedule.FAMILY]  # the fixed design, then the family


@pytest.fixture(scope="module")
def lib(tmp_path_factory, c_toolchain):
    return cases.Lib(cases.compile_library(tmp_path_factory.mktemp("schedule") / "schedule_test.so", toolchain))


@pytest.fixture(scope="module")
def designs(lib):
    """The C designs of WEIGHTS (in one array) and the Python's."""
    memory, got = lib.designs(WEIGHTS)
    return memory, got, [schedule.Design(w) for w in WEIGHTS]


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


def unchecked_limits(**fields) -> schedule.Limits:
    limits = object.__new__(schedule.Limits)
    for f, default in schedule.Limits().__dict__.items():
        object.__setattr__(limits, f, fields.get(f, default))
    return limits


def test_the_designs_gains_modes_and_norms(designs):
    _, got, expected = designs
    for k, (values, kind, message) in enumerate(got):
        assert (kind, message) == (0, ""), WEIGHTS[k]
        assert same(values, cases.design_row(expected[k])), WEIGHTS[k]


def test_a_refused_design_is_refused_with_the_pythons_message(lib):
    w = object.__new__(lq.LqWeights)
    for name, x in zip(("q_ball", "q_board", "q_psi", "r_mu"), (0.0, 0.0, 0.0, 1.0)):
        object.__setattr__(w, name, x)
    _, got = lib.designs([w])
    _, kind, message = outcome(schedule.Design, w)
    assert got[0][1:] == (kind, message) and kind != 0


def test_modes_of_random_closed_loops(lib):
    r = rng("modes")
    gains = [[[r.uniform(-5.0, 5.0) for _ in range(4)] for _ in range(2)] for _ in range(60)]
    matrices = [lq.closed_loop(k) for k in gains] + [
        [[r.gauss(0.0, 1.0) for _ in range(4)] for _ in range(4)] for _ in range(30)
    ]
    matrices.append([[0.0] * 4 for _ in range(4)])  # singular V? eig of 0 is the identity's vectors
    got = lib.modes_init(matrices)
    expected = [outcome(lambda m: cases.modes_row(schedule.Modes(m)), m) for m in matrices]
    assert got.differences(expected) == []


def xs(r: random.Random, count: int) -> list[list[float]]:
    rows = [[r.gauss(0.0, 0.05) for _ in range(4)] for _ in range(count)]
    return rows + [
        [0.0, -0.0, 0.0, 0.0],
        [1e-300, -1e300, 5e-324, 1.0],
        [math.inf, 0.0, 0.0, 0.0],
        [math.nan, 1.0, 2.0, 3.0],
    ]


def _complexes(row: list[float]) -> list[complex]:
    """The 4 complex numbers of a row of (real, imaginary) pairs."""
    return [complex(row[2 * j], row[2 * j + 1]) for j in range(4)]


def test_coordinates_at_modal_path_and_apply(lib, designs):
    memory, _, expected = designs
    r = rng("ops")
    for k, design in enumerate(expected):
        for which in ("up", "down"):
            modes, c_modes = getattr(design, which), lib.modes_at(memory, k, which)
            x = xs(r, 40)
            s = [r.uniform(-30.0, 30.0) for _ in x[:-6]] + [0.0, -0.0, 1e3, -1e3, math.inf, math.nan]
            rows = [[*xi, si] for xi, si in zip(x, s)]
            coords = lib.modes_op(c_modes, 0, rows)

            def flat_c(x, modes=modes):
                return [v for z in modes.coordinates(x) for v in (z.real, z.imag)]

            assert coords.differences([outcome(flat_c, row[:4]) for row in rows]) == []
            assert (
                lib.modes_op(c_modes, 1, rows).differences([outcome(modes.at, row[:4], row[4]) for row in rows]) == []
            )
            modal_rows = [[*flat_c(row[:4]), row[4]] for row in rows[:-2]]
            expected_modal = [outcome(modes._modal, _complexes(row), row[8]) for row in modal_rows]
            assert lib.modes_op(c_modes, 2, modal_rows).differences(expected_modal) == []
            path, kind, message = lib.modes_path(c_modes, False, x[0], s[:30])
            assert kind == 0 and all(same(a, b) for a, b in zip(path, modes.path(x[0], s[:30])))
            applied, kind, message = lib.modes_path(c_modes, True, x[:30], s[:30])
            assert kind == 0 and all(same(a, b) for a, b in zip(applied, modes.apply(x[:30], s[:30])))
            # exp overflowing part way along a path: the Python's error, at the same row
            _, kind, message = lib.modes_path(c_modes, False, x[0], [1.0, 2.0, 1e6, -1e6])
            assert (kind, message) == outcome(modes.path, x[0], [1.0, 2.0, 1e6, -1e6])[1:]


def test_the_landing_bound_is_claimed_only_where_the_pythons_landing_is_above_the_threshold(lib, designs):
    # Modes_exceeds lets the C's turn test skip a landing (the Python computes every one): a claim is
    # a promise that the Python's _modal there is above the threshold
    memory, _, expected = designs
    r = rng("exceeds")
    claimed = near = 0
    for k, design in enumerate(expected):
        for which in ("up", "down"):
            modes, c_modes = getattr(design, which), lib.modes_at(memory, k, which)
            rows = []
            for x in xs(r, 60):
                c = modes.coordinates(x)
                s = r.uniform(-30.0, 30.0)
                y = modes._modal(c, s)
                landing = math.sqrt(sum(v * v for v in y))
                for threshold in (10.0 ** r.uniform(-12.0, 0.0), 0.49 * landing, 0.2 * landing, 0.1 * landing):
                    rows.append([*(v for z in c for v in (z.real, z.imag)), s, threshold])
            rows += [[*row[:8], edge, 1e-6] for row, edge in zip(rows, (1e3, -1e3, 800.0, math.inf, math.nan))]
            got = lib.modes_op(c_modes, 3, rows)
            for i, row in enumerate(rows):
                if got.value(i)[0]:
                    c, s, threshold = _complexes(row), row[8], row[9]
                    y = modes._modal(c, s)
                    assert math.sqrt(sum(v * v for v in y)) > threshold, row
                    claimed += 1
                    near += threshold > 0.05 * math.sqrt(sum(v * v for v in y))
            assert all(got.value(i)[0] == 0.0 for i in range(len(rows) - 2, len(rows)))  # s inf, nan: never
    assert claimed > 500 and near > 5  # the shortcut is taken, also with a threshold within 20x of the landing


def test_keeps_limits_at_near_ties_of_the_margin_and_the_board_speed(lib):
    # the C skips math.hypot where the outcome is certain: rows whose margins are a few ulps apart
    # (which row is the smallest is decided by hypot's last bit) and board speeds a few ulps from the
    # limit give the Python's bits
    r = rng("ties")
    g, limits = Geometry(), schedule.Limits(safe_margin=0.0, max_joint_speed=1e3)
    for _ in range(200):
        xe, ye = r.uniform(-0.1, 0.25), r.uniform(0.15, 0.4)
        e = [(math.nextafter(xe, xe + k), math.nextafter(ye, ye - k)) for k in (1, -1) for _ in range(3)]
        e = [(x + j * 2e-17, y) for j, (x, y) in enumerate(e)] + [(xe, ye)] * 2
        angle, vmax = r.uniform(0.0, 2.0 * math.pi), limits.max_board_speed
        speeds = [vmax * (1.0 + j * 2.2e-16) for j in range(-4, 4)]
        v = [(s * math.cos(angle), s * math.sin(angle)) for s in speeds]
        for order in (e, e[::-1]):
            bx, by = [0.0] * len(order), [0.0] * len(order)
            got = lib.keeps_limits(g, limits, order, v, bx, by)
            want = schedule.keeps_limits(g, limits, order, v, bx, by)
            assert same([got[0]], [want[0]]) and got[1] == want[1], (order, v)
        for k in range(len(v)):  # each speed alone: safe exactly where hypot(v) <= max_board_speed
            got = lib.keeps_limits(g, limits, e[:1], v[k : k + 1], [0.0], [0.0])
            assert got[1] == schedule.keeps_limits(g, limits, e[:1], v[k : k + 1], [0.0], [0.0])[1]


def test_check(lib, designs):
    _, _, expected = designs
    r = rng("check")
    g, limits = Geometry(), schedule.Limits()
    for design in expected:
        for gain in (design.k_plus, design.k_minus):
            xi = [tuple(r.gauss(0.0, 0.04) for _ in range(4)) for _ in range(100)]
            tau = [r.uniform(-13.0, 13.0) for _ in xi]
            for mu3 in (2.0, 0.5, 40.0):
                got = lib.check(g, (0.0, 0.35), limits, xi, tau, gain, mu3)
                want = outcome(schedule._check, g, (0.0, 0.35), limits, xi, tau, gain, mu3)
                assert got[1:] == want[1:] and same(list(got[0][:1]), [want[0][0]]) and got[0][1] == want[0][1]
    got = lib.check(g, (0.0, 0.35), limits, xi[:3], [0.0, math.inf, 1.0], expected[0].k_plus, 2.0)
    assert (
        got[1:]
        == outcome(schedule._check, g, (0.0, 0.35), limits, xi[:3], [0.0, math.inf, 1.0], expected[0].k_plus, 2.0)[1:]
    )


def compare_path(got, want) -> bool:
    if want is None or got is None:
        return got is want
    return (
        got.turn == want.turn
        and len(got.xi) == len(want.xi)
        and same(got.tau, want.tau)
        and all(same(a, b) for a, b in zip(got.xi, want.xi))
    )


def predict_cases(r: random.Random):
    """(direction, xi0, tau0, threshold, tau_max, grid) cases."""
    out = []
    for j in range(24):
        xi0 = tuple(r.gauss(0.0, 0.04) for _ in range(4))
        tau0 = [0.0, r.uniform(-12.0, 12.0), r.uniform(-1.0, 1.0), -0.0][j % 4]
        tau_max = [4.0 * math.pi, math.inf, r.uniform(0.1, 20.0), 2.0 * math.pi, 0.05][j % 5]
        threshold = [5e-7, 1e-3, 1e-9, 0.5e-6 * 0.5][j % 4]
        grid = [0.02, 0.02, 0.1, 0.013][j % 4]
        out += [(d, xi0, tau0, threshold, tau_max, grid) for d in (1, -1)]
    out += [(1, (0.01, 0.0, 0.0, 0.0), 20.0, 5e-7, 4.0 * math.pi, 0.02)]  # tau0 beyond tau_max: None
    out += [(-1, (0.01, 0.0, 0.0, 0.0), -4.0 * math.pi, 5e-7, 4.0 * math.pi, 0.02)]
    out += [(1, (0.0, 0.0, 0.0, 0.0), 0.3, 5e-7, 4.0 * math.pi, 0.02)]  # at the goal: reach's m == 0
    out += [(1, (0.01, 0.0, 0.0, 0.0), math.nan, 5e-7, 4.0 * math.pi, 0.02)]  # math.ceil(nan)
    out += [(-1, (0.01, 0.0, 0.0, 0.0), -math.inf, 5e-7, 4.0 * math.pi, 0.02)]
    out += [(1, (0.01, 0.0, 0.0, 0.0), 0.0, 5e-7, 1e308, 0.02)]  # span / grid overflows: OverflowError
    out += [(1, (0.01, 0.0, 0.0, 0.0), 0.0, 0.0, 4.0 * math.pi, 0.02)]  # threshold 0: ZeroDivisionError
    out += [(1, (0.01, 0.0, 0.0, 0.0), 0.0, 5e-7, math.nan, 0.02)]  # tau_max nan: HORIZON
    out += [(1, (0.01, 0.02, 0.0, 0.0), 0.0, 5e-7, 4.0 * math.pi, 0.0)]  # grid 0
    out += [(1, (0.01, 0.02, 0.0, 0.0), 0.0, 5e-7, 1e-300, 0.02)]  # tiny span: n = 2
    return out


def test_predict(lib, designs):
    memory, _, expected = designs
    r = rng("predict")
    cases_ = predict_cases(r)
    for k, design in enumerate(expected):
        for case in cases_:
            got = lib.predict(lib.design_at(memory, k), *case)
            want = outcome(schedule.predict, design, *case)
            assert got[1:] == want[1:], (k, case)
            assert compare_path(got[0], want[0]), (k, case)


def test_predict_refuses_a_phase_past_its_bound(lib, designs):
    """Where the Python makes more than SCHEDULE_MAX_ROWS rows of a phase, the C refuses (its bound)."""
    memory, _, expected = designs
    for phase, case in (
        ("outbound", (1, (0.01, 0.02, 0.0, 0.0), -1000.0, 5e-7, 4.0 * math.pi, 0.015)),  # 1000 rad to tau = 0
        ("return", (1, (0.01, 0.02, 0.0, 0.0), 999.0, 5e-7, 1000.0, 0.015)),  # a turn 1000 rad from tau = 0
    ):
        want = schedule.predict(expected[0], *case)
        rows = want.turn + 1 if phase == "outbound" else len(want.xi) - want.turn - 1
        assert rows > 65536
        got = lib.predict(lib.design_at(memory, 0), *case)
        message = f"predict: the {phase} phase needs more than 65536 rows of the grid (SCHEDULE_MAX_ROWS)"
        assert got == (None, cases.lq_cases.ERR_VALUE, message)
    # just within: 65536 rows of the return phase
    case = (1, (0.01, 0.02, 0.0, 0.0), 999.0, 5e-7, 1000.0, 999.0 / 65534.5)
    want = schedule.predict(expected[0], *case)
    got = lib.predict(lib.design_at(memory, 0), *case)
    assert len(want.xi) - want.turn - 1 <= 65536 and compare_path(got[0], want)


def test_plan(lib, designs):
    memory, _, expected = designs
    family = expected[1:]
    c_family = lib.design_at(memory, 1)
    g, limits = Geometry(), schedule.Limits()
    starts = random_starts(6)  # with the three edge cases below, each under 3 limits x 3 families x 2 speeds
    cases_ = []
    for s in starts:
        xi0 = (s["xb0"], s["yb0"], s["xe0"] - 0.0, s["ye0"] - 0.35)
        cases_.append((xi0, s["theta_e0"]))
    cases_ += [((0.03, -0.02, 0.1, 0.1), 0.0), ((0.0, 0.0, 0.0, 0.0), 0.0), ((0.01, 0.0, 0.0, 0.0), 20.0)]
    for xi0, tau0 in cases_:
        for lim in (limits, schedule.Limits(safe_margin=0.9), schedule.Limits(max_board_speed=0.01)):
            for n, directions in ((9, (1, -1)), (1, (1,)), (4, (-1,))):
                for mu3 in (2.0, 0.7):
                    got = lib.plan(c_family, n, g, (0.0, 0.35), lim, xi0, tau0, 5e-7, 4.0 * math.pi, mu3, directions)
                    want = outcome(
                        schedule.plan, family[:n], g, (0.0, 0.35), lim, xi0, tau0, 5e-7, 4.0 * math.pi, mu3, directions
                    )
                    assert got[1:] == want[1:]
                    assert (got[0] is None) == (want[0] is None)
                    if want[0] is not None:
                        assert got[0][:2] == want[0][:2] and got[0].safe == want[0].safe
                        assert same(got[0][2:5], want[0][2:5])
    # mu3 0: the Python's ZeroDivisionError
    got = lib.plan(c_family, 2, g, (0.0, 0.35), limits, cases_[0][0], 0.1, 5e-7, 4.0 * math.pi, 0.0)
    assert (
        got[1:]
        == outcome(schedule.plan, family[:2], g, (0.0, 0.35), limits, cases_[0][0], 0.1, 5e-7, 4.0 * math.pi, 0.0)[1:]
    )


def test_ball_edge_within_board(lib):
    rows = [
        cases.limits_row(unchecked_limits(ball_edge=b, board_half_width=w))
        for b, w in ((0.02, 0.15), (0.15, 0.15), (0.2, 0.15), (math.nan, 0.1), (0.0, 1e-300))
    ]
    expected = [
        outcome(schedule.ball_edge_within_board, unchecked_limits(ball_edge=row[2], board_half_width=row[1]))
        for row in rows
    ]
    expected = [(None, 0, "") if v is None else (None, 1, v) for v, _, _ in expected]
    assert lib.ball_edge_within_board(rows).differences(expected) == []
