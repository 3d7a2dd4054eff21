"""A sweep's results on disk: the CSV its rows are appended to as they finish (read back to resume a
sweep), and the Parquet file of all of them, written at the end."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def _read_done(csv_path: Path, repair: bool = False) -> list[dict]:
    """The rows in a sweep's CSV. A client killed while writing can leave a last line cut short:
    with repair, the file is cut back to its last whole line first (that run is then run again)."""
    if not csv_path.exists():
        return []
    text = csv_path.read_text()
    if repair and text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        csv_path.write_text(text)
    rows = list(csv.DictReader(text.splitlines()))
    return [_typed(r) for r in rows if None not in r and None not in r.values()]  # whole rows only


def read_rows(csv_path: Path | str) -> list[dict]:
    """The rows of a sweep's CSV, typed as run_one gives them (whole rows only)."""
    return _read_done(Path(csv_path))


def _typed(r: dict) -> dict:
    """A CSV row's cells as run_one gives them: flags as bool, counts as int (-1 for none), the rest float
    where they read as one."""
    out = {}
    for k, v in r.items():
        if k == "error":
            out[k] = v
        elif k in ("converged", "left_board", "holding"):
            out[k] = v == "True"
        elif k in ("run", "switches", "restarts", "orientation_mode"):
            out[k] = int(float(v)) if v not in ("", "nan") else -1
        else:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out


def write_parquet(rows: list[dict], columns: list[str], path: Path) -> None:
    """Write the rows' columns to the Parquet file at path, whole or not at all (through a temporary file)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({c: [r.get(c) for r in rows] for c in columns})
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)


def read_results(path: Path | str) -> dict[str, np.ndarray]:
    """Columns of a sweep's results (Parquet or CSV) as arrays. Raises ValueError naming the file when
    it is not the results of a sweep (not readable, no rows, or without the metrics columns)."""
    path = Path(path)
    try:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(path)
            columns = {c: np.asarray(table.column(c).to_pylist()) for c in table.column_names}
        else:
            rows = _read_done(path)
            columns = {c: np.asarray([r[c] for r in rows]) for c in rows[0]} if rows else {}
    except (OSError, ValueError, KeyError, TypeError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise ValueError(f"{path}: not the results of a sweep ({type(exc).__name__}: {exc})") from None
    if not columns:
        raise ValueError(f"{path}: not the results of a sweep (no rows)")
    missing = [m for m in ("converged", "final_chi", "left_board", "error") if m not in columns]
    if missing:
        raise ValueError(f"{path}: not the results of a sweep (no column {', '.join(missing)})")
    return columns
