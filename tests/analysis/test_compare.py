"""ballplate compare: the three turn rules side by side."""

import subprocess
import sys

from ballplate.analysis import compare
from ballplate.model.timestate import TurnRule


def test_compare_writes_a_table_row_per_rule_and_a_figure(tmp_path):
    md, png, text = compare.write(tmp_path, n_starts=2, workers=2)
    rows = [line for line in md.read_text().splitlines() if line.startswith("| ") and not line.startswith("| rule")]
    assert [r.split("|")[1].strip() for r in rows] == [r.name.lower() for r in TurnRule]
    assert all("/2 |" in r for r in rows) and png.stat().st_size > 10_000
    nominal = compare.run_rule(TurnRule.SCHEDULED, compare.reference.NOMINAL_START)
    assert f"| scheduled | {nominal.time:.3f} ({nominal.switches}) |" in text


def test_a_refused_run_is_an_outcome_with_its_message():
    out = compare.run_rule(TurnRule.SCHEDULED, dict(xe0=0.0, ye0=0.6, theta_e0=0.0, xb0=0.0, yb0=0.0))  # unreachable
    assert not out.converged and "out of reach" in out.error


def test_compare_from_the_command_line_at_its_lower_bounds(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "ballplate", "compare", "--starts", "1", "--workers", "1", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert "| scheduled |" in proc.stdout and (tmp_path / "compare.png").is_file()
