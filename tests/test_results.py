"""Run summaries accumulated over chunks, and the CSV writer."""
import math

import numpy as np
import pytest

from ballplate import csvout
from ballplate.results import RunStats, summarise

COLUMNS = ["time", "p.xb", "p.yb", "p.xe", "p.ye", "p.theta_e", "c.q1_dot", "c.switches", "c.converged",
           "p.singularity_margin", "p.on_board"]


def synthetic_run(n=1000, seed=3):
    """Rows of a made-up run whose |chi| decays with noise bursts (goal (0, 0.35))."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    decay = np.exp(-t * 8) * (1 + 0.5 * np.sin(40 * t) ** 2)
    rows = np.column_stack([
        t, 0.03 * decay, -0.02 * decay, 0.1 * decay, 0.35 - 0.07 * decay, 0.5 * decay,
        rng.normal(size=n), np.minimum(np.arange(n) // 100, 5), (t > 0.9).astype(float),
        0.5 + 0.4 * rng.random(n), (rng.random(n) > 0.01).astype(float),
    ])
    return rows


@pytest.mark.parametrize("chunk", [1, 7, 100, 999, 1000])
def test_summary_over_chunks_equals_the_summary_of_the_whole_run(chunk):
    rows = synthetic_run()
    whole = summarise(COLUMNS, rows)
    stats = RunStats(COLUMNS)
    for i in range(0, len(rows), chunk):
        stats.update(rows[i:i + chunk])
    assert stats.summary() == whole


def test_time_to_eps_is_the_row_after_the_last_one_above():
    rows = synthetic_run()
    s = summarise(COLUMNS, rows)
    t = rows[:, 0]
    chi = np.sqrt(rows[:, 1] ** 2 + rows[:, 2] ** 2 + rows[:, 3] ** 2 + (rows[:, 4] - 0.35) ** 2 + rows[:, 5] ** 2)
    last_above = np.nonzero(chi > 1e-3)[0][-1]
    assert s.t_1e3 == t[last_above + 1] and chi[last_above + 1:].max() <= 1e-3
    assert math.isnan(s.t_1e6)  # still above 1e-6 at the end


def test_a_run_that_ends_above_eps_has_no_time_to_eps_even_if_chunked_at_the_end():
    rows = synthetic_run()
    rows[-1, 1] = 0.5  # the ball jumps away on the last sample
    stats = RunStats(COLUMNS).update(rows[:-1]).update(rows[-1:])
    assert math.isnan(stats.summary().t_1e3)


def test_peaks_margin_and_board_flags_are_taken_over_every_row():
    rows = synthetic_run()
    s = summarise(COLUMNS, rows)
    assert s.peak_joint_speeds[0] == np.abs(rows[:, 6]).max() and math.isnan(s.peak_joint_speeds[1])
    assert s.min_margin == rows[:, 9].min() and s.left_board
    assert s.switches == 5 and s.converged


def test_csv_written_in_the_child_process_equals_the_in_process_formatting(tmp_path):
    rows = np.random.default_rng(1).normal(size=(2500, 4)) * 10.0 ** np.arange(-8, 8, 4)
    w = csvout.CsvWriter(tmp_path / "a.csv", ["time", "x", "y", "z"])
    w.write(rows[:1000])
    w.write(rows[1000:])
    w.close()
    expected = csvout.header_line(["time", "x", "y", "z"]) + csvout.format_rows(rows.ravel().tolist(), 4)
    text = (tmp_path / "a.csv").read_text()
    assert text == expected
    assert np.array_equal(np.loadtxt(tmp_path / "a.csv", delimiter=",", skiprows=1), rows)  # %.17g round-trips


def test_csv_is_written_in_process_when_no_child_process_can_start(tmp_path, monkeypatch):
    rows = np.arange(12.0).reshape(3, 4) / 7
    monkeypatch.setattr(csvout.sys, "executable", str(tmp_path / "no-such-python"))
    w = csvout.CsvWriter(tmp_path / "b.csv", ["time", "x", "y", "z"])
    assert w.proc is None
    w.write(rows)
    w.close()
    assert (tmp_path / "b.csv").read_text() == csvout.header_line(["time", "x", "y", "z"]) + csvout.format_rows(
        rows.ravel().tolist(), 4)
