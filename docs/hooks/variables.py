"""MkDocs hook: the FMUs' variable tables, generated from the model descriptions of freshly built
FMUs (never typed by hand). A page asks for one with a line `<!-- variables: MODEL -->` (FMI 2.0)
or `<!-- variables: MODEL fmi3 -->`. The FMUs are built into $BALLPLATE_DOCS_BUILD_DIR if set (the
tests pass theirs), else into a temporary folder, once per site build; the folder is put in
$BALLPLATE_DOCS_BUILD_DIR for the notebook hook to use too."""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

MARKER = re.compile(r"^<!-- variables: (\w+)( fmi3)? -->$", re.MULTILINE)
ORDER = ("parameter", "calculatedParameter", "input", "output", "independent", "local")
_built: dict[int, dict[str, Path]] = {}


def _fmus(fmi: int) -> dict[str, Path]:
    if fmi not in _built:
        from ballplate.analysis.builtin import fmu_folder
        from ballplate.fmu.build import build_fmus

        base = os.environ.get("BALLPLATE_DOCS_BUILD_DIR") or os.environ.setdefault(
            "BALLPLATE_DOCS_BUILD_DIR", tempfile.mkdtemp(prefix="ballplate_docs_")
        )
        _built[fmi] = build_fmus(fmu_folder(Path(base), fmi), fmi=fmi)
    return _built[fmi]


def _start(v) -> str:
    if v.start is None:
        return ""
    if v.type in ("Real", "Float64"):
        return repr(float(v.start))
    return str(v.start)


def _cell(text) -> str:
    return str(text or "").replace("|", "\\|").replace("\n", " ")


def table(model: str, fmi: int = 2) -> str:
    """Markdown tables of the model's variables by causality: name, type, start, unit, description."""
    from fmpy import read_model_description

    md = read_model_description(str(_fmus(fmi)[model]))
    out = []
    for causality in ORDER:
        rows = [v for v in md.modelVariables if v.causality == causality]
        if not rows:
            continue
        out += [
            f"**{causality}s** ({len(rows)})",
            "",
            "| name | type | variability | start | unit | description |",
            "|---|---|---|---|---|---|",
        ]
        for v in rows:
            unit = v.unit or (v.declaredType.unit if getattr(v, "declaredType", None) is not None else "")
            shape = f" [{', '.join(str(d.start) for d in v.dimensions)}]" if getattr(v, "dimensions", None) else ""
            out.append(
                f"| `{v.name}` | {v.type}{shape} | {v.variability} | {_cell(_start(v))} | {_cell(unit)} | "
                f"{_cell(v.description)} |"
            )
        out.append("")
    return "\n".join(out)


def on_page_markdown(markdown: str, **kwargs) -> str:
    return MARKER.sub(lambda m: table(m.group(1), 3 if m.group(2) else 2), markdown)
