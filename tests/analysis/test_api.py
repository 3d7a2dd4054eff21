"""ballplate.simulate, the one-call API: it runs the paper case as `ballplate simulate` does (the same CSV,
byte for byte, and the same summary), its start values and settings take effect, it runs on FMI 3.0, a bad
argument is one clear error before anything is built, and it writes no file unless asked."""

import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from test_cli_fuzz import run_main  # cli.main in a folder: its exit code, stdout and stderr

import ballplate
from ballplate.analysis import api
from ballplate.cosim.system import MasterError


@pytest.fixture(scope="module")
def build_dir(fmus) -> Path:
    return Path(fmus["BallPlatePlant"]).parent


@pytest.fixture(scope="module")
def paper(build_dir, tmp_path_factory):
    """The paper case through the call (CSV asked for, rows kept) and through `ballplate simulate`."""
    out = tmp_path_factory.mktemp("paper")
    result = ballplate.simulate(build_dir=build_dir, csv=out / "api.csv")
    code, stdout, stderr = run_main(["simulate", "--out", "cli.csv", "--no-plot", "--build-dir", str(build_dir)], out)
    assert code == 0, stderr
    return result, out / "cli.csv", stdout


def test_the_call_is_the_package_attribute_imported_only_when_used():
    assert ballplate.simulate is api.simulate
    with pytest.raises(AttributeError, match="no attribute 'nosuch'"):
        ballplate.nosuch  # noqa: B018
    code = (
        "import sys, ballplate; assert 'ballplate.analysis' not in sys.modules, 'imported at import'; "
        "f = ballplate.simulate; assert 'ballplate.analysis.api' in sys.modules; print(f.__module__)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "ballplate.analysis.api", proc.stderr


def test_the_paper_case_gives_the_csv_of_the_command_line_byte_for_byte(paper):
    result, cli_csv, _ = paper
    assert result.csv.read_bytes() == cli_csv.read_bytes()
    assert result.csv.with_name("api.run.json").is_file() and result.plot is None


def test_the_rows_are_the_values_of_the_csv_to_the_last_bit(paper):
    result, cli_csv, _ = paper
    header, *lines = cli_csv.read_text().splitlines()
    assert result.columns == tuple(name.strip('"') for name in header.split(","))
    expected = np.array([[float(v) for v in line.split(",")] for line in lines])
    assert result.data.dtype == np.float64 and result.data.shape == (30001, len(result.columns))
    assert np.array_equal(result.data.view(np.uint64), expected.view(np.uint64))  # bits, -0.0 too
    assert result["time"][-1] == 30.0 and result.steps == 30000
    assert np.array_equal(result["plant.xb"], result.data[:, result.columns.index("plant.xb")])


def test_the_summary_is_the_one_the_command_line_prints(paper):
    result, _, stdout = paper
    assert result.converged and result.summary.converged
    assert abs(result.summary.t_1e6 - 9.524) < 1e-9
    printed = stdout.splitlines()
    assert printed[0] == "<built-in paper>: gauss-seidel, h = 0.001 s, 30000 steps to t = 30 s"
    assert printed[1 : 1 + len(result.summary.lines())] == result.summary.lines()


def test_a_column_that_is_not_there_is_a_key_error_naming_the_columns(paper):
    with pytest.raises(KeyError, match="no column 'plant.nosuch'; columns: time, plant"):
        paper[0]["plant.nosuch"]


def test_start_values_take_effect_as_a_mapping_and_as_command_line_texts(build_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    moved = ballplate.simulate(
        stop_time=0.05, start={"plant.xb0": 0.01, "plant.yb0": np.float64(-0.005)}, build_dir=build_dir
    )
    assert moved["plant.xb"][0] == 0.01 and moved["plant.yb"][0] == -0.005 and not moved.converged
    texts = ballplate.simulate(stop_time=0.05, start=["plant.xb0=0.01", "plant.yb0=-0.005"], build_dir=build_dir)
    assert np.array_equal(moved.data, texts.data)
    paper = ballplate.simulate(stop_time=0.05, build_dir=build_dir)
    assert paper["plant.xb"][0] == 0.03 and not np.array_equal(paper["plant.x_ball"], moved["plant.x_ball"])
    assert list(tmp_path.iterdir()) == []


def test_settings_take_effect(build_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = ballplate.simulate(
        stop_time=0.1, step=0.002, every=5, algorithm="jacobi", order="plant, controller", build_dir=build_dir
    )
    assert r.steps == 50 and len(r.data) == 11 and r["time"][1] == 0.01
    assert (r.scenario.algorithm, r.scenario.order, r.scenario.every) == ("jacobi", ("plant", "controller"), 5)
    assert r.scenario.step == 0.002 and r.scenario.stop_time == 0.1  # the scenario as run


def test_fmi3_runs_the_paper_case_as_fmi2_does(build_dir, fmus3, tmp_path):
    both = tmp_path / "build"
    shutil.copytree(build_dir, both, ignore=shutil.ignore_patterns("fmi3", "native"))  # the FMI 2.0 ones only
    shutil.copytree(Path(fmus3["BallPlatePlant"]).parent, both / "fmi3")  # up to date: not built again
    r2 = ballplate.simulate(stop_time=0.2, start={"plant.xb0": 0.01}, fmi=2, build_dir=both)
    r3 = ballplate.simulate(stop_time=0.2, start={"plant.xb0": 0.01}, fmi=3, build_dir=both)
    assert [Path(c.fmu).parent for c in r3.scenario.components] == [both / "fmi3"] * 2
    assert [Path(c.fmu).parent for c in r2.scenario.components] == [both] * 2
    for name in ("time", "plant.xb", "plant.x_ball", "controller.q1_dot", "controller.phase"):
        assert np.array_equal(r2[name], r3[name]), name
    assert r3["plant.xb"][0] == 0.01
    # the summary's orientation comes from the plant's ball_qw.. columns, which FMI 3.0 names ball_q[1]..
    assert r2.summary.differences(r3.summary) == []


def test_no_file_is_written_unless_asked(build_dir, tmp_path, monkeypatch):
    work, temp = tmp_path / "work", tmp_path / "temp"
    work.mkdir(), temp.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setattr(tempfile, "tempdir", str(temp))

    def written(folder):  # files but the FMUs the master unpacks once per process (ballplate_fmus_*, gone at exit)
        return [
            p
            for p in folder.rglob("*")
            if p.is_file() and not p.relative_to(folder).parts[0].startswith("ballplate_fmus_")
        ]

    seen = []
    r = ballplate.simulate(stop_time=0.01, build_dir=build_dir, progress=lambda f: seen.append(written(temp)))
    assert r.csv is None and r.plot is None and len(r.data) == 11
    assert seen and all(files == [] for files in seen)  # not even a temporary file: the rows stay in memory
    assert list(work.iterdir()) == [] and written(temp) == []
    quiet = ballplate.simulate(stop_time=0.01, build_dir=build_dir, keep=False)
    assert quiet.data.shape == (0, len(r.columns)) and quiet.summary.differences(r.summary) == []
    assert list(work.iterdir()) == []


def test_csv_and_plot_true_write_where_the_command_line_writes(build_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = ballplate.simulate(stop_time=0.01, build_dir=build_dir, csv=True)
    assert r.csv == Path("results/paper.csv") and r.plot is None
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["paper.csv", "paper.run.json"]
    r = ballplate.simulate(stop_time=0.01, build_dir=build_dir, csv=True, plot=True, keep=False)
    assert r.plot == Path("results/paper.png") and r.plot.stat().st_size > 10_000 and len(r.data) == 0
    r = ballplate.simulate(stop_time=0.01, build_dir=build_dir, csv="out/mine.csv", plot="out/mine.svg")
    assert r.csv.is_file() and r.plot == Path("out/mine.svg") and r.plot.is_file() and len(r.data) == 11


NAN = math.nan


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        (dict(stop_time=0), ValueError, "stop_time 0: must be a finite number > 0 s"),
        (dict(stop_time=NAN), ValueError, "stop_time nan: must be a finite number > 0 s"),
        (dict(stop_time="30"), ValueError, "stop_time '30': must be a finite number > 0 s"),
        (dict(step=-0.001), ValueError, "step -0.001: must be a finite number > 0 s"),
        (
            dict(stop_time=1e300),
            ValueError,
            "stop time 1e+300 s with step 0.001 s gives 1e+303 steps; must be 1 to 1e+09",
        ),
        (dict(stop_time=1e-9), ValueError, "stop time 1e-09 s with step 0.001 s gives 1e-06 steps"),
        (dict(fmi=4), ValueError, "fmi 4: must be 2 or 3"),
        (dict(fmi=True), ValueError, "fmi True: must be 2 or 3"),
        (dict(algorithm="euler"), ValueError, "algorithm 'euler': must be 'gauss-seidel' or 'jacobi'"),
        (dict(every=0), ValueError, "every 0: must be a whole number from 1 to 1e+09"),
        (dict(every=1.5), ValueError, "every 1.5: must be a whole number"),
        (dict(order=[]), ValueError, "order []: must list instance names"),
        (dict(order="plant,"), ValueError, "order 'plant,': must list instance names"),
        (dict(start={"plantxb0": 1}), ValueError, "start 'plantxb0': expected 'instance.variable'"),
        (
            dict(start={"nosuch.x": 1}),
            ValueError,
            "start 'nosuch.x': no instance 'nosuch' (instances: plant, controller)",
        ),
        (dict(start={"plant.xb0": NAN}), ValueError, "start 'plant.xb0': nan is not a number"),
        (dict(start={"plant.xb0": "0.01"}), ValueError, "start 'plant.xb0': '0.01' is not a number"),
        (dict(start=5), ValueError, "start 5: must be a mapping"),
        (dict(start=["plant.xb0"]), MasterError, "--set 'plant.xb0': expected instance.variable=value"),
        (dict(start="plant.xb0=abc"), MasterError, "'abc' is not a number or true/false"),
        (dict(csv="out.txt"), ValueError, "csv 'out.txt': must be False, True or a path ending in .csv"),
        (dict(plot=True), ValueError, "plot True: the figure is drawn from the run's CSV; give csv too"),
        (dict(csv=True, plot="run.jpg"), ValueError, "plot 'run.jpg': must be False, True or a path ending in .png"),
        (dict(csv="same.csv", checkpoint="same.csv"), ValueError, "checkpoint same.csv: the run's CSV too"),
        (dict(keep="yes"), ValueError, "keep 'yes': must be True or False"),
        (dict(progress=1), ValueError, "progress 1: must be a function"),
        (dict(build_dir=""), ValueError, "build_dir '': must be a path"),
        (dict(scenario="missing.toml"), MasterError, "scenario file missing.toml does not exist"),
        (dict(scenario=3), ValueError, "scenario 3: must be a path"),
    ],
)
def test_a_bad_argument_is_one_clear_error_before_anything_is_built(kwargs, error, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(error) as caught:
        ballplate.simulate(**{"build_dir": "b", **kwargs})
    assert message in str(caught.value) and "\n" not in str(caught.value)
    assert list(tmp_path.iterdir()) == []  # no build, no output


def test_an_unknown_variable_is_a_master_error_naming_the_fmus_variables(build_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(MasterError, match="has no variable 'nosuch'; it has: ball_angle"):
        ballplate.simulate(stop_time=0.01, start={"plant.nosuch": 1.0}, build_dir=build_dir)
