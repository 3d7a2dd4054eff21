"""The native kind through the commands: `native=True` in ballplate.simulate() and `--native` on the command
line run the native built-in FMUs where a C adapter exists (the plant and the controller) and the pythonfmu
ones of the others, with the same CSV bytes; a native FMU already built is not built again."""

import json
from pathlib import Path

import pytest
from test_cli_fuzz import run_main

import ballplate
from ballplate.cli.exits import NOT_CONVERGED
from ballplate.fmu import cbuild


@pytest.fixture(scope="module")
def build_dir(fmus, native_fmus) -> Path:
    """The session's build folder: its pythonfmu FMUs, and its native/ ones."""
    return Path(fmus["BallPlatePlant"]).parent


def test_simulate_with_native_writes_the_pythonfmu_runs_csv_bytes(build_dir, tmp_path):
    python = ballplate.simulate(stop_time=1.0, build_dir=build_dir, csv=tmp_path / "python.csv")
    native = ballplate.simulate(stop_time=1.0, build_dir=build_dir, csv=tmp_path / "native.csv", native=True)
    assert native.csv.read_bytes() == python.csv.read_bytes()
    files = {c["model"]: c["file"] for c in json.loads(native.csv.with_suffix(".run.json").read_text())["components"]}
    assert Path(files["BallPlatePlant"]) == build_dir / "native" / "BallPlatePlant.fmu"
    assert Path(files["TimeStateController"]) == build_dir / "native" / "TimeStateController.fmu"


def test_native_that_is_not_a_bool_is_one_clear_error(build_dir):
    with pytest.raises(ValueError, match=r"native 'yes': must be True or False"):
        ballplate.simulate(stop_time=0.01, build_dir=build_dir, native="yes")


def test_the_command_line_runs_the_native_pair_with_native(build_dir, tmp_path):
    code, _, err = run_main(
        ["simulate", "--native", "--stop-time", "0.2", "--out", "n.csv", "--no-plot", "--build-dir", str(build_dir)],
        tmp_path,
    )
    assert code == NOT_CONVERGED, err  # it ran: 0.2 s is too short to settle
    run = json.loads((tmp_path / "n.run.json").read_text())
    assert [Path(c["file"]).parent.name for c in run["components"]] == ["native", "native"]


def test_a_native_fmu_already_built_from_the_same_sources_is_not_built_again(build_dir, native_fmus):
    path = Path(native_fmus["BallPlatePlant"])
    before = path.stat().st_mtime_ns
    assert cbuild.build_native("BallPlatePlant", build_dir) == path
    assert path.stat().st_mtime_ns == before


def test_a_sweep_with_native_runs_the_native_pair_with_the_same_rows(build_dir, native_fmus, tmp_path):
    from ballplate.analysis import sweep as sweeps

    path = tmp_path / "two.toml"
    path.write_text(
        '[sweep]\nname = "two"\nseed = 3\nsamples = 2\nstop_time = 0.3\n\n'
        '[axes]\n"plant.xb0" = { uniform = [-0.03, 0.03] }\n'
    )
    sw = sweeps.load(path)
    rows = {}
    for native in (False, True):
        base, data = sweeps.prepare(sw, build_dir, native)
        for model in ("BallPlatePlant", "TimeStateController"):
            fmu = next(c.fmu for c in base.components if model in c.fmu)
            assert (data[fmu] == Path(native_fmus[model]).read_bytes()) is native
        rows[native] = [sweeps.run_one(r, base, sw.stop_time, sw.step, data) for r in sw.runs()]
    assert len(rows[True]) == len(rows[False]) == 2
    for python, native in zip(rows[False], rows[True]):
        assert native.keys() == python.keys()
        for key in python.keys() - {"wall_time"}:
            assert repr(native[key]) == repr(python[key]), key  # repr: nan is nan


def test_validate_with_native_checks_the_native_plant_and_the_ssp_of_it(build_dir, tmp_path):
    code, out, err = run_main(["validate", "--native", "--build-dir", str(build_dir)], tmp_path)
    assert code == 0, out + err
    assert f"{build_dir / 'native' / 'BallPlatePlant.fmu'}: ok" in out
    assert f"{build_dir / 'native' / 'BallPlate.ssp'}: ok" in out


def test_export_ssp_with_native_packs_the_native_plant(build_dir, native_fmus, tmp_path):
    import zipfile

    code, out, err = run_main(["export-ssp", "--native", "--out", "n.ssp", "--build-dir", str(build_dir)], tmp_path)
    assert code == 0, err
    with zipfile.ZipFile(tmp_path / "n.ssp") as z:
        packed = {n: z.read(n) for n in z.namelist() if n.endswith(".fmu")}
    assert Path(native_fmus["BallPlatePlant"]).read_bytes() in packed.values()
