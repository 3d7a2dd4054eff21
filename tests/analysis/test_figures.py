"""The documentation's figures are made from runs by one command."""

import re
from pathlib import Path

import pytest
from PIL import Image

from ballplate import cli
from ballplate.analysis import figures


def test_docs_figures_draws_the_paper_case_from_a_run_through_the_fmus(fmus, tmp_path):
    build_dir = Path(fmus["BallPlatePlant"]).parent
    assert cli.main(["docs-figures", "paper", "--out", str(tmp_path / "figs"), "--build-dir", str(build_dir)]) == 0
    png = tmp_path / "figs" / "paper.png"
    with Image.open(png) as im:
        assert im.size[0] > 1000 and len(im.convert("L").getcolors(maxcolors=65536)) > 20  # a drawn figure, not a blank
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["paper.png"]  # the run's CSV is not kept


def test_every_figure_the_documentation_and_the_readme_show_is_one_docs_figures_makes():
    root = Path(__file__).resolve().parents[2]
    pages = [root / "README.md", *(root / "docs").rglob("*.md")]
    shown = {m.split("/")[-1] for p in pages for m in re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", p.read_text())}
    made = {f.png for f in figures.FIGURES.values()}
    assert shown and shown <= made
    assert {p.name for p in (root / "docs" / "figures").iterdir()} == made  # and no figure made by hand


def test_an_unknown_figure_is_refused_naming_the_known_ones(tmp_path):
    with pytest.raises(ValueError, match="unknown figure.*nope.*known: paper, imperfections, lag-mismatch"):
        figures.make_figures(["nope"], tmp_path, tmp_path)
