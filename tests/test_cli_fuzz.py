"""The command line never shows a traceback: every bad argument or file of every command gets one clear
line on stderr, `ballplate COMMAND: error: ...`, exit code 2 (a bad command line) or 1 (a bad file, a
run that cannot start), and leaves no file behind. Driven in-process through `main(argv)` with
hypothesis drawing the bad values for each option of each command."""
import contextlib
import io
import math
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ballplate import cli
from ballplate.analysis.sweep import METRICS

JUNK = bytes(range(256)) * 4


@pytest.fixture(scope="module")
def work(tmp_path_factory, fmus):
    """A folder with valid inputs (a run's CSV, a sweep file and results) and bad ones of every kind."""
    w = tmp_path_factory.mktemp("cli_fuzz")
    (w / "junk.bin").write_bytes(JUNK)
    (w / "empty.txt").write_text("")
    (w / "a_folder").mkdir()
    (w / "a_file.txt").write_text("not a folder\n")
    (w / "truncated.toml").write_text('[experiment]\nstop_time = 3\n[components.plant]\nfmu = "Ball')
    (w / "truncated.csv").write_text('"time","plant.xb","plant.yb"\n0.0,0.03,-0.02\n0.001,0.0')
    assert cli.main(["reference", "--stop-time", "0.01", "--out", str(w / "run.csv")]) == 3
    (w / "tiny.toml").write_text('[sweep]\nname = "tiny"\nstop_time = 0.01\n[axes]\n"plant.xb0" = { grid = [0.01] }\n')
    header = ["run", "plant.xb0", "plant.yb0", *METRICS]
    row = ["0", "0.01", "0.0", *("0" if m != "error" else "" for m in METRICS)]
    (w / "results.csv").write_text(",".join(header) + "\n" + ",".join(row) + "\n")
    return {"dir": w, "fmus": str(Path(fmus["BallPlatePlant"]).parent)}


def files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


# -- bad values, as text -------------------------------------------------------------------
JUNK_TEXT = st.sampled_from(["", "abc", "--", "1,5", "0x", "1e", "nan%", "\u00e9"])


def numbers(low=None, high=None, low_open=True):
    """Text that is not a finite number in (low, high] ([low, high] if not low_open)."""
    bad = [st.sampled_from(["nan", "inf", "-inf", "1e309", "-1e309"]), JUNK_TEXT]
    if low is not None:
        bad.append(st.floats(max_value=low, allow_nan=False, allow_infinity=False, exclude_max=not low_open).map(repr))
    if high is not None:
        bad.append(st.floats(min_value=high, allow_nan=False, allow_infinity=False, exclude_min=True).map(repr))
    return st.one_of(bad)


def wholes(low, high):
    """Text that is not a whole number from low to high."""
    return st.one_of(st.integers(max_value=low - 1).map(str), st.integers(min_value=high + 1).map(str),
                     st.floats(allow_nan=False).filter(lambda x: x != int(x) if math.isfinite(x) else True).map(repr),
                     JUNK_TEXT)


FMU_IN = st.sampled_from(["missing.fmu", "a_folder", "", "junk.bin", "a_file.txt", "empty.txt"])
CSV_IN = st.sampled_from(["missing.csv", "a_folder", "junk.bin", "empty.txt", "truncated.csv", "a_file.txt"])
TOML_IN = st.sampled_from(["missing.toml", "a_folder", "junk.bin", "truncated.toml", "a_file.txt"])


def out_files(*suffixes):
    """Output paths that cannot be written: a folder, under a file, under /proc, a wrong suffix."""
    ext = suffixes[0] if suffixes else ".out"
    bad = ["a_folder", f"a_file.txt/x{ext}", f"/proc/ballplate/x{ext}", ""]
    return st.sampled_from(bad + (["x.wrong"] if suffixes else []))


OUT_FOLDERS = st.sampled_from(["a_file.txt", "a_file.txt/sub", "/proc/ballplate", ""])
POS_TIME = numbers(0) | st.sampled_from(["1e300"])  # 1e300 s: more steps than a run may have

# command -> (valid arguments before the one under test, {option: bad values}); "" names the positional
CASES = {
    "simulate": (["--build-dir", "{fmus}", "--no-plot", "--out", "out/x.csv"], {
        "": TOML_IN, "--stop-time": POS_TIME, "--step": numbers(0) | st.sampled_from(["1e-300", "1e300"]),
        "--every": wholes(1, cli.MAX_STEPS), "--out": out_files(".csv"), "--plot": out_files(".png"),
        "--set": st.sampled_from(["plant.xb0", "plant.xb0=abc", "nosuch.x=1", "plant.xb0=nan", "plant.xb0='s'", "=1"]),
        "--build-dir": OUT_FOLDERS, "--animate": out_files(".gif"), "--fps": numbers(0, 100),
        "--speed": numbers(0, 1000), "--checkpoint": out_files(), "--resume": CSV_IN,
        "--algorithm": st.sampled_from(["euler", "", "JACOBI"]),
        "--order": st.sampled_from(["plant", "plant,plant", "plant,nosuch", "", ",", "controller,plant,plant"])}),
    "reference": ([], {"--stop-time": POS_TIME, "--step": numbers(0) | st.just("1e-300"), "--out": out_files(".csv")}),
    "plot": (["{run}"], {"": CSV_IN, "--out": out_files(".png"), "--l": numbers(0, 10), "--d": numbers(0, 10, False),
                         "--x-g": numbers(-10, 10), "--y-g": numbers(-10, 10), "--board-half-width": numbers(0, 10)}),
    "animate": (["{run}"], {"": CSV_IN, "--out": out_files(".gif"), "--fps": numbers(0, 100),
                            "--speed": numbers(0, 1000), "--ball-radius": numbers(0, 1)}),
    "report": (["{run}"], {"": CSV_IN, "--out": out_files(".html")}),
    "build": ([], {"--build-dir": OUT_FOLDERS, "--dest": OUT_FOLDERS}),
    "export-ssp": (["--build-dir", "{fmus}", "--out", "out/x.ssp"], {"": TOML_IN, "--out": out_files(".ssp")}),
    "export-crosscheck": (["xc"], {"": OUT_FOLDERS, "--stop-time": numbers(0, 1000)}),
    "validate": ([], {"--fmu": FMU_IN, "--ssp": FMU_IN}),
    "sweep": (["{tiny}", "--build-dir", "{fmus}"], {
        "": TOML_IN, "--workers": wholes(1, 256), "--out": out_files(".parquet"), "--keep-runs": OUT_FOLDERS}),
    "sweep-plot": (["{results}"], {"": CSV_IN, "--out": out_files(".png"), "--x": st.just("no_such_column"),
                                   "--map": st.sampled_from(["x", "a,b,c", "no,such"])}),
    "compare": ([], {"--starts": wholes(1, 400), "--workers": wholes(1, 256), "--out": OUT_FOLDERS}),
    "docs-figures": (["paper", "--build-dir", "{fmus}", "--out", "figs"], {
        "": st.sampled_from(["nope", "", "Paper", "paper.png"]), "--out": OUT_FOLDERS, "--workers": wholes(1, 256),
        "--build-dir": OUT_FOLDERS}),
    "bench": (["--build-dir", "{fmus}", "--cold", "0", "--no-plot"], {
        "--repeats": wholes(1, 1000), "--steps": wholes(1, 10**7), "--cold": wholes(0, 100)}),
}
PAIRS = [(command, option) for command, (_, options) in CASES.items() for option in options]


def run_main(argv: list[str], cwd: Path) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli.main(argv)
    finally:
        os.chdir(here)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("command, option", PAIRS)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_bad_value_gets_one_error_line_and_leaves_no_file(work, command, option, data):
    base, options = CASES[command]
    value = data.draw(options[option], label=option or "positional")
    w = work["dir"]
    fill = {"{fmus}": work["fmus"], "{run}": str(w / "run.csv"), "{tiny}": str(w / "tiny.toml"),
            "{results}": str(w / "results.csv")}
    args = [fill.get(a, a) for a in base]
    if option == "":  # the positional itself is bad: it replaces the valid one, if the command has one
        args = [value, *args[1:]] if base and not base[0].startswith("--") else [value, *args]
    else:
        args += [f"{option}={value}"]  # one token, so that a value like "-1" is not taken for an option
    before = files(w)
    code, out, err = run_main([command, *args], w)
    if command == "validate" and code == 1 and not err:  # a file that is not an FMU or SSP is a problem found
        assert "problem" in out
        return
    assert code in (1, 2), (args, code, out, err)
    lines = err.strip().splitlines()
    assert lines and lines[0].startswith(f"ballplate {command}: error:"), (args, err)
    assert "Traceback" not in err and "unexpected" not in err, (args, err)
    assert len(lines) == 1, (args, err)
    assert files(w) == before, (args, sorted(files(w) - before))


def test_an_unexpected_error_is_one_line_naming_its_type_and_debug_shows_the_traceback(work, monkeypatch):
    import ballplate.analysis.case as case

    def broken(*a, **k):
        raise KeyError("boom")

    monkeypatch.setattr(case, "draw_csv", broken)
    run = str(work["dir"] / "run.csv")
    code, _, err = run_main(["plot", run], work["dir"])
    assert code == 1 and err.strip() == ("ballplate plot: error: unexpected KeyError: 'boom' "
                                         "(--debug or BALLPLATE_DEBUG=1 shows the traceback)")
    code, _, err = run_main(["--debug", "plot", run], work["dir"])
    assert code == 1 and "Traceback" in err and err.strip().splitlines()[-1].startswith("ballplate plot: error:")


def test_version_and_the_exit_codes_are_in_the_help(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip().startswith("ballplate ")
    for command in CASES:
        assert cli.main([command, "--help"]) == 0
        assert "Exit codes:" in capsys.readouterr().out, command
