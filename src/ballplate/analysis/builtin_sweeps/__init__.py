"""The built-in sweep files: NAME.toml beside this module, each run by `ballplate sweep NAME`.

Without numpy: the command line's --help lists their names.
"""

from __future__ import annotations

from pathlib import Path

FOLDER = Path(__file__).resolve().parent  # the built-in sweep files, NAME.toml


def names() -> list[str]:
    """The names of the built-in sweeps (their files' names without .toml), sorted."""
    return sorted(p.stem for p in FOLDER.glob("*.toml"))
