"""MkDocs hook: a page that is a jupytext Markdown notebook (front matter `jupyter:`) is executed
when the site is built, cell by cell in a fresh kernel, and shown with its outputs under each code
cell (text as a text block, images inline). A cell that raises fails the site build. The kernel
runs in a temporary folder holding the site's FMUs in `build/` (built into
$BALLPLATE_DOCS_BUILD_DIR, which the variables hook shares), so the notebook's own build is a check
only. BALLPLATE_DOCS_RUN_NOTEBOOKS=0 shows the notebook without running it (a quicker build)."""

from __future__ import annotations

import base64
import os
import shutil
import tempfile
from pathlib import Path

TIMEOUT = 600  # s per cell


def _build_root() -> Path:
    """Where the site's FMUs are built: $BALLPLATE_DOCS_BUILD_DIR, else one temporary folder per process."""
    return Path(
        os.environ.get("BALLPLATE_DOCS_BUILD_DIR")
        or os.environ.setdefault("BALLPLATE_DOCS_BUILD_DIR", tempfile.mkdtemp(prefix="ballplate_docs_"))
    )


def _fence(text: str, info: str) -> str:
    ticks = "````" if "```" in text else "```"
    return f"{ticks}{info}\n{text.rstrip()}\n{ticks}"


def _outputs(cell) -> list[str]:
    """The Markdown of a code cell's outputs, in order."""
    out = []
    for o in cell.get("outputs", []):
        if o["output_type"] == "stream":
            out.append(_fence(o["text"], "text"))
        elif o["output_type"] in ("display_data", "execute_result"):
            data = o.get("data", {})
            if "image/png" in data:
                png = data["image/png"]
                png = png if isinstance(png, str) else base64.b64encode(png).decode()
                out.append(f"![output of the cell above](data:image/png;base64,{png.strip()})")
            elif "text/plain" in data:
                out.append(_fence(data["text/plain"], "text"))
    return out


def executed(path: Path) -> str:
    """The Markdown of the notebook at `path` after running it: its cells, each code cell followed
    by its outputs. PluginError naming the cell if one fails."""
    import jupytext
    from mkdocs.exceptions import PluginError
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    from ballplate.analysis.builtin import fmu_folder
    from ballplate.fmu.build import build_fmus

    nb = jupytext.read(path)
    fmus = build_fmus(fmu_folder(_build_root(), 2))
    with tempfile.TemporaryDirectory(prefix="ballplate_notebook_") as tmp:
        (Path(tmp) / "build").mkdir()
        for fmu in fmus.values():
            shutil.copy(fmu, Path(tmp) / "build")
        log = Path(tmp) / "kernel.log"  # the kernel's own stderr: shown only if the notebook fails
        try:
            with log.open("w") as stderr:
                client = NotebookClient(
                    nb, timeout=TIMEOUT, kernel_name="python3", resources={"metadata": {"path": tmp}}
                )
                client.execute(stderr=stderr)
        except CellExecutionError as exc:
            raise PluginError(f"{path.name}: a cell failed when the site ran it:\n{exc}") from None
        except Exception as exc:  # the kernel did not start or died
            raise PluginError(
                f"{path.name}: the notebook did not run ({type(exc).__name__}: {exc}); "
                f"the kernel said:\n{log.read_text()}"
            ) from None
    parts = []
    for cell in nb.cells:
        if cell.cell_type == "code":
            parts += [_fence(cell.source, "python"), *_outputs(cell)]
        else:
            parts.append(cell.source)
    return "\n\n".join(parts) + "\n"


def on_page_markdown(markdown: str, page, **kwargs) -> str:
    if "jupyter" not in page.meta or os.environ.get("BALLPLATE_DOCS_RUN_NOTEBOOKS") == "0":
        return markdown
    return executed(Path(page.file.abs_src_path))
