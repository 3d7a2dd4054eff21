"""The code is clean under ruff, lint and format, as pyproject.toml configures it."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CODE = ["src", "fmu_src", "tests", "docs"]


def ruff(*args: str) -> subprocess.CompletedProcess:
    """ruff of the test environment on the checkout's code, leaving no cache in the checkout."""
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args, "--no-cache", *CODE],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_ruff_finds_no_lint_problem():
    proc = ruff("check")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr


def test_the_code_is_formatted_as_ruff_formats_it():
    proc = ruff("format", "--check")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr
    assert "already formatted" in proc.stdout
