"""cmodel/attitude.c against model/attitude.py: the ctypes binding of attitude.c through
tests/cmodel/attitude_harness.c (flat arrays of doubles; a Loop as 14 doubles, its fields in order
and then its times; candidates' storage, an AttitudeWork, in memory this side owns) and the Python
outcomes to compare with."""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from pathlib import Path

from ballplate.model import attitude
from helpers import schedule_cases
from helpers.cmodel import STRIDE, Results, doubles, flat

HARNESS = Path(__file__).resolve().parents[1] / "cmodel" / "attitude_harness.c"
SOURCES = ("compat.c", "errors.c", "linalg.c", "lq.c", "pantograph.c", "orientation.c", "schedule.c")
LOOP_DOUBLES = 14
# the harness's bulk operations, in its order
OPS = ("leg_rotation", "circle_rotation", "loop_rotation", "duration", "profile", "position", "timed", "rho", "check")


def compile_library(out: Path, toolchain) -> Path:
    return schedule_cases.compile_library(out, toolchain, harness=HARNESS, sources=SOURCES)


def loop_row(loop: attitude.Loop) -> list[float]:
    """A Loop as the harness reads it: its 9 fields, then its 5 times."""
    return [float(x) for x in (*loop[:9], *loop.times)]


def loop_of(row: Sequence[float]) -> attitude.Loop:
    return attitude.Loop(*row[:9], times=tuple(row[9:14]))


def geometry_row(g) -> list[float]:
    return [g.l, g.d]


def choice_row(c: attitude.Choice) -> list[float]:
    return [*loop_row(c.loop), c.min_margin, float(c.safe)]


def _message(buf) -> str:
    return buf.value.decode()


class Lib:
    def __init__(self, path: str | Path):
        self.lib = lib = ctypes.CDLL(str(path))
        d, i, n, s, p = (
            ctypes.POINTER(ctypes.c_double),
            ctypes.POINTER(ctypes.c_int),
            ctypes.c_size_t,
            ctypes.c_char_p,
            ctypes.c_void_p,
        )
        lib.h_work_size.restype = n
        lib.h_constants.argtypes = [d]
        lib.h_bulk.argtypes = [ctypes.c_int, n, d, n, d, n, i, s, n]
        lib.h_sampled.argtypes = [d, n, d, i, s, n]
        lib.h_sampled.restype = n
        lib.h_candidates.argtypes = [p, d, n, d, i, s, n]
        lib.h_candidates.restype = n
        lib.h_plan.argtypes = [p, d, d, i, s, n]
        self.work = ctypes.create_string_buffer(lib.h_work_size())

    def constants(self) -> list[float]:
        out = (ctypes.c_double * 51)()
        self.lib.h_constants(out)
        return list(out)

    def bulk(self, op: str, rows, width_out: int) -> Results:
        """rows (equal lengths) through operation op, width_out doubles out per case."""
        count = len(rows)
        width_in = len(rows[0]) if rows else 0
        out = (ctypes.c_double * max(1, count * width_out))(*([math.nan] * (count * width_out)))
        kinds, msg = (ctypes.c_int * max(1, count))(), ctypes.create_string_buffer(max(1, count) * STRIDE)
        self.lib.h_bulk(
            OPS.index(op), count, doubles(flat(rows) or [0.0]), width_in, out, width_out, kinds, msg, STRIDE
        )
        raw = msg.raw
        messages = [raw[k * STRIDE : (k + 1) * STRIDE].split(b"\0", 1)[0].decode() for k in range(count)]
        return Results(list(out), width_out, list(kinds)[:count], messages)

    def sampled(self, loop: attitude.Loop, h: float, capacity: int = 200_000):
        """(points or None, kind, message); the points made before an error are not returned."""
        out = (ctypes.c_double * (2 * capacity))()
        kind, msg = ctypes.c_int(), ctypes.create_string_buffer(STRIDE)
        rows = self.lib.h_sampled(doubles([*loop_row(loop), h]), capacity, out, ctypes.byref(kind), msg, STRIDE)
        if kind.value:
            return None, kind.value, _message(msg)
        assert rows <= capacity
        values = out[: 2 * rows]
        return [(values[2 * k], values[2 * k + 1]) for k in range(rows)], 0, ""

    def candidates(self, rotation, r: float, speed: float, h: float, capacity: int = 6144):
        """(list of Loops or None, kind, message)."""
        out = (ctypes.c_double * (LOOP_DOUBLES * capacity))()
        kind, msg = ctypes.c_int(), ctypes.create_string_buffer(STRIDE)
        count = self.lib.h_candidates(
            self.work, doubles([*rotation, r, speed, h]), capacity, out, ctypes.byref(kind), msg, STRIDE
        )
        if kind.value:
            return None, kind.value, _message(msg)
        values = list(out)
        return [loop_of(values[LOOP_DOUBLES * k : LOOP_DOUBLES * (k + 1)]) for k in range(count)], 0, ""

    def plan(self, rotation, r, geometry, limits, e0, z0, theta_e, speed, h):
        """(Choice or None, kind, message)."""
        row = [*rotation, r, *geometry_row(geometry), *schedule_cases.limits_row(limits), *e0, *z0, theta_e, speed, h]
        out = (ctypes.c_double * 16)()
        kind, msg = ctypes.c_int(), ctypes.create_string_buffer(STRIDE)
        found = self.lib.h_plan(self.work, doubles(row), out, ctypes.byref(kind), msg, STRIDE)
        if kind.value or not found:
            return None, kind.value, _message(msg)
        v = list(out)
        return attitude.Choice(loop_of(v[:14]), v[14], bool(v[15])), 0, ""
