"""The documentation site: it builds with warnings as errors, its variable tables come from the
model descriptions, and its getting-started notebook runs."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import read_model_description

ROOT = Path(__file__).resolve().parents[1]


def build_site(config: Path, site: Path, build_dir: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, BALLPLATE_DOCS_BUILD_DIR=build_dir, NO_MKDOCS_2_WARNING="1")
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config), "-d", str(site)],
                          capture_output=True, text=True, env=env, timeout=600)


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
    proc = build_site(tmp_path / "mkdocs.yml", tmp_path / "site", str(Path(fmus["BallPlatePlant"]).parent))
    assert proc.returncode != 0
    said = proc.stdout + proc.stderr
    assert "WARNING" in said and "no-such-page.md" in said and "strict mode" in said


@pytest.mark.parametrize("model", ["BallPlatePlant", "TimeStateController"])
def test_the_variables_page_lists_every_variable_of_the_model_description_with_its_start_and_unit(site, fmus, model):
    out, _ = site
    html = (out / "variables" / "index.html").read_text()
    section = html.split(f'id="{model.lower()}"')[1].split('<h2 id=')[0]
    rows = re.findall(r"<tr>\s*<td><code>([^<]+)</code></td>\s*<td>([^<]*)</td>\s*<td>([^<]*)</td>\s*<td>([^<]*)</td>"
                      r"\s*<td>([^<]*)</td>", section)
    md = read_model_description(fmus[model])
    assert [r[0] for r in rows] == sorted((v.name for v in md.modelVariables),
                                          key=[v.name for v in md.modelVariables].index)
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


def test_the_getting_started_notebook_runs_cell_by_cell_in_a_fresh_kernel(fmus, tmp_path):
    import jupytext
    from nbclient import NotebookClient

    build = tmp_path / "build"  # the session's FMUs: up to date, so the notebook's build is a check only
    build.mkdir()
    for path in fmus.values():
        shutil.copy(path, build)
    nb = jupytext.read(ROOT / "docs" / "getting-started.md")
    assert sum(c.cell_type == "code" for c in nb.cells) >= 4
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "9.524" in outputs and "phase switch" in outputs
    assert (tmp_path / "paper.png").stat().st_size > 10_000
