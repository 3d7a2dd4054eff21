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
    assert np.array_equal(np.loadtxt(tmp_path / "a.csv", delimiter=",", skiprows=1), rows)  # shortest round-trip form


def test_csv_is_written_in_process_when_no_child_process_can_start(tmp_path, monkeypatch):
    rows = np.arange(12.0).reshape(3, 4) / 7
    monkeypatch.setattr(csvout.sys, "executable", str(tmp_path / "no-such-python"))
    w = csvout.CsvWriter(tmp_path / "b.csv", ["time", "x", "y", "z"])
    assert w.proc is None
    w.write(rows)
    w.close()
    assert (tmp_path / "b.csv").read_text() == csvout.header_line(["time", "x", "y", "z"]) + csvout.format_rows(
        rows.ravel().tolist(), 4
    )


EDGE_VALUES = [
    0.0,
    -0.0,
    0.03,
    0.1 + 0.2,
    1.0,
    -3.0,
    1e16,
    2.0**53 + 2,
    5e-324,
    2.2250738585072014e-308,
    1.7976931348623157e308,
    float("inf"),
    float("-inf"),
    12.566370614359172,
    1 / 3,
]


def test_every_value_reads_back_to_the_same_double_in_its_shortest_form(tmp_path):
    rows = np.array(EDGE_VALUES + [float("nan")]).reshape(4, 4)
    text = csvout.format_rows(rows.ravel().tolist(), 4)
    cells = [c for line in text.splitlines() for c in line.split(",")]
    back = np.array([float(c) for c in cells]).reshape(4, 4)
    assert np.array_equal(back, rows, equal_nan=True)
    assert np.array_equal(np.signbit(back), np.signbit(rows))  # -0.0 stays -0.0
    assert cells == [repr(v).removesuffix(".0") for v in rows.ravel().tolist()]  # the shortest that round-trips
    assert cells[:6] == ["0", "-0", "0.03", "0.30000000000000004", "1", "-3"] and cells[6] == "1e+16"


def test_random_doubles_of_every_magnitude_read_back_bit_for_bit(tmp_path):
    bits = np.random.default_rng(7).integers(0, 2**63, size=4000, dtype=np.uint64) | np.uint64(0)
    values = bits.view(np.float64)
    values = values[np.isfinite(values)][:3000].reshape(-1, 3)
    back = np.loadtxt(csvout.format_rows(values.ravel().tolist(), 3).splitlines(), delimiter=",")
    assert np.array_equal(back.view(np.uint64), values.view(np.uint64))


def test_an_empty_block_writes_nothing():
    assert csvout.format_rows([], 3) == ""
