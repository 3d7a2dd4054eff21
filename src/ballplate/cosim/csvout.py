"""CSV output of a run (FMI cross-check rules: quoted names, `time` first, comma separator).

Values are written in Python's shortest round-trip form (repr, an integral value without ".0"),
which gives every double back and is shorter than %.17g (0.03 stays 0.03). Formatting is a sizeable part of a
step's cost per row (docs/performance.md has the figures), so `CsvWriter` formats in a child process
(`python -m ballplate.cosim.csvout PATH NCOLS`) fed with raw rows through a pipe, off the
simulation's critical path on a machine with two or more cores. The file is the same byte for
byte as one written in-process (`format_rows` is used by both).
"""

from __future__ import annotations

import struct
import subprocess
import sys
from array import array
from pathlib import Path

_HEADER = struct.Struct("<q")  # number of doubles that follow


def header_line(columns: list[str]) -> str:
    return ",".join(f'"{c}"' for c in columns) + "\n"


def format_rows(values, n_cols: int) -> str:
    """Rows of n_cols doubles (a flat sequence of floats) as CSV lines, each value in Python's shortest
    round-trip form (repr: 0.03, not %.17g's 0.029999999999999999), an integral one without repr's
    ".0" (3, -0, 1e+16)."""
    flat = list(values)
    if not flat:
        return ""
    # a list's str is the repr of each float, joined by ", " in C: as fast as %-formatting. repr
    # writes ".0" only as the whole fraction of an integral value, so ".0," and ".0\n" end one.
    rows = "\n".join([str(flat[i : i + n_cols])[1:-1] for i in range(0, len(flat), n_cols)]) + "\n"
    return rows.replace(", ", ",").replace(".0,", ",").replace(".0\n", "\n")


class CsvWriter:
    """Writes a header and then blocks of rows (numpy float arrays) to `path` in a child process."""

    def __init__(self, path: Path | str, columns: list[str]):
        self.path, self.n_cols = Path(path), len(columns)
        with open(self.path, "w", newline="") as f:
            f.write(header_line(columns))
        self.file = None
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "ballplate.cosim.csvout", str(self.path), str(self.n_cols)],
                stdin=subprocess.PIPE,
                stderr=subprocess.PIPE,
                env=_child_env(),
            )
        except OSError:  # no interpreter to start (an embedded host): format in this process
            self.proc = None
            self.file = open(self.path, "a", newline="")

    def write(self, rows) -> None:
        if len(rows) == 0:
            return
        if self.proc is None:
            self.file.write(format_rows(rows.astype(float, copy=False).ravel().tolist(), self.n_cols))
            self.file.flush()
            return
        data = rows.astype("<f8", copy=False).tobytes()
        try:
            self.proc.stdin.write(_HEADER.pack(len(data) // 8) + data)
        except (BrokenPipeError, OSError):
            self._raise()

    def close(self) -> None:
        """Wait until every row is on disk; raise OSError if the writer failed."""
        if self.proc is None:
            if not self.file.closed:
                self.file.close()
            return
        if self.proc.stdin and not self.proc.stdin.closed:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
        if self.proc.wait() != 0:
            self._raise()

    def _raise(self) -> None:
        self.proc.wait()
        err = self.proc.stderr.read().decode("utf-8", "replace").strip() if self.proc.stderr else ""
        raise OSError(f"writing {self.path} failed: {err.splitlines()[-1] if err else f'exit {self.proc.returncode}'}")


def _child_env():
    import os

    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[2])  # so that the child finds this package as the parent does
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _child(path: str, n_cols: int) -> None:
    stdin = sys.stdin.buffer
    with open(path, "a", newline="") as f:
        while True:
            head = stdin.read(_HEADER.size)
            if len(head) < _HEADER.size:
                return
            (n,) = _HEADER.unpack(head)
            values = array("d")
            values.frombytes(stdin.read(8 * n))
            f.write(format_rows(values, n_cols))
            f.flush()


if __name__ == "__main__":
    _child(sys.argv[1], int(sys.argv[2]))
