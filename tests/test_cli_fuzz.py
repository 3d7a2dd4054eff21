"""Every argument the help allows works, and every other one is one clear error. Driven in-process through
`main(argv)`, for every option of every command (read from the parser, so that a new option without a case
fails `test_every_option_of_every_command_has_bad_values`):

- bad values (hypothesis: NaN, inf, out of range, not numbers, empty, missing files, folders, binary junk,
  truncated CSV and TOML, unwritable paths, unknown names): one line on stderr, `ballplate COMMAND: error:
  ...`, exit code 2 (a bad command line) or 1 (a bad file, a run that cannot start), and no file left;
- the bounds of each number option, as its --help states them (from its type, the object that checks
  them): at a closed bound and just inside an open one the value is taken, just outside it is refused;
- allowed values at those bounds, run for real with the cheapest settings (runs of one or two steps,
  `bench` with one repetition): the exit code each one should give, never a traceback.
"""

import argparse
import contextlib
import io
import math
import os
from importlib import resources
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ballplate import cli
from ballplate.analysis.sweep import METRICS
from ballplate.cli.args import MAX_STEPS, Number, Whole

JUNK = bytes(range(256)) * 4


@pytest.fixture(scope="module")
def work(tmp_path_factory, fmus):
    """A folder with valid inputs (runs' CSVs, a scenario, a sweep file and results, an SSP) and bad ones of
    every kind."""
    w = tmp_path_factory.mktemp("cli_fuzz")
    (w / "junk.bin").write_bytes(JUNK)
    (w / "empty.txt").write_text("")
    (w / "a_folder").mkdir()
    (w / "a_file.txt").write_text("not a folder\n")
    (w / "truncated.toml").write_text('[experiment]\nstop_time = 3\n[components.plant]\nfmu = "Ball')
    (w / "truncated.csv").write_text('"time","plant.xb","plant.yb"\n0.0,0.03,-0.02\n0.001,0.0')
    assert cli.main(["reference", "--stop-time", "0.01", "--out", str(w / "run.csv")]) == 3
    assert cli.main(["reference", "--stop-time", "0.001", "--out", str(w / "short.csv")]) == 3  # two rows
    (w / "tiny.toml").write_text('[sweep]\nname = "tiny"\nstop_time = 0.01\n[axes]\n"plant.xb0" = { grid = [0.01] }\n')
    header = ["run", "plant.xb0", "plant.yb0", *METRICS]
    row = ["0", "0.01", "0.0", *("0" if m != "error" else "" for m in METRICS)]
    (w / "results.csv").write_text(",".join(header) + "\n" + ",".join(row) + "\n")
    text = resources.files("ballplate.analysis").joinpath("scenarios", "paper.toml").read_text()
    (w / "scenario.toml").write_text(text)
    build = str(Path(fmus["BallPlatePlant"]).parent)
    assert cli.main(["export-ssp", "--build-dir", build, "--out", str(w / "paper.ssp")]) == 0
    fill = {
        "{fmus}": build,
        "{plant}": fmus["BallPlatePlant"],
        "{ssp}": str(w / "paper.ssp"),
        **{
            f"{{{name}}}": str(w / f)
            for name, f in (
                ("run", "run.csv"),
                ("short", "short.csv"),
                ("tiny", "tiny.toml"),
                ("results", "results.csv"),
                ("scenario", "scenario.toml"),
            )
        },
    }
    return {"dir": w, "fill": fill}


def files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


def commands() -> dict[str, argparse.ArgumentParser]:
    """Each command's parser."""
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """A command's options by their first name ("" for its positional), --help left out."""
    return {
        (a.option_strings[0] if a.option_strings else ""): a
        for a in parser._actions
        if not isinstance(a, argparse._HelpAction)
    }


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
    return st.one_of(
        st.integers(max_value=low - 1).map(str),
        st.integers(min_value=high + 1).map(str),
        st.floats(allow_nan=False).filter(lambda x: x != int(x) if math.isfinite(x) else True).map(repr),
        JUNK_TEXT,
    )


def out_of_range(action: argparse.Action):
    """Bad text for a number option, from the range its type checks (the range its --help states)."""
    t = action.type
    return numbers(t.low, t.high, t.low_open) if isinstance(t, Number) else wholes(t.low, t.high)


class Range:
    """Bad values of a number option: out of the range its type checks (out_of_range), and these."""

    def __init__(self, *more: str):
        self.more = more

    def values(self, action: argparse.Action):
        return out_of_range(action) | st.sampled_from(self.more) if self.more else out_of_range(action)


RANGE = Range()
FMU_IN = st.sampled_from(["missing.fmu", "a_folder", "", "junk.bin", "a_file.txt", "empty.txt"])
CSV_IN = st.sampled_from(["missing.csv", "a_folder", "junk.bin", "empty.txt", "truncated.csv", "a_file.txt", ""])
TOML_IN = st.sampled_from(["missing.toml", "a_folder", "junk.bin", "truncated.toml", "a_file.txt", ""])
FILE_IN = st.sampled_from(["missing.pem", "a_folder", ""])
FMI = st.sampled_from(["1", "4", "2.0", "two", ""])
FLAG = st.sampled_from(["1", "yes", ""])  # a flag takes no value: --force=1


def out_files(*suffixes):
    """Output paths that cannot be written: a folder, under a file, under /proc, a wrong suffix, empty."""
    ext = suffixes[0] if suffixes else ".out"
    bad = ["a_folder", f"a_file.txt/x{ext}", f"/proc/ballplate/x{ext}", ""]
    return st.sampled_from(bad + (["x.wrong"] if suffixes else []))


OUT_FOLDERS = st.sampled_from(["a_file.txt", "a_file.txt/sub", "/proc/ballplate", ""])
COLUMN = st.sampled_from(["no_such_column", "", " "])

# command -> (valid arguments before the one under test, {option: bad values}); "" names the positional
CASES = {
    "simulate": (
        ["--build-dir", "{fmus}", "--no-plot", "--out", "out/x.csv"],
        {
            "": TOML_IN,
            "--stop-time": Range("1e300"),  # 1e300 s: more steps than a run may have
            "--step": Range("1e-300", "1e300"),
            "--every": RANGE,
            "--out": out_files(".csv"),
            "--plot": out_files(".png"),
            "--set": st.sampled_from(
                ["plant.xb0", "plant.xb0=abc", "nosuch.x=1", "plant.xb0=nan", "plant.xb0='s'", "=1", "", "plant.=1"]
            ),
            "--build-dir": OUT_FOLDERS,
            "--animate": out_files(".gif"),
            "--fps": RANGE,
            "--speed": RANGE,
            "--checkpoint": out_files(),
            "--resume": CSV_IN,
            "--algorithm": st.sampled_from(["euler", "", "JACOBI"]),
            "--order": st.sampled_from(["plant", "plant,plant", "plant,nosuch", "", ",", "controller,plant,plant"]),
            "--fmi": FMI,
            "--native": FLAG,
            "--no-plot": FLAG,
            "--timings": FLAG,
        },
    ),
    "reference": ([], {"--stop-time": Range("1e300"), "--step": Range("1e-300"), "--out": out_files(".csv")}),
    "plot": (
        ["{run}"],
        {
            "": CSV_IN,
            "--out": out_files(".png"),
            "--l": RANGE,
            "--d": RANGE,
            "--x-g": RANGE,
            "--y-g": RANGE,
            "--board-half-width": RANGE,
        },
    ),
    "animate": (
        ["{run}"],
        {"": CSV_IN, "--out": out_files(".gif"), "--fps": RANGE, "--speed": RANGE, "--ball-radius": RANGE},
    ),
    "report": (["{run}"], {"": CSV_IN, "--out": out_files(".html")}),
    "build": (
        [],
        {"--build-dir": OUT_FOLDERS, "--fmi": FMI, "--force": FLAG, "--host-python": FLAG, "--native": FLAG},
    ),
    "export-ssp": (
        ["--build-dir", "{fmus}", "--out", "out/x.ssp"],
        {"": TOML_IN, "--out": out_files(".ssp"), "--fmi": FMI, "--native": FLAG, "--build-dir": OUT_FOLDERS},
    ),
    "export-crosscheck": (
        ["xc"],
        {"": OUT_FOLDERS, "--stop-time": RANGE, "--fmi": FMI, "--native": FLAG, "--build-dir": OUT_FOLDERS},
    ),
    "validate": ([], {"--fmu": FMU_IN, "--ssp": FMU_IN, "--fmi": FMI, "--native": FLAG, "--build-dir": OUT_FOLDERS}),
    "sweep": (
        ["{tiny}", "--build-dir", "{fmus}"],
        {
            "": TOML_IN,
            "--workers": RANGE,
            "--out": out_files(".parquet"),
            "--keep-runs": OUT_FOLDERS,
            "--scheduler": st.sampled_from(
                ["", " ", "nonsense", "tcp//host:8786", "tls://host", "host:port", "tcp://host:8786/x"]
            ),
            "--tls-ca": FILE_IN | st.just("{run}"),  # a file, but without the other two and a scheduler
            "--tls-cert": FILE_IN | st.just("{run}"),
            "--tls-key": FILE_IN | st.just("{run}"),
            "--run-timeout": RANGE,
            "--native": FLAG,
            "--resume": FLAG,
            "--table": FLAG,
            "--build-dir": OUT_FOLDERS,
        },
    ),
    "sweep-plot": (
        ["{results}"],
        {
            "": CSV_IN,
            "--out": out_files(".png"),
            "--x": COLUMN,
            "--y": COLUMN,
            "--map": st.sampled_from(["x", "a,b,c", "no,such", ""]),
        },
    ),
    "compare": ([], {"--starts": RANGE, "--workers": RANGE, "--out": OUT_FOLDERS, "--quick": FLAG}),
    "docs-figures": (
        ["paper", "--build-dir", "{fmus}", "--out", "figs"],
        {
            "": st.sampled_from(["nope", "", "Paper", "paper.png"]),
            "--out": OUT_FOLDERS,
            "--workers": RANGE,
            "--build-dir": OUT_FOLDERS,
            "--quick": FLAG,
        },
    ),
    "bench": (
        ["--build-dir", "{fmus}", "--cold", "0", "--no-plot"],
        {
            "--repeats": RANGE,
            "--steps": RANGE,
            "--cold": RANGE,
            "--no-plot": FLAG,
            "--callgrind-pythonfmu": FLAG,
            "--no-callgrind": FLAG,
            "--native": FLAG,
            "--native-sweep": RANGE,
            "--sweep-runs": RANGE,
            "--build-dir": OUT_FOLDERS,
        },
    ),
}
PAIRS = [(command, option) for command, (_, opts) in CASES.items() for option in opts]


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


def said(err: str, command: str) -> list[str]:
    """stderr's lines but the announcement a long command makes before it starts ("compare: 1203 runs ...")."""
    return [
        line
        for line in err.strip().splitlines()
        if not line.startswith((f"{command}: ", f"{command} --quick: ", "ballplate: warning:"))
    ]


def assert_one_error_line(command: str, argv: list[str], err: str, log_may_follow: bool = False) -> None:
    """stderr holds one line `ballplate COMMAND: error: ...` (a run's FMU log may follow it), no traceback."""
    lines = said(err, command)
    assert lines and lines[0].startswith(f"ballplate {command}: error:"), (argv, err)
    assert "Traceback" not in err and "unexpected" not in err, (argv, err)
    assert len(lines) == 1 or (log_may_follow and all(line.startswith("  ") for line in lines[1:])), (argv, err)


def test_every_option_of_every_command_has_bad_values():
    parsers = commands()
    assert set(CASES) == set(parsers)
    for command, parser in parsers.items():
        assert set(CASES[command][1]) == set(options(parser)), command


@pytest.mark.parametrize("command, option", PAIRS)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_bad_value_gets_one_error_line_and_leaves_no_file(work, command, option, data):
    base, opts = CASES[command]
    bad = opts[option]
    if isinstance(bad, Range):
        bad = bad.values(options(commands()[command])[option])
    drawn = data.draw(bad, label=option or "positional")
    drawn = work["fill"].get(drawn, drawn)
    w = work["dir"]
    args = [work["fill"].get(a, a) for a in base]
    if option == "":  # the positional itself is bad: it replaces the valid one, if the command has one
        args = [drawn, *args[1:]] if base and not base[0].startswith("--") else [drawn, *args]
    else:
        args += [f"{option}={drawn}"]  # one token, so that a value like "-1" is not taken for an option
    before = files(w)
    code, out, err = run_main([command, *args], w)
    if command == "validate" and code == 1 and not err:  # a file that is not an FMU or SSP is a problem found
        assert "problem" in out
        return
    assert code in (1, 2), (args, code, out, err)
    assert_one_error_line(command, args, err)
    assert files(w) == before, (args, sorted(files(w) - before))


# -- the bounds the help states ------------------------------------------------------------------
def bound_values(t) -> tuple[list[str], list[str]]:
    """(values the type must take, values it must refuse): each bound, closed, and just inside and just
    outside it."""
    if isinstance(t, Whole):
        return [str(t.low), str(t.high)], [str(t.low - 1), str(t.high + 1)]
    inside, outside = [], ["nan", "inf", "-inf"]
    if t.low is not None:
        just_below, just_above = math.nextafter(t.low, -math.inf), math.nextafter(t.low, math.inf)
        inside += [repr(just_above)] + ([] if t.low_open else [repr(float(t.low))])
        outside += [repr(just_below)] + ([repr(float(t.low))] if t.low_open else [])
    if t.high is not None:
        inside.append(repr(float(t.high)))
        outside.append(repr(math.nextafter(t.high, math.inf)))
    else:
        inside.append("1e308")
    return inside, outside


NUMBER_OPTIONS = [
    (command, name)
    for command, parser in commands().items()
    for name, action in options(parser).items()
    if isinstance(action.type, (Number, Whole))
]
# the positionals a command needs besides the option under test (files that exist: their types check them)
NEEDS = {
    "plot": ["{run}"],
    "animate": ["{run}"],
    "report": ["{run}"],
    "export-crosscheck": ["xc"],
    "sweep": ["{tiny}"],
    "sweep-plot": ["{results}"],
}


@pytest.mark.parametrize("command, option", NUMBER_OPTIONS)
def test_a_number_option_takes_its_bounds_and_refuses_just_beyond_them(work, command, option, capsys):
    parser = commands()[command]
    action = options(parser)[option]
    assert action.type.allowed() in " ".join(parser.format_help().split()), (command, option)  # --help states it
    inside, outside = bound_values(action.type)
    needs = [work["fill"].get(a, a) for a in NEEDS.get(command, [])]
    for value in inside:
        ns = cli.build_parser().parse_args([command, *needs, f"{option}={value}"])
        assert getattr(ns, action.dest) == action.type(value), (command, option, value)
    for value in outside:
        with pytest.raises(SystemExit) as exit_:
            cli.build_parser().parse_args([command, *needs, f"{option}={value}"])
        assert exit_.value.code == 2, (command, option, value)
        err = capsys.readouterr().err
        assert err.startswith(f"ballplate {command}: error: argument {option}") and err.count("\n") == 1, err


# -- allowed values, run --------------------------------------------------------------------------
TINY = repr(5e-324)  # just inside (0, ...]
ABOVE_MINUS_10 = repr(math.nextafter(-10.0, math.inf))  # just inside (-10, 10]


def sim(*more: str) -> list[str]:
    return ["simulate", "--build-dir", "{fmus}", *more]


def sweep(*more: str) -> list[str]:
    return ["sweep", "{tiny}", "--build-dir", "{fmus}", "--workers", "1", *more]


# Each case: the commands run one after another in one fresh folder, with the exit code each must give.
# Not run here, too long for a test, and checked by hand: export-crosscheck --stop-time 1000 (0, 73 s),
# compare --starts 400 (the default), bench at its upper bounds, --workers 256 (256 processes).
ALLOWED = {
    "simulate one step, the default CSV": [(sim("--stop-time", "0.001", "--no-plot"), 3)],
    "simulate less than a step": [(sim("--stop-time", TINY, "--no-plot"), 1)],
    "simulate the step at its bounds": [
        (sim("--stop-time", "0.002", "--step", "0.002", "--out", "a.csv", "--plot", "a.pdf"), 3),
        (sim("--step", TINY), 1),
    ],
    "simulate --every at its bounds": [
        (sim("--stop-time", "0.002", "--every", "1", "--no-plot"), 3),
        (sim("--stop-time", "0.002", "--every", str(MAX_STEPS), "--plot", "e.svg"), 3),
    ],
    "simulate --animate at the bounds of --fps and --speed": [
        (sim("--stop-time", "0.002", "--no-plot", "--animate", "--fps", "0.01", "--speed", "0.001"), 3),
        (
            sim(
                "--stop-time",
                "0.002",
                "--no-plot",
                "--out",
                "m.csv",
                "--animate",
                "m.mp4",
                "--fps",
                "100",
                "--speed",
                "1000",
            ),
            3,
        ),
    ],
    "simulate a scenario on FMI 3.0, Jacobi, another order": [
        (
            sim(
                "{scenario}",
                "--stop-time",
                "0.002",
                "--no-plot",
                "--fmi",
                "3",
                "--algorithm",
                "jacobi",
                "--order",
                "plant,controller",
                "--timings",
                "--set",
                "plant.xb0=0.01",
            ),
            3,
        )
    ],
    "simulate --set an unknown variable": [(sim("--stop-time", "0.002", "--no-plot", "--set", "plant.nosuch=1"), 1)],
    "simulate --set a value the FMU refuses": [
        (sim("--stop-time", "0.002", "--no-plot", "--set", "plant.xb0=true"), 1)
    ],
    "simulate --checkpoint then --resume": [
        (sim("--stop-time", "0.002", "--no-plot", "--out", "c.csv", "--checkpoint", "c.ck"), 3),
        (sim("--stop-time", "0.004", "--no-plot", "--out", "r.csv", "--resume", "c.ck"), 3),
    ],
    "simulate --checkpoint onto its own CSV": [
        (sim("--stop-time", "0.002", "--no-plot", "--out", "same.csv", "--checkpoint", "same.csv"), 1)
    ],
    "reference at its bounds": [
        (["reference", "--stop-time", "0.001"], 3),
        (["reference", "--stop-time", TINY, "--step", TINY], 3),
        (["reference", "--stop-time", "0.0005"], 3),
        (["reference", "--stop-time", "0.01", "--step", "0.01", "--out", "r.csv"], 3),
    ],
    "plot at its bounds": [
        (
            [
                "plot",
                "{run}",
                "--out",
                "p.png",
                "--l",
                "10",
                "--d",
                "0",
                "--x-g",
                "10",
                "--y-g",
                ABOVE_MINUS_10,
                "--board-half-width",
                "10",
            ],
            0,
        ),
        (
            ["plot", "{run}", "--out", "p.pdf", "--l", TINY, "--d", "10", "--board-half-width", TINY],
            1,
        ),  # d >= 2 l: no pantograph
        (["plot", "{run}", "--out", "p.svg", "--x-g", ABOVE_MINUS_10, "--y-g", "10"], 0),
    ],
    "animate at its bounds": [
        (["animate", "{short}", "--out", "a.gif", "--fps", "0.01", "--speed", "0.001", "--ball-radius", "1"], 0),
        (["animate", "{short}", "--out", "a.mp4", "--fps", "100", "--speed", "1000", "--ball-radius", TINY], 0),
        (["animate", "{short}", "--out", "b.gif", "--fps", "100", "--speed", "0.001"], 0),
    ],
    "report": [(["report", "{short}", "--out", "r.htm"], 0)],
    "build": [
        (["build", "--build-dir", "{fmus}"], 0),
        (["build", "--build-dir", "{fmus}", "--fmi", "3"], 0),
        (["build", "--dest", "host", "--host-python", "--force"], 0),
    ],
    "export-ssp": [
        (["export-ssp", "--build-dir", "{fmus}", "--out", "x.ssp"], 0),
        (["export-ssp", "{scenario}", "--build-dir", "{fmus}", "--fmi", "3", "--out", "y.ssp"], 0),
    ],
    "export-crosscheck": [
        (["export-crosscheck", "xc", "--build-dir", "{fmus}", "--stop-time", TINY], 0),
        (["export-crosscheck", "xc3", "--build-dir", "{fmus}", "--fmi", "3", "--stop-time", "0.01"], 0),
    ],
    "validate": [
        (["validate", "--build-dir", "{fmus}"], 0),
        (["validate", "--build-dir", "{fmus}", "--fmi", "3"], 0),
        (["validate", "--fmu", "{plant}", "--ssp", "{ssp}"], 0),
        (["validate", "--fmu", "{run}"], 1),
    ],
    "sweep, then --resume": [
        (sweep("--out", "s.parquet", "--run-timeout", "0", "--table", "--keep-runs", "kept"), 0),
        (sweep("--out", "s.parquet", "--resume"), 0),
    ],
    "sweep with the shortest time limit": [(sweep("--out", "t.parquet", "--run-timeout", TINY), 0)],
    "sweep on a scheduler that is not there": [
        (sweep("--scheduler", "tls://127.0.0.1:1", "--tls-ca", "{run}", "--tls-cert", "{run}", "--tls-key", "{run}"), 1)
    ],
    "sweep with TLS files but no scheduler": [
        (sweep("--tls-ca", "{run}", "--tls-cert", "{run}", "--tls-key", "{run}"), 1)
    ],
    "sweep-plot": [
        (["sweep-plot", "{results}", "--out", "sp.png", "--x", "plant.xb0", "--y", "plant.yb0"], 0),
        (["sweep-plot", "{results}", "--out", "sp.svg", "--map", "plant.xb0,plant.yb0"], 0),
        (["sweep-plot", "{results}", "--out", "sp2.png"], 1),
    ],  # one run: nothing swept to map
    # compare at its lower bounds (--starts 1 --workers 1): tests/analysis/test_compare.py's command-line
    # test runs at them (a compare costs half a minute)
    "compare --quick with --starts": [(["compare", "--quick", "--starts", "5"], 2)],
    # bench's other lower bounds (--repeats 1, --steps 5): tests/test_cli.py's bench test runs at them (a
    # bench costs a minute: its builds)
    "bench at its lower bounds": [(["bench", "--build-dir", "{fmus}", "--sweep-runs", "1"], 0)],
    "docs-figures": [(["docs-figures", "paper", "--build-dir", "{fmus}", "--out", "f", "--workers", "1"], 0)],
}
EXITS = {"simulate": {0, 1, 3}, "reference": {0, 1, 3}}  # what each command may give; the others: 0, 1 (2: a
# bad command line)


def test_every_command_runs_with_allowed_values():
    assert {argv[0] for steps in ALLOWED.values() for argv, _ in steps} == set(commands())


@pytest.mark.parametrize("case", list(ALLOWED))
def test_allowed_values_at_the_bounds_run_without_a_traceback(work, case, tmp_path):
    for argv, expected in ALLOWED[case]:
        argv = [work["fill"].get(a, a) for a in argv]
        code, out, err = run_main(argv, tmp_path)
        assert code == expected and code in EXITS.get(argv[0], {0, 1, 2}), (argv, code, out, err)
        assert "Traceback" not in err and "unexpected" not in err, (argv, err)
        if argv[0] == "validate" and code == 1:  # a problem found, printed
            assert "problem" in out and not err, (argv, out, err)
        elif code in (1, 2):
            assert_one_error_line(argv[0], argv, err, log_may_follow=argv[0] == "simulate")


def test_an_unexpected_error_is_one_line_naming_its_type_and_debug_shows_the_traceback(work, monkeypatch):
    import ballplate.analysis.plot as plot

    def broken(*a, **k):
        raise KeyError("boom")

    monkeypatch.setattr(plot, "draw_csv", broken)
    run = str(work["dir"] / "run.csv")
    code, _, err = run_main(["plot", run], work["dir"])
    assert code == 1 and err.strip() == (
        "ballplate plot: error: unexpected KeyError: 'boom' (--debug or BALLPLATE_DEBUG=1 shows the traceback)"
    )
    code, _, err = run_main(["--debug", "plot", run], work["dir"])
    assert code == 1 and "Traceback" in err and err.strip().splitlines()[-1].startswith("ballplate plot: error:")


def test_version_and_the_exit_codes_are_in_the_help(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip().startswith("ballplate ")
    for command in CASES:
        assert cli.main([command, "--help"]) == 0
        assert "Exit codes:" in capsys.readouterr().out, command
