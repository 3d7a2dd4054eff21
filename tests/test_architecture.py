"""The walls between the layers hold: import-linter's contracts in pyproject.toml are kept."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_are_kept():
    lint = Path(sys.executable).with_name("lint-imports")
    proc = subprocess.run([str(lint), "--no-cache"], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "3 kept, 0 broken" in proc.stdout


def test_a_forbidden_import_breaks_a_contract(tmp_path):
    # the same contracts on a copy of the package with one wrong import in model/
    pkg = tmp_path / "src"
    shutil.copytree(ROOT / "src" / "ballplate", pkg / "ballplate")
    plant = pkg / "ballplate" / "model" / "plant.py"
    plant.write_text(plant.read_text() + "\nfrom ..cosim import master  # noqa\n")
    (tmp_path / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text())
    lint = Path(sys.executable).with_name("lint-imports")
    proc = subprocess.run(
        [str(lint), "--no-cache"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
        env={"PYTHONPATH": str(pkg), "PATH": "/usr/bin:/bin"},
    )
    assert proc.returncode != 0
    assert "model is pure" in proc.stdout and "BROKEN" in proc.stdout
