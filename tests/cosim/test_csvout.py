"""The CSV writer: formatted in a child process, byte for byte as in-process."""
import numpy as np

from ballplate.cosim import csvout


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
