"""Logged rows: raw bytes per step, converted per chunk to float rows for the CSV, a callback and memory."""

from __future__ import annotations

import time

import numpy as np

CHUNK_ROWS = 2000  # rows kept as bytes before they are converted, written and passed on


class RowLog:
    """Rows of the row buffer, appended as bytes (`history.extend(row)`), flushed per chunk."""

    def __init__(self, keep: bool, on_rows, timings: dict):
        self.keep, self.on_rows, self.timings = keep, on_rows, timings
        self.history = bytearray()
        self.kept: list[np.ndarray] = []
        self.rows = 0  # rows flushed so far (the time of the next one follows from it)
        self.writer = None
        self.columns: list[str] = []

    def setup(self, columns: list[str], dtype: np.dtype, t0: float, dt: float) -> None:
        """Column names (time first), the row buffer's layout, the time of row 0 and between rows (s)."""
        self.columns, self.dtype, self.t0, self.dt = columns, dtype, t0, dt
        self.chunk_bytes = CHUNK_ROWS * dtype.itemsize

    def flush(self) -> None:
        if not self.history:
            return
        raw = np.frombuffer(self.history, dtype=self.dtype)
        rows = np.empty((len(raw), len(self.columns)))
        rows[:, 0] = self.t0 + np.arange(self.rows, self.rows + len(raw)) * self.dt
        col = 1
        for name in self.dtype.names:
            n = self.dtype[name].shape[0]
            rows[:, col : col + n] = raw[name]
            col += n
        del raw
        self.history.clear()
        self.rows += len(rows)
        if self.writer is not None:
            t = time.perf_counter()
            self.writer.write(rows)
            self.timings["csv"] += time.perf_counter() - t
        if self.on_rows is not None:
            self.on_rows(self.columns, rows)
        if self.keep:
            self.kept.append(rows)

    def data(self) -> np.ndarray:
        """Every kept row (empty unless keep)."""
        if not self.kept:
            return np.empty((0, len(self.columns)))
        return np.concatenate(self.kept) if len(self.kept) > 1 else self.kept[0]
