"""The built-in sweep files, without numpy: the folder and the names (for the command line's --help)."""

from __future__ import annotations

from pathlib import Path

BUILTIN = Path(__file__).resolve().parent / "sweeps"  # built-in sweep files, by name


def builtin_names() -> list[str]:
    """The names of the built-in sweeps (their files' names without .toml), sorted."""
    return sorted(p.stem for p in BUILTIN.glob("*.toml"))
