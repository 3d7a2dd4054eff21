"""An installed (non-editable) wheel builds the FMUs and runs the paper case, away from the checkout."""

import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

from ballplate.fmu import native

ROOT = Path(__file__).resolve().parents[1]


def run(*cmd, cwd=None, timeout=600):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, cwd=cwd, timeout=timeout)
    assert proc.returncode in (0, 3), proc.stdout + proc.stderr
    return proc


def test_a_wheel_installed_in_a_fresh_venv_builds_both_fmus_and_simulates(tmp_path):
    # built from a copy of the sources: setuptools writes build/ and *.egg-info beside them
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "src", "fmu_src"):
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copyfile
        copy(
            ROOT / name,
            src / name,
            **({"ignore": shutil.ignore_patterns("__pycache__", "*.egg-info")} if (ROOT / name).is_dir() else {}),
        )
    run(sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", tmp_path / "dist", src)
    wheel = next((tmp_path / "dist").glob("ballplate-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        adapters_init = z.read("ballplate/fmu/adapters/__init__.py")
    assert {
        "ballplate/fmu/adapters/ballplate_plant.py",
        "ballplate/fmu/adapters/timestate_controller.py",
        "ballplate/analysis/scenarios/paper.toml",
        "ballplate/analysis/builtin_sweeps/robustness.toml",
    } <= names
    # the adapters package is fmu_src/ itself, not the checkout's stub (src/ballplate/fmu/adapters/)
    assert adapters_init == (ROOT / "fmu_src" / "__init__.py").read_bytes()
    assert {
        f"ballplate/fmu/native/{p.relative_to(native.HERE)}" for f in (2, 3) for p in native.source_files(f)
    } <= names
    venv = tmp_path / "venv"
    run(sys.executable, "-m", "venv", "--without-pip", venv)
    python = venv / "bin" / "python"
    run(sys.executable, "-m", "pip", "--python", python, "install", "--quiet", "--no-deps", wheel)
    # the dependencies from this environment, without its .pth hooks (the editable ballplate stays out)
    site = Path(run(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])").stdout.strip())
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp_path / "work"
    work.mkdir()
    where = run(python, "-c", "import ballplate; print(ballplate.__file__)", cwd=work).stdout
    assert where.startswith(str(venv)), where
    run(python, "-m", "ballplate", "build", "--dest", "fmus", cwd=work)
    for model in ("BallPlatePlant", "TimeStateController"):
        with zipfile.ZipFile(work / "fmus" / f"{model}.fmu") as z:
            inside = [n.split("/", 2)[2] for n in z.namelist() if n.startswith("resources/ballplate_")]
            assert "model/plant.py" in inside and not any(n.startswith(("analysis/", "cosim/")) for n in inside)
    proc = run(
        python,
        "-m",
        "ballplate",
        "simulate",
        "--stop-time",
        "0.5",
        "--no-plot",
        "--build-dir",
        "fmus",
        "--out",
        "short.csv",
        cwd=work,
    )
    assert "500 steps" in proc.stdout and (work / "short.csv").is_file()
