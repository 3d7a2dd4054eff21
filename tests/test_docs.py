"""The documentation site: it builds with warnings as errors, its variable tables come from the
model descriptions, its getting-started notebook runs when it is built, and what its pages state
that can be checked mechanically holds for the product: the options the command-line page names,
the variable names and counts, the wiring and the SSP's connections, an FMU's files, the modules,
the keys of scenario and sweep files."""

import argparse
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted([*DOCS.glob("*.md"), *DOCS.glob("reference/*.md"), ROOT / "README.md"])


def build_site(config: Path, site: Path, build_dir: str, **env: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, BALLPLATE_DOCS_BUILD_DIR=build_dir, NO_MKDOCS_2_WARNING="1", **env)
    return subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config), "-d", str(site)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )


@pytest.fixture(scope="module")
def site(fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    proc = build_site(ROOT / "mkdocs.yml", out, str(Path(fmus["BallPlatePlant"]).parent))
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_the_site_builds_with_warnings_as_errors(site):
    out, proc = site
    assert "WARNING" not in proc.stderr
    for page in ("index.html", "getting-started/index.html", "variables/index.html", "reference/model/index.html"):
        assert (out / page).stat().st_size > 5_000, page


def test_a_broken_link_fails_the_site_build(fmus, tmp_path):
    docs = tmp_path / "docs"
    shutil.copytree(ROOT / "docs", docs)
    shutil.copy(ROOT / "mkdocs.yml", tmp_path / "mkdocs.yml")
    page = docs / "reliability.md"
    page.write_text(page.read_text() + "\nSee [the missing page](no-such-page.md).\n")
    proc = build_site(
        tmp_path / "mkdocs.yml",
        tmp_path / "site",
        str(Path(fmus["BallPlatePlant"]).parent),
        BALLPLATE_DOCS_RUN_NOTEBOOKS="0",
    )  # the notebook need not run for this
    assert proc.returncode != 0
    said = proc.stdout + proc.stderr
    assert "WARNING" in said and "no-such-page.md" in said and "strict mode" in said


@pytest.mark.parametrize("model", ["BallPlatePlant", "TimeStateController"])
def test_the_variables_page_lists_every_variable_of_the_model_description_with_its_start_and_unit(site, fmus, model):
    out, _ = site
    html = (out / "variables" / "index.html").read_text()
    section = html.split(f'id="{model.lower()}"')[1].split("<h2 id=")[0]
    rows = re.findall(
        r"<tr>\s*<td><code>([^<]+)</code></td>\s*<td>([^<]*)</td>\s*<td>([^<]*)</td>\s*<td>([^<]*)</td>"
        r"\s*<td>([^<]*)</td>",
        section,
    )
    md = read_model_description(fmus[model])
    assert [r[0] for r in rows] == sorted(
        (v.name for v in md.modelVariables), key=[v.name for v in md.modelVariables].index
    )
    by_name = {v.name: v for v in md.modelVariables}
    for name, vtype, variability, start, unit in rows:
        v = by_name[name]
        assert (vtype, variability, unit) == (v.type, v.variability, v.unit or "")
        if v.type == "Real" and v.start is not None:
            assert float(start) == float(v.start)  # the shipped default, to the last bit


def test_the_api_reference_is_generated_from_the_docstrings(site):
    out, _ = site
    html = (out / "reference" / "model" / "index.html").read_text()
    from ballplate.model import timestate

    assert 'id="ballplate.model.timestate.ControllerParams"' in html
    first_line = timestate.ControllerParams.__doc__.strip().splitlines()[0].split("(")[0][:40]
    assert first_line in html


# -- the notebook -------------------------------------------------------------------------------
def _hook(name: str):
    spec = importlib.util.spec_from_file_location(f"docs_hook_{name}", DOCS / "hooks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_site_runs_the_getting_started_notebook_and_shows_its_outputs(site):
    out, _ = site
    html = (out / "getting-started" / "index.html").read_text()
    assert "9.524 s to |chi| &lt;= 1e-6 after 1 phase switch(es)" in html  # the cell's printed output
    assert "BallPlatePlant BallPlatePlant.fmu" in html and "ball moved 9." in html
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(images) == 1 and len(images[0]) * 3 // 4 > 10_000  # the figure of the plot cell


def test_a_notebook_cell_that_fails_fails_the_site_build(fmus, tmp_path, monkeypatch):
    from mkdocs.exceptions import PluginError

    monkeypatch.setenv("BALLPLATE_DOCS_BUILD_DIR", str(Path(fmus["BallPlatePlant"]).parent))
    page = tmp_path / "nb.md"
    page.write_text(
        "---\njupyter:\n  jupytext:\n    text_representation:\n      extension: .md\n"
        "      format_name: markdown\n  kernelspec:\n    display_name: Python 3\n    language: python\n"
        "    name: python3\n---\n\n# A notebook\n\n```python\nprint('first')\n```\n\n"
        "```python\nraise ValueError('cell two is broken')\n```\n"
    )
    with pytest.raises(PluginError, match="cell two is broken"):
        _hook("notebook").executed(page)


# -- options: the command-line page against the parsers ------------------------------------------
OPTION = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")
COMMAND = re.compile(r"\bballplate\s+(?:--debug\s+)?([a-z][a-z0-9-]*)")
SPAN = re.compile(r"``(.+?)``|`([^`]+)`")


def _options(parser: argparse.ArgumentParser) -> set[str]:
    return {o for a in parser._actions for o in a.option_strings if o.startswith("--")}


def _parsers() -> tuple[set[str], dict[str, set[str]]]:
    """The options of `ballplate` itself, and of each command, from the parser the CLI runs."""
    from ballplate.cli import build_parser

    top = build_parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return _options(top), {name: _options(p) for name, p in sub.choices.items()}


def _units(text: str):
    """(heading, unit) for each table row, each sentence of prose and each line of a code block."""
    heading, block, in_code = "", [], False

    def flush():
        prose = " ".join(block)
        block.clear()
        return [(heading, u) for u in re.split(r"(?<=[.!?])\s+(?=[A-Z(`])", prose) if u.strip()]

    for line in text.splitlines():
        if line.startswith("```"):
            yield from flush()
            in_code = not in_code
        elif in_code:
            yield heading, line
        elif line.startswith("#"):
            yield from flush()
            heading = line
        elif line.startswith("|"):
            yield from flush()
            if not re.fullmatch(r"[|\s:-]+", line):
                yield heading, line
        elif not line.strip():
            yield from flush()
        else:
            block.append(line.strip())
    yield from flush()


def _named_options(text: str, commands: dict[str, set[str]]):
    """(the commands an option is documented under, the option) for every option the text names. A
    code span `ballplate COMMAND ...` names options of COMMAND; else the command its section's heading
    names, else the commands its table row or sentence names (`ballplate COMMAND`), else any command."""

    def named(text):
        return {c for c in COMMAND.findall(text) if c in commands}

    for heading, unit in _units(text):
        context = named(heading) or named(unit) or set(commands)
        rest = unit
        for span in SPAN.finditer(unit):
            code = span.group(1) or span.group(2)
            m = next((m for m in COMMAND.finditer(code) if m.group(1) in commands), None)
            if m:
                for option in OPTION.findall(re.split(r"&&|\||;|#", code[m.end() :])[0]):
                    yield {m.group(1)}, option
                rest = rest.replace(span.group(0), " ")
        for option in OPTION.findall(rest):
            yield context, option


def test_every_option_the_command_line_page_names_is_an_option_of_its_command():
    top, commands = _parsers()
    named = list(_named_options((DOCS / "command-line.md").read_text(), commands))
    assert len(named) >= 10 and len(commands) >= 14
    wrong = sorted(
        f"{option} (under {', '.join(sorted(where)) if len(where) < len(commands) else 'any command'})"
        for where, option in named
        if option not in top and not any(option in commands[c] for c in where)
    )
    assert not wrong, f"options the command-line page names that its commands do not have: {wrong}"


def test_every_ballplate_command_line_on_any_page_uses_options_that_command_has():
    top, commands = _parsers()
    lines = 0
    for page in PAGES:
        for _heading, unit in _units(page.read_text()):
            for code in [g1 or g2 for g1, g2 in SPAN.findall(unit)] or ([unit] if not unit.startswith("|") else []):
                for m in COMMAND.finditer(code):
                    if m.group(1) not in commands:
                        continue
                    lines += 1
                    bad = [
                        o
                        for o in OPTION.findall(re.split(r"&&|\||;|#", code[m.end() :])[0])
                        if o not in commands[m.group(1)] | top
                    ]
                    assert not bad, f"{page.name}: `{code}`: {m.group(1)} has no {bad}"
    assert lines >= 30


def test_every_option_of_every_command_is_on_the_command_line_page():
    top, commands = _parsers()
    covered = {
        (c, option)
        for where, option in _named_options((DOCS / "command-line.md").read_text(), commands)
        for c in where
        if option in commands[c]
    }
    missing = sorted(
        f"{c} {o}" for c, options in commands.items() for o in options if o != "--help" and (c, o) not in covered
    )
    assert not missing, f"options the command-line page does not name under their command: {missing}"


# -- variables: names and counts the pages state -------------------------------------------------
MODELS = {
    "plant": "BallPlatePlant",
    "controller": "TimeStateController",
    "BallPlatePlant": "BallPlatePlant",
    "TimeStateController": "TimeStateController",
}


def _prose(text: str) -> str:
    """The text without its fenced code blocks."""
    return re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)


@pytest.fixture(scope="module")
def variables(fmus, fmus3):
    """{FMI version: {model: [variables of its model description]}}."""
    return {
        v: {m: read_model_description(path).modelVariables for m, path in built.items()}
        for v, built in ((2, fmus), (3, fmus3))
    }


def test_the_variable_counts_the_pages_state_are_those_of_the_model_descriptions(variables):
    """'the plant's 26 outputs', 'the FMI 3.0 plant has 20 outputs', 'the controller's 11 inputs': a
    count of all of a model's variables of one causality, in FMI 3.0 if the phrase says so, else in
    FMI 2.0 or 3.0; and 'N of the plant's M outputs have `initial="exact"`'."""
    count = re.compile(
        r"(?:(FMI [23])\.0 )?\b(plant|controller|BallPlatePlant|TimeStateController)(?:'s| has) (\d+) "
        r"(inputs|outputs|parameters)\b"
    )
    initial = re.compile(
        r"(\d+) of the (plant|controller)'s (?:(\d+) )?(inputs|outputs|parameters) have "
        r"`initial=\"(\w+)\"`"
    )

    def counted(model, causality, versions, initial_value=None):
        return {
            sum(v.causality == causality and initial_value in (None, v.initial) for v in variables[fmi][model])
            for fmi in versions
        }

    found = 0
    for page in PAGES:
        text = " ".join(_prose(page.read_text()).split())
        for fmi, who, n, causality in count.findall(text):
            versions = [int(fmi[-1])] if fmi else [2, 3]
            found += 1
            assert int(n) in counted(MODELS[who], causality[:-1], versions), (page.name, who, n, causality)
        for n, who, total, causality, value in initial.findall(text):
            found += 1
            matches = [
                fmi
                for fmi in (2, 3)
                if int(n) in counted(MODELS[who], causality[:-1], [fmi], value)
                and (not total or int(total) in counted(MODELS[who], causality[:-1], [fmi]))
            ]
            assert matches, (page.name, n, who, total, causality, value)
    assert found >= 8


def test_every_instance_variable_the_pages_name_is_a_variable_of_that_fmu(variables):
    """`plant.xb0`, `controller.turn_rule`, `plant.ball_q_sensed[1]`: the instances of the built-in
    scenario, in FMI 2.0 or (an array element) FMI 3.0."""
    names = {(fmi, m): {v.name: v for v in vs} for fmi, by_model in variables.items() for m, vs in by_model.items()}
    mention = re.compile(r"(?<![\w./\[])(plant|controller)\.([a-z_][a-z0-9_]*)(?:\[(\d+)\])?")
    found = 0
    for page in PAGES:
        for who, name, index in mention.findall(_prose(page.read_text())):
            found += 1
            model = MODELS[who]
            if index:
                v = names[3, model].get(name)
                assert v is not None and 1 <= int(index) <= int(v.dimensions[0].start), (page.name, who, name, index)
            else:
                assert name in names[2, model] or name in names[3, model], (page.name, f"{who}.{name}")
    assert found >= 10


def test_the_variables_page_states_how_the_fmi3_variants_differ(variables):
    only2 = {
        m: [v.name for v in vs if v.name not in {w.name for w in variables[3][m]}] for m, vs in variables[2].items()
    }
    only3 = {
        m: [v.name for v in vs if v.name not in {w.name for w in variables[2][m]}] for m, vs in variables[3].items()
    }
    assert only2["TimeStateController"] == [] and only3["TimeStateController"] == ["time"]
    assert only3["BallPlatePlant"] == ["time", "ball_q", "ball_q_sensed"] and len(only2["BallPlatePlant"]) == 8
    page = " ".join((DOCS / "variables.md").read_text().split())
    intro = page.split("## BallPlatePlant")[0]
    assert set(re.findall(r"`(ball_q\w*)`", intro)) == {*only2["BallPlatePlant"], *only3["BallPlatePlant"][1:]}
    assert "`time`" in intro and "eight scalar outputs" in intro


# -- the wiring and the SSP ----------------------------------------------------------------------
def _wiring() -> list[tuple[str, str, str]]:
    """(controller input, plant output in FMI 2.0, in FMI 3.0): the rows of other-tools.md's table."""
    section = (DOCS / "other-tools.md").read_text().split("## Wiring")[1].split("\n## ")[0]
    return re.findall(r"^\| `(\w+)` \| `([\w\[\]]+)` \| `([\w\[\]]+)` \|$", section, flags=re.M)


def _ssp_connections(fmus: dict[str, str], fmi: int, tmp_path: Path) -> list[tuple[str, str, str, str]]:
    """(start element, connector, end element, connector) of each connection of the SSP that
    `ballplate export-ssp --fmi FMI` writes, the session's FMUs (up to date) in its build folder."""
    from ballplate.analysis import builtin, interop

    folder = builtin.fmu_folder(tmp_path / "build", fmi)
    folder.mkdir(parents=True)
    for path in fmus.values():
        (folder / Path(path).name).symlink_to(path)
    with zipfile.ZipFile(interop.export_scenario_ssp(None, tmp_path / "build", tmp_path / "BallPlate.ssp", fmi)) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    return re.findall(
        r'<ssd:Connection startElement="(\w+)" startConnector="([\w\[\]]+)" endElement="(\w+)" '
        r'endConnector="(\w+)"',
        ssd,
    )


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_wiring_table_lists_every_controller_input_as_the_scenario_and_the_ssp_connect_it(
    variables, fmus, fmus3, fmi, tmp_path
):
    from ballplate.analysis import builtin

    rows = _wiring()
    inputs = [v.name for v in variables[fmi]["TimeStateController"] if v.causality == "input"]
    assert [r[0] for r in rows] == inputs and len(inputs) == 11
    plant = {v.name: v for v in variables[fmi]["BallPlatePlant"]}
    sources = [r[1] if fmi == 2 else r[2] for r in rows]
    for source in sources:
        name = source.split("[")[0]
        assert name in plant and plant[name].causality == "output", source
    scenario = builtin.load_scenario()  # the built-in paper case, named as `simulate --fmi N` runs it
    if fmi == 3:
        scenario = builtin.for_fmi3(scenario)
    table = sorted(
        [
            *(("plant", s, "controller", i) for s, i in zip(sources, inputs)),
            *(("controller", q, "plant", q) for q in ("q1_dot", "q2_dot", "q3_dot")),
        ]
    )
    assert len(table) == 14 and sorted(c.ends() for c in scenario.connections) == table
    # the SSP: SSP 1.0 has no arrays, so the FMI 3.0 pair's connections from array elements are not in it
    connections = _ssp_connections(fmus if fmi == 2 else fmus3, fmi, tmp_path)
    assert sorted(connections) == [c for c in table if "[" not in c[1]]


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_ssp_has_the_number_of_connections_the_pages_state(fmus, fmus3, fmi, tmp_path):
    """other-tools.md: 'the 14 connections' (FMI 2.0); 'the SSP of the FMI 3.0 pair has 10' and
    fmi3.md's 'that SSP has 10 connections'."""
    other_tools, fmi3 = (" ".join((DOCS / page).read_text().split()) for page in ("other-tools.md", "fmi3.md"))
    stated = (
        re.findall(r"the (\d+) connections", other_tools)
        if fmi == 2
        else [
            *re.findall(r"the SSP of the FMI 3\.0 pair has (\d+)", other_tools),
            *re.findall(r"that SSP has (\d+) connections", fmi3),
        ]
    )
    connections = _ssp_connections(fmus if fmi == 2 else fmus3, fmi, tmp_path)
    assert len(stated) >= (1 if fmi == 2 else 2) and len(connections) >= 10
    assert {int(n) for n in stated} == {len(connections)}


# -- an FMU's files, the loader's sources, the modules -------------------------------------------
def _pattern(token: str) -> str:
    """A path of fmus.md as a regular expression: MODEL, DIGEST, PLATFORM and 3.X / 3X filled in."""
    out = re.escape(token)
    for placeholder, regex in (
        ("MODEL", "(BallPlatePlant|TimeStateController)"),
        ("DIGEST", "[0-9a-f]{16}"),
        ("PLATFORM", "(linux64|x86_64-linux)"),
        (r"3\.X", r"3\.\d+"),
        ("3X", r"3\d+"),
    ):
        out = out.replace(placeholder, regex)
    return out


def _layout() -> dict[str, list[str]]:
    """fmus.md's list of what an FMU carries: {top-level path: the paths its item names inside it}."""
    text = (DOCS / "fmus.md").read_text().split("What an FMU carries")[1].split("\n\n")[1]
    items = {}
    for item in re.split(r"^- ", text, flags=re.M)[1:]:
        tokens = re.findall(r"`([^`\s]+)`", item)
        top = [t for t in tokens if t.startswith(("binaries/", "resources/", "documentation/", "modelDescription"))]
        inside = [
            t
            for t in tokens
            if top[0].endswith("/") and t not in top and not t.startswith("src/") and not t.endswith((".c", ".h"))
        ]
        for t in top:
            items[t] = inside if t == top[0] else []
    return items


def test_the_files_fmus_md_says_an_fmu_carries_are_those_of_built_fmus(fmus, fmus3):
    layout = _layout()
    assert len(layout) >= 7 and any(layout.values())
    names = {
        fmi: {m: zipfile.ZipFile(p).namelist() for m, p in built.items()} for fmi, built in ((2, fmus), (3, fmus3))
    }
    everything = [n for by_model in names.values() for files in by_model.values() for n in files]
    for top, inside in layout.items():
        regex = _pattern(top) + ("" if top.endswith("/") else "$")
        under = [n for n in everything if re.match(regex, n)]
        assert under, f"fmus.md names {top}, which no built FMU has"
        for token in inside:
            assert any(re.match(regex + _pattern(token), n) for n in under), f"no {top}{token} in a built FMU"
        if inside:  # and the item names everything in it
            rest = [n for n in under if not any(re.match(regex + _pattern(t), n) for t in inside)]
            assert not rest, f"fmus.md's {top} does not name {rest[:5]}"
    for fmi, by_model in names.items():
        for model, files in by_model.items():
            unnamed = [
                n for n in files if not any(re.match(_pattern(t) + ("" if t.endswith("/") else "$"), n) for t in layout)
            ]
            assert not unnamed, f"FMI {fmi} {model}.fmu has files fmus.md does not name: {unnamed[:5]}"


def test_fmus_md_names_every_source_of_the_loader():
    from ballplate.fmu import native

    text = (DOCS / "fmus.md").read_text()
    sources = sorted(p.name for p in native.HERE.iterdir() if p.suffix in (".c", ".h"))
    assert len(sources) >= 5
    assert [s for s in sources if f"`{s}`" not in text] == []


def test_the_model_pages_name_every_module_of_the_model():
    modules = sorted(p.stem for p in (ROOT / "src" / "ballplate" / "model").glob("*.py") if p.stem != "__init__")
    assert "attitude" in modules and len(modules) >= 11
    listed = re.findall(r"^- `ballplate\.model\.(\w+)`", (DOCS / "model.md").read_text(), flags=re.M)
    assert sorted(listed) == modules
    api = re.findall(r"^::: ballplate\.model\.(\w+)$", (DOCS / "reference" / "model.md").read_text(), flags=re.M)
    assert sorted(api) == modules


def test_every_api_directive_has_a_link_to_its_modules_source_above_it():
    found = 0
    for page in sorted((DOCS / "reference").glob("*.md")):
        text = page.read_text()
        for path, module in re.findall(
            r"^Source: \[`([\w/.]+)`\]\(https://github\.com/ballplate/ballplate/blob/main/"
            r"\1\)\.\n\n::: ([\w.]+)$",
            text,
            flags=re.M,
        ):
            found += 1
            assert path == "src/" + module.replace(".", "/") + ".py" and (ROOT / path).is_file(), (page.name, path)
        assert text.count("\n::: ") == len(re.findall(r"\]\(https://github\.com/[^)]+\)\.\n\n::: ", text)), page.name
    assert found >= 15


# -- scenario and sweep files --------------------------------------------------------------------
def test_formats_md_lists_exactly_the_keys_scenario_and_sweep_files_accept():
    from ballplate.analysis.sweep import spec
    from ballplate.cosim import scenario

    text = (DOCS / "formats.md").read_text()
    scenario_part, sweep_part = text.split("## Sweep files")
    documented = set(re.findall(r"^\| `\[(experiment|output)\] (\w+)`", scenario_part, flags=re.M))
    assert documented == {(t, k) for t in ("experiment", "output") for k in scenario._KEYS[t]}
    assert {"`[components.NAME] fmu`", "`[components.NAME.start] VARIABLE`", "`[connections] links`"} <= set(
        re.findall(r"^\| (`[^`]+`)", scenario_part, flags=re.M)
    )
    assert scenario._KEYS["component"] == {"fmu", "start"} and scenario._KEYS["connections"] == {"links"}
    keys = set(re.findall(r"^\| `(\w+)` \|", sweep_part, flags=re.M))
    assert keys == spec._SWEEP_KEYS and len(keys) >= 7
