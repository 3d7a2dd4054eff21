"""The command line, run in a subprocess as a user runs it (and in this process where a test watches what
happens inside: which outputs a scenario gets, what a long command says before it starts)."""

import re
import subprocess
import sys
import zipfile
from importlib import resources
from pathlib import Path

import pytest
from fmpy.util import read_csv
from test_cli_fuzz import commands, run_main  # each command's parser; cli.main in a folder: exit code, stdout, stderr


def ballplate(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "ballplate", *args], capture_output=True, text=True, cwd=cwd, timeout=600
    )


@pytest.mark.parametrize(
    "command, words",
    [
        (
            (),
            [
                "simulate",
                "plot",
                "animate",
                "report",
                "reference",
                "build",
                "bench",
                "export-ssp",
                "export-crosscheck",
                "validate",
                "sweep",
                "sweep-plot",
                "compare",
                "Exit codes",
            ],
        ),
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
        (("docs-figures",), ["--quick", "--out", "--workers", "results/docs-figures-quick"]),
        (("compare",), ["--quick", "--starts"]),
    ],
)
def test_help_lists_every_option(command, words):
    proc = ballplate(*command, "--help")
    assert proc.returncode == 0
    for w in words:
        assert w in proc.stdout, w


# `ballplate ARGS` as `python -m ballplate` runs it, then one more line: whether numpy was imported
HELP_IMPORTS = """import runpy, sys
sys.argv = ["ballplate", *sys.argv[1:]]
try:
    runpy.run_module("ballplate", run_name="__main__", alter_sys=True)
except SystemExit as exc:
    code = exc.code
print(f"exit {code}, numpy imported: {'numpy' in sys.modules}")
"""


@pytest.mark.parametrize("command", [None, *commands()])
def test_help_imports_no_numpy(command):
    """--help builds every parser (their ranges, the built-in sweeps' and figures' names) and answers at once."""
    args = [command, "--help"] if command else ["--help"]
    proc = subprocess.run([sys.executable, "-c", HELP_IMPORTS, *args], capture_output=True, text=True, timeout=120)
    assert proc.stdout.startswith("usage: ballplate"), proc.stderr
    assert proc.stdout.splitlines()[-1] == "exit 0, numpy imported: False"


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
    proc = ballplate(
        "simulate",
        "--stop-time",
        "1",
        "--no-plot",
        "--out",
        str(tmp_path / "short.csv"),
        "--set",
        "plant.xb0=0.01",
        "--build-dir",
        str(build_dir),
    )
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
    # at the lower bounds of --repeats and --steps (the fuzz test leaves them to this one); --cold and
    # --native-sweep at 1, so that their rows are printed
    build_dir = Path(fmus["BallPlatePlant"]).parent
    proc = ballplate(
        "bench",
        *("--repeats", "1", "--steps", "5", "--cold", "1", "--no-plot", "--build-dir", str(build_dir)),
        *("--native-sweep", "1", "--no-callgrind"),  # the counts: tests/native/test_native_bench.py
    )
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for label in (
        "1. floor",
        "2. our master",
        "3. in-process",
        "4. co-simulation",
        "fmpy.simulate_fmu",
        "5. cold start",
    ):
        assert label in out, label
    assert "x floor (target <= 1.2)" in out and "x in-process (target <= 2)" in out
    assert "imports" in out and "run" in out and "csv" in out
    assert (
        "7. native FMUs: build" in out
        and "7. native pair in a C host (callgrind): not measured (--no-callgrind)" in out
    )
    assert "x that floor (target <= 1.3)" in out and "x faster (target >= 5), the same rows" in out


def test_bench_native_prints_the_native_kinds_lines_alone(fmus):
    build_dir = Path(fmus["BallPlatePlant"]).parent
    proc = ballplate(
        "bench", "--native", "--repeats", "1", "--steps", "5", "--no-callgrind", "--build-dir", str(build_dir)
    )
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "7. native FMUs: build" in out and "x that floor (target <= 1.3)" in out
    assert "1. floor" not in out and "4. co-simulation" not in out and "x faster" not in out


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


@pytest.mark.parametrize(
    "fault", ["missing", "not a zip", "no model description", "bad connection", "typo", "unknown start value"]
)
def test_cli_faults_give_one_error_line_exit_1_and_no_complete_csv(fmus, tmp_path, fault):
    build_dir = Path(fmus["BallPlatePlant"]).parent
    toml = tmp_path / "s.toml"
    text = resources.files("ballplate.analysis").joinpath("scenarios", "paper.toml").read_text()
    text = text.replace("[output]\n", f'[output]\ncsv = "{tmp_path / "out.csv"}"\n')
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
    elif fault == "unknown start value":
        text = text.replace("[components.plant.start]\n", "[components.plant.start]\nnosuch = 1.0\n")
    else:
        text = text.replace("stop_time =", "stop_tme =")
    toml.write_text(text)
    proc = ballplate("simulate", str(toml), "--no-plot", "--build-dir", str(build_dir))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    first = proc.stderr.strip().splitlines()[0]
    assert first.startswith("ballplate simulate: error:") and "Traceback" not in proc.stderr
    expected = {
        "missing": "nope.fmu",
        "not a zip": "junk.fmu",
        "no model description": "empty.fmu",
        "bad connection": "xbb",
        "typo": "stop_tme",
        "unknown start value": "nosuch",
    }[fault]
    assert expected in first
    assert not (tmp_path / "out.csv").exists() and not (tmp_path / "out.run.json").exists()


PAPER_TOML = resources.files("ballplate.analysis").joinpath("scenarios", "paper.toml").read_text()


def test_a_copied_scenario_writes_its_own_results_and_the_paper_case_still_writes_results_paper(fmus, tmp_path):
    build_dir = str(Path(fmus["BallPlatePlant"]).parent)
    (tmp_path / "mycase.toml").write_text(PAPER_TOML)
    proc = ballplate("simulate", "mycase.toml", "--stop-time", "0.01", "--build-dir", build_dir, cwd=tmp_path)
    assert proc.returncode == 3, proc.stderr
    assert "csv: results/mycase.csv" in proc.stdout and "plot: results/mycase.png" in proc.stdout
    results = tmp_path / "results"
    assert sorted(p.name for p in results.iterdir()) == ["mycase.csv", "mycase.png", "mycase.run.json"]
    mine = (results / "mycase.csv").read_bytes()
    proc = ballplate("simulate", "--stop-time", "0.02", "--no-plot", "--build-dir", build_dir, cwd=tmp_path)
    assert proc.returncode == 3, proc.stderr  # README's first command, shorter: results/paper.csv, as it says
    assert "csv: results/paper.csv" in proc.stdout and len(read_csv(str(results / "paper.csv"))) == 21
    assert (results / "mycase.csv").read_bytes() == mine and (results / "paper.run.json").is_file()


def test_a_scenario_that_names_its_outputs_keeps_them_and_the_plot_follows_out(fmus, tmp_path):
    build_dir = str(Path(fmus["BallPlatePlant"]).parent)
    named = PAPER_TOML.replace("[output]\n", '[output]\ncsv = "out/named.csv"\nplot = "out/named.svg"\n')
    (tmp_path / "named.toml").write_text(named)
    (tmp_path / "other.toml").write_text(PAPER_TOML)
    assert (
        ballplate("simulate", "named.toml", "--stop-time", "0.01", "--build-dir", build_dir, cwd=tmp_path).returncode
        == 3
    )
    assert (
        ballplate(
            "simulate",
            "other.toml",
            "--stop-time",
            "0.01",
            "--out",
            "mine/run.csv",
            "--build-dir",
            build_dir,
            cwd=tmp_path,
        ).returncode
        == 3
    )
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["named.csv", "named.run.json", "named.svg"]
    assert sorted(p.name for p in (tmp_path / "mine").iterdir()) == ["run.csv", "run.png", "run.run.json"]
    assert not (tmp_path / "results").exists()


def spy(monkeypatch, module, name: str, result=None, call: bool = False) -> list[tuple]:
    """Replace module.name by a function that records stderr so far and its arguments, then calls the real
    one (call) or returns result; the records."""
    real, seen = getattr(module, name), []

    def watch(*args, **kwargs):
        seen.append((sys.stderr.getvalue(), args, kwargs))
        return real(*args, **kwargs) if call else result

    monkeypatch.setattr(module, name, watch)
    return seen


BUILDING = (  # what `simulate` says before it builds the FMUs into b/
    r"simulate: building BallPlatePlant.fmu and TimeStateController.fmu "
    r"\((self-contained|host-Python), FMI 2.0\) into b"
)


def test_a_command_that_builds_the_fmus_says_so_in_one_line_on_stderr_before_it_builds(monkeypatch, tmp_path):
    from ballplate.fmu import build

    seen = spy(monkeypatch, build, "_build_one", call=True)
    argv = ["simulate", "--stop-time", "0.001", "--no-plot", "--build-dir", "b", "--out", "run.csv"]
    code, out, err = run_main(argv, tmp_path)
    assert code == 3, err
    assert len(seen) == 2 and re.fullmatch(rf"(ballplate: warning: .*\n)?{BUILDING}\n", seen[0][0]), seen[0][0]
    assert err == seen[0][0]  # the one line, said before the first FMU was built; nothing after it
    assert out.startswith("<built-in paper>: gauss-seidel, h = 0.001 s, 1 steps to t = 0.001 s\n")  # stdout: the run's


def test_a_command_whose_fmus_are_up_to_date_says_nothing_of_a_build(fmus, tmp_path):
    build_dir = str(Path(fmus["BallPlatePlant"]).parent)
    code, out, err = run_main(["simulate", "--stop-time", "0.001", "--no-plot", "--build-dir", build_dir], tmp_path)
    assert code == 3 and err == "" and "csv: results/paper.csv" in out


def test_export_ssp_of_a_scenario_names_the_ssp_after_it(monkeypatch, tmp_path):
    from ballplate.analysis import interop

    (tmp_path / "mycase.toml").write_text(PAPER_TOML)
    seen = spy(monkeypatch, interop, "export_scenario_ssp", result=tmp_path / "x.ssp")
    monkeypatch.setattr(interop, "left_out", lambda ssp: None)  # (no SSP written to read back)
    assert run_main(["export-ssp", "mycase.toml", "--build-dir", "b"], tmp_path)[0] == 0
    assert run_main(["export-ssp", "--build-dir", "b", "--fmi", "3"], tmp_path)[0] == 0
    assert seen[0][1][2] == Path("b/mycase.ssp") and seen[1][1][2] is None  # None: BallPlate.ssp beside the FMUs


ABOUT = r"about \d+ (s|min)"


def test_docs_figures_says_how_many_runs_and_how_long_before_it_starts(monkeypatch, tmp_path):
    from ballplate.analysis import figures

    seen = spy(monkeypatch, figures, "make_figures", result=[])
    assert run_main(["docs-figures"], tmp_path)[0] == 0
    assert run_main(["docs-figures", "--quick", "paper", "imperfections"], tmp_path)[0] == 0
    (said, args, kwargs), (said_quick, args_quick, kwargs_quick) = seen
    assert re.fullmatch(
        rf"docs-figures: 997 runs \(paper 1, imperfections 960, lag-mismatch 36\), {ABOUT} on 2 "
        rf"workers \(--quick: 37 runs, {ABOUT}, into results/docs-figures-quick\)\n",
        said,
    ), said
    assert re.fullmatch(
        rf"docs-figures --quick: 33 runs \(paper 1, imperfections 32\), {ABOUT} on 2 workers\n", said_quick
    ), said_quick
    assert args[1] == Path("docs/figures") and not kwargs["quick"]
    assert args_quick[1] == Path("results/docs-figures-quick") and kwargs_quick["quick"]


def test_docs_figures_quick_makes_a_map_from_fewer_runs(fmus, monkeypatch, tmp_path):
    from ballplate.analysis import figures

    build_dir = str(Path(fmus["BallPlatePlant"]).parent)
    seen = spy(monkeypatch, figures, "make_figures", call=True)
    code, out, err = run_main(
        ["docs-figures", "lag-mismatch", "--quick", "--out", "figs", "--build-dir", build_dir], tmp_path
    )
    assert code == 0, err
    assert re.match(rf"docs-figures --quick: 4 runs \(lag-mismatch 4\), {ABOUT} on 2 workers\n", seen[0][0]), seen
    assert "runs: 4 " in out and (tmp_path / "figs" / "lag-mismatch-map.png").stat().st_size > 10_000


def test_compare_says_how_many_runs_and_how_long_before_it_starts_and_quick_takes_20_starts(monkeypatch, tmp_path):
    from ballplate.analysis import compare

    seen = spy(monkeypatch, compare, "write", result=(tmp_path / "compare.md", tmp_path / "compare.png", ""))
    assert run_main(["compare"], tmp_path)[0] == 0
    assert run_main(["compare", "--quick", "--workers", "1"], tmp_path)[0] == 0
    (said, args, _), (said_quick, args_quick, _) = seen
    assert re.fullmatch(
        rf"compare: 1203 runs of the in-process loop \(3 turn rules from the nominal start and all 400 "
        rf"starts of the robustness box\), {ABOUT} on 2 workers \(--quick: 63 runs, {ABOUT}\)\n",
        said,
    ), said
    assert re.fullmatch(
        rf"compare --quick: 63 runs of the in-process loop \(3 turn rules from the nominal start and "
        rf"the first 20 starts of the robustness box\), {ABOUT} on 1 worker\n",
        said_quick,
    ), said_quick
    assert args[1:] == (None, 2) and args_quick[1:] == (compare.QUICK_STARTS, 1) == (20, 1)


def test_a_long_sweep_says_how_many_runs_and_how_long_before_it_starts_a_short_one_does_not(
    fmus, monkeypatch, tmp_path
):
    from ballplate.analysis import sweep

    build_dir = str(Path(fmus["BallPlatePlant"]).parent)
    (tmp_path / "tiny.toml").write_text(
        '[sweep]\nname = "tiny"\nstop_time = 0.01\n[axes]\n"plant.xb0" = { grid = [0.01, 0.02] }\n'
    )
    seen = spy(monkeypatch, sweep, "run_sweep", call=True)
    code, out, err = run_main(["sweep", "tiny.toml", "--workers", "1", "--build-dir", build_dir], tmp_path)
    assert code == 0, err
    assert seen[0][0] == "" and "runs: 2 " in out and (tmp_path / "results" / "tiny.parquet").is_file()
    seen = spy(monkeypatch, sweep, "run_sweep", result=[])
    assert run_main(["sweep", "robustness", "--build-dir", build_dir], tmp_path)[0] == 0
    assert (
        run_main(["sweep", "robustness", "--scheduler", "tcp://host:8786", "--build-dir", build_dir], tmp_path)[0] == 0
    )
    assert re.fullmatch(r"sweep: 400 runs of robustness, about \d+ min on 2 workers\n", seen[0][0]), seen[0][0]
    assert re.fullmatch(
        r"sweep: 400 runs of robustness, about \d+ min of worker time on the scheduler "
        r"tcp://host:8786\n",
        seen[1][0],
    ), seen[1][0]
