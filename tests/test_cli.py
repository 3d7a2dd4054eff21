"""The command line, run in a subprocess as a user runs it."""
import subprocess
import sys
import zipfile
from importlib import resources
from pathlib import Path

import pytest
from fmpy.util import read_csv


def ballplate(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ballplate", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


@pytest.mark.parametrize("command, words", [
    ((), ["simulate", "plot", "animate", "report", "reference", "build", "bench", "export-ssp", "export-crosscheck",
          "validate", "sweep", "sweep-plot", "compare", "Exit codes"]),
    (("compare",), ["--starts", "--workers", "--out"]),
    (("animate",), ["csv", "--out", "--fps", "--speed", "--ball-radius", "ballplate[video]"]),
    (("report",), ["csv", "--out"]),
    (("simulate",), ["--animate", "--fps", "--speed"]),
    (("sweep",), ["robustness", "--scheduler", "--workers", "--out", "--resume", "--keep-runs"]),
    (("simulate",), ["--checkpoint", "--resume", "--timings"]),
    (("simulate",), ["SCENARIO", "--stop-time", "--step", "--algorithm", "--out", "--plot", "--set", "--every"]),
    (("plot",), ["csv", "--out", "--l", "--d"]),
    (("reference",), ["--stop-time", "--step", "--out"]),
    (("build",), ["--build-dir", "--dest", "--force", "--fmi"]),
    (("simulate",), ["--fmi", "--order"]),
    (("bench",), ["--repeats", "--steps", "--cold", "--no-plot"]),
])
def test_help_lists_every_option(command, words):
    proc = ballplate(*command, "--help")
    assert proc.returncode == 0
    for w in words:
        assert w in proc.stdout, w


def test_simulate_runs_the_paper_case_end_to_end(fmus, tmp_path):
    build_dir = Path(fmus["BallPlatePlant"]).parent
    csv, png = tmp_path / "paper.csv", tmp_path / "paper.png"
    proc = ballplate("simulate", "--out", str(csv), "--plot", str(png), "--build-dir", str(build_dir))
    assert proc.returncode == 0, proc.stderr
    assert "converged: yes" in proc.stdout and "phase switches" in proc.stdout
    assert len(read_csv(str(csv))) == 30001
    assert png.stat().st_size > 10_000


def test_simulate_that_does_not_converge_exits_3(fmus, tmp_path):
    build_dir = Path(fmus["BallPlatePlant"]).parent
    proc = ballplate("simulate", "--stop-time", "1", "--no-plot", "--out", str(tmp_path / "short.csv"),
                     "--set", "plant.xb0=0.01", "--build-dir", str(build_dir))
    assert proc.returncode == 3, proc.stderr
    assert "converged: NO" in proc.stdout
    assert read_csv(str(tmp_path / "short.csv"))["plant.xb"][0] == 0.01


def test_simulate_with_a_scenario_typo_is_one_clear_error(tmp_path):
    f = tmp_path / "typo.toml"
    f.write_text('[experiment]\nstep_size = 0.001\n[components.plant]\nfmu = "BallPlatePlant"\n')
    proc = ballplate("simulate", str(f))
    assert proc.returncode == 1
    assert "error:" in proc.stderr and "step_size" in proc.stderr and "allowed:" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_plot_draws_a_png_from_a_reference_csv(tmp_path):
    csv = tmp_path / "ref.csv"
    assert ballplate("reference", "--stop-time", "2", "--out", str(csv)).returncode == 3
    proc = ballplate("plot", str(csv), "--out", str(tmp_path / "ref.png"))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "ref.png").stat().st_size > 10_000


def test_bench_prints_every_figure_with_its_ratio(fmus):
    build_dir = Path(fmus["BallPlatePlant"]).parent
    proc = ballplate("bench", "--repeats", "1", "--steps", "300", "--cold", "1", "--no-plot", "--build-dir", str(build_dir))
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for label in ("1. floor", "2. our master", "3. in-process", "4. co-simulation", "fmpy.simulate_fmu", "5. cold start"):
        assert label in out, label
    assert "x floor (target <= 1.2)" in out and "x in-process (target <= 2)" in out
    assert "imports" in out and "run" in out and "csv" in out


def test_validate_reports_no_problem_for_the_fmus_and_the_ssp(fmus):
    build_dir = Path(fmus["BallPlatePlant"]).parent
    proc = ballplate("validate", "--build-dir", str(build_dir))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count(": ok") == 3 and "BallPlate.ssp: ok" in proc.stdout


def test_validate_reports_a_broken_ssp_and_exits_1(tmp_path):
    import zipfile

    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("SystemStructure.ssd", "<notssd/>")
    proc = ballplate("validate", "--ssp", str(bad), cwd=tmp_path)
    assert proc.returncode == 1 and "bad.ssp: 1 problem(s)" in proc.stdout
    assert ".fmu" not in proc.stdout  # the SSP named, nothing else: no FMU built or checked
    assert not (tmp_path / "build").exists()


@pytest.mark.parametrize("fault", ["missing", "not a zip", "no model description", "bad connection", "typo"])
def test_cli_faults_give_one_error_line_exit_1_and_no_complete_csv(fmus, tmp_path, fault):
    build_dir = Path(fmus["BallPlatePlant"]).parent
    toml = tmp_path / "s.toml"
    text = resources.files("ballplate.analysis").joinpath("scenarios", "paper.toml").read_text()
    text = text.replace('csv = "results/paper.csv"', f'csv = "{tmp_path / "out.csv"}"')
    if fault == "missing":
        text = text.replace('fmu = "BallPlatePlant"', f'fmu = "{tmp_path / "nope.fmu"}"')
    elif fault == "not a zip":
        (tmp_path / "junk.fmu").write_bytes(b"junk")
        text = text.replace('fmu = "BallPlatePlant"', f'fmu = "{tmp_path / "junk.fmu"}"')
    elif fault == "no model description":
        with zipfile.ZipFile(tmp_path / "empty.fmu", "w") as z:
            z.writestr("resources/x", "x")
        text = text.replace('fmu = "BallPlatePlant"', f'fmu = "{tmp_path / "empty.fmu"}"')
    elif fault == "bad connection":
        text = text.replace('"plant.xb_sensed -> controller.xb"', '"plant.xbb -> controller.xb"')
    else:
        text = text.replace("stop_time =", "stop_tme =")
    toml.write_text(text)
    proc = ballplate("simulate", str(toml), "--no-plot", "--build-dir", str(build_dir))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    first = proc.stderr.strip().splitlines()[0]
    assert first.startswith("ballplate simulate: error:") and "Traceback" not in proc.stderr
    expected = {"missing": "nope.fmu", "not a zip": "junk.fmu", "no model description": "empty.fmu",
                "bad connection": "xbb", "typo": "stop_tme"}[fault]
    assert expected in first
    assert not (tmp_path / "out.csv").exists()
