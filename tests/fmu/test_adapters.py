"""The adapter scripts (fmu_src/, the package ballplate.fmu.adapters) import and build from a bare
checkout, nothing installed (`PYTHONPATH=src`), as from the editable install and a wheel
(tests/test_wheel.py): the stub package src/ballplate/fmu/adapters/ puts fmu_src/ on its path."""

import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from ballplate.fmu.build import FMUS, adapter_script

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
ADAPTERS = [f"ballplate.fmu.adapters.{Path(script).stem}" for script in FMUS.values()]
# where each comes from, and that no editable install's finder (nor site-packages) took part
REPORT = (
    "import json, sys, ballplate, ballplate.fmu.adapters as a\n"
    "from importlib import import_module\n"
    "files = {name: import_module(name).__file__ for name in sys.argv[1:]}\n"
    "print(json.dumps({'ballplate': ballplate.__file__, 'path': list(a.__path__), 'files': files,\n"
    "                  'editable': [m for m in sys.modules if 'editable' in m]}))\n"
)


def bare_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "BALLPLATE_"))}
    return {**env, "PYTHONPATH": str(SRC), "PYTHONNOUSERSITE": "1"}


def run(cmd, cwd, timeout=300):
    proc = subprocess.run(
        [str(c) for c in cmd], capture_output=True, text=True, cwd=cwd, env=bare_env(), timeout=timeout
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def test_the_adapters_import_from_a_bare_checkout_with_no_site_packages(tmp_path):
    # -S: no site-packages, so no editable install either; the adapters need only the standard library
    proc = run([sys.executable, "-S", "-c", REPORT, *ADAPTERS], cwd=tmp_path)
    found = json.loads(proc.stdout)
    assert found["ballplate"] == str(SRC / "ballplate" / "__init__.py") and found["editable"] == []
    assert found["path"] == [str(SRC / "ballplate" / "fmu" / "adapters"), str(ROOT / "fmu_src")]
    assert found["files"] == {name: str(ROOT / "fmu_src" / script) for name, script in zip(ADAPTERS, FMUS.values())}


def test_the_build_finds_the_adapter_scripts_where_the_import_does():
    for model, script in FMUS.items():
        assert adapter_script(model).resolve() == ROOT / "fmu_src" / script


def test_the_stub_does_nothing_where_no_fmu_src_is_beside_src(tmp_path):
    # a copy of the package alone (as in a wheel's site-packages or an FMU's resources): no fmu_src/
    stub = SRC / "ballplate" / "fmu" / "adapters" / "__init__.py"
    copy = tmp_path / "src" / "ballplate" / "fmu" / "adapters"
    copy.mkdir(parents=True)
    for folder in (copy.parents[1], copy.parent):
        (folder / "__init__.py").write_text("")
    (copy / "__init__.py").write_text(stub.read_text())
    code = "import json, ballplate.fmu.adapters as a; print(json.dumps(list(a.__path__)))"
    proc = subprocess.run(
        [sys.executable, "-S", "-c", code],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**bare_env(), "PYTHONPATH": str(tmp_path / "src")},
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == [str(copy)]


@pytest.fixture(scope="module")
def bare_python(tmp_path_factory):
    """A fresh venv without ballplate: its dependencies from this environment's site-packages, without
    their .pth files (so without the editable install)."""
    venv = tmp_path_factory.mktemp("bare") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    (Path(site) / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return python


def test_a_bare_checkout_builds_both_fmus_with_the_adapter_scripts(bare_python, tmp_path):
    proc = run([bare_python, "-c", REPORT, *ADAPTERS], cwd=tmp_path)
    found = json.loads(proc.stdout)
    assert found["ballplate"] == str(SRC / "ballplate" / "__init__.py") and found["editable"] == []
    run([bare_python, "-m", "ballplate", "build", "--host-python", "--build-dir", "fmus"], cwd=tmp_path)
    for model, script in FMUS.items():
        with zipfile.ZipFile(tmp_path / "fmus" / f"{model}.fmu") as z:
            adapters = {n.split("/fmu/adapters/")[1]: z.read(n) for n in z.namelist() if "/fmu/adapters/" in n}
        assert adapters == {
            "__init__.py": (ROOT / "fmu_src" / "__init__.py").read_bytes(),
            script: (ROOT / "fmu_src" / script).read_bytes(),
        }
