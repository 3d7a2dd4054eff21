"""Run summaries accumulated over chunks."""

import math

import numpy as np
import pytest

from ballplate.analysis.results import RunStats, summarise

GOAL = (0.0, 0.35)  # m, the goal of the synthetic run
COLUMNS = [
    "time",
    "p.xb",
    "p.yb",
    "p.xe",
    "p.ye",
    "p.theta_e",
    "c.q1_dot",
    "c.switches",
    "c.converged",
    "p.singularity_margin",
    "p.on_board",
]


def synthetic_run(n=1000, seed=3):
    """Rows of a made-up run whose |chi| decays with noise bursts (goal (0, 0.35))."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    decay = np.exp(-t * 8) * (1 + 0.5 * np.sin(40 * t) ** 2)
    rows = np.column_stack(
        [
            t,
            0.03 * decay,
            -0.02 * decay,
            0.1 * decay,
            0.35 - 0.07 * decay,
            0.5 * decay,
            rng.normal(size=n),
            np.minimum(np.arange(n) // 100, 5),
            (t > 0.9).astype(float),
            0.5 + 0.4 * rng.random(n),
            (rng.random(n) > 0.01).astype(float),
        ]
    )
    return rows


@pytest.mark.parametrize("chunk", [1, 7, 100, 999, 1000])
def test_summary_over_chunks_equals_the_summary_of_the_whole_run(chunk):
    rows = synthetic_run()
    whole = summarise(COLUMNS, rows, GOAL)
    stats = RunStats(COLUMNS, GOAL)
    for i in range(0, len(rows), chunk):
        stats.update(rows[i : i + chunk])
    assert stats.summary().differences(whole) == []  # NaN (never reached) equal to NaN


def test_time_to_eps_is_the_row_after_the_last_one_above():
    rows = synthetic_run()
    s = summarise(COLUMNS, rows, GOAL)
    t = rows[:, 0]
    chi = np.sqrt(rows[:, 1] ** 2 + rows[:, 2] ** 2 + rows[:, 3] ** 2 + (rows[:, 4] - 0.35) ** 2 + rows[:, 5] ** 2)
    last_above = np.nonzero(chi > 1e-3)[0][-1]
    assert s.t_1e3 == t[last_above + 1] and chi[last_above + 1 :].max() <= 1e-3
    assert math.isnan(s.t_1e6)  # still above 1e-6 at the end


def test_a_run_that_ends_above_eps_has_no_time_to_eps_even_if_chunked_at_the_end():
    rows = synthetic_run()
    rows[-1, 1] = 0.5  # the ball jumps away on the last sample
    stats = RunStats(COLUMNS, GOAL).update(rows[:-1]).update(rows[-1:])
    assert math.isnan(stats.summary().t_1e3)


def test_peaks_margin_and_board_flags_are_taken_over_every_row():
    rows = synthetic_run()
    s = summarise(COLUMNS, rows, GOAL)
    assert s.peak_joint_speeds[0] == np.abs(rows[:, 6]).max() and math.isnan(s.peak_joint_speeds[1])
    assert s.min_margin == rows[:, 9].min() and s.left_board
    assert s.switches == 5 and s.converged


def test_summaries_that_differ_say_in_which_field_and_nan_equals_nan():
    s = summarise(COLUMNS, synthetic_run(), GOAL)
    assert math.isnan(s.t_1e6) and s.differences(summarise(COLUMNS, synthetic_run(), GOAL)) == []
    other = summarise(COLUMNS, synthetic_run(seed=4), GOAL)
    assert [d.split(":")[0] for d in s.differences(other)] == ["peak_joint_speeds", "min_margin"]


@pytest.mark.parametrize("chunk", [1, 3, 10])
def test_time_to_converged_is_the_row_after_the_last_one_not_converged_over_any_chunking(chunk):
    rows = synthetic_run(n=40)
    flags = np.zeros(40)
    flags[[5, 6, 20]] = 1.0  # converged on and off, then for good from row 30
    flags[30:] = 1.0
    rows[:, COLUMNS.index("c.converged")] = flags
    stats = RunStats(COLUMNS, GOAL)
    for i in range(0, 40, chunk):
        stats.update(rows[i : i + chunk])
    assert stats.summary().t_converged == rows[30, 0]
    rows[-1, COLUMNS.index("c.converged")] = 0.0
    assert math.isnan(summarise(COLUMNS, rows, GOAL).t_converged)


def test_the_final_orientation_figures_come_from_the_plants_quaternion_and_the_goal():
    rows = synthetic_run(n=20)
    turned = (math.cos(0.25), math.sin(0.25), 0.0, 0.0)  # 0.5 rad about x: body z tilted by 0.5 rad
    quat = np.tile(turned, (20, 1))
    columns = COLUMNS + ["p.ball_qw", "p.ball_qx", "p.ball_qy", "p.ball_qz", "c.orientation_error", "c.tilt_error"]
    rows = np.hstack([rows, quat, np.full((20, 2), 99.0)])  # the controller's (measured) errors: not these
    s = summarise(columns, rows, GOAL, ((1.0, 0.0, 0.0, 0.0), 2))
    assert s.orientation_error == pytest.approx(math.degrees(0.5), abs=1e-12)
    assert s.tilt_error == pytest.approx(math.degrees(0.5), abs=1e-12) and s.orientation_mode == 2
    spun = summarise(columns, rows, GOAL, ((math.cos(0.5), 0.0, 0.0, math.sin(0.5)), 1))  # goal turned about z
    assert (
        spun.tilt_error == pytest.approx(math.degrees(0.5), abs=1e-12) and spun.orientation_error > s.orientation_error
    )
    assert summarise(columns, rows, GOAL).orientation_error == 99.0  # no goal given: the controller's output
    assert math.isnan(summarise(COLUMNS, synthetic_run(), GOAL).orientation_error)
    assert s.lines()[-1].startswith("ball orientation: 28.6 deg from the goal, tilt 28.6 deg")
