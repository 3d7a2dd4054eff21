"""The CSV of a run is the same file in any process: its columns do not follow PYTHONHASHSEED."""

import os
import subprocess
import sys

from helpers.fmu import SCRIPTS


def test_the_csv_of_a_run_is_the_same_bytes_under_any_hash_seed(fmus, tmp_path):
    files = []
    for seed in ("0", "1", "2", "3", "4", "5"):
        out = tmp_path / f"run{seed}.csv"
        proc = subprocess.run(
            [
                sys.executable,
                str(SCRIPTS / "paper_case.py"),
                fmus["BallPlatePlant"],
                fmus["TimeStateController"],
                str(out),
                "0.05",
            ],
            capture_output=True,
            text=True,
            env=dict(os.environ, PYTHONHASHSEED=seed),
            timeout=300,
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        files.append(out.read_bytes())
    assert all(f == files[0] for f in files[1:]), [f.splitlines()[0][:200] for f in files]
