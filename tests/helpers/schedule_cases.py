"""cmodel/schedule.c against model/schedule.py: the ctypes binding of schedule.c through
tests/cmodel/schedule_harness.c (flat arrays of doubles; a Design or Modes kept in memory this side
owns, its layout not restated: the harness flattens it) and the Python outcomes to compare with."""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from pathlib import Path

from ballplate.model import schedule
from helpers import lq_cases
from helpers.cmodel import STRIDE, Results, doubles, flat, outcome

HARNESS = Path(__file__).resolve().parents[1] / "cmodel" / "schedule_harness.c"
SOURCES = ("compat.c", "errors.c", "linalg.c", "lq.c", "pantograph.c")  # schedule.c through the harness
MODES_OUT = 75


def compile_library(out: Path, toolchain, harness: Path = HARNESS, sources: Sequence[str] = SOURCES) -> Path:
    """The library, warnings as errors, default visibility; math.hypot is this Python's algorithm."""
    return toolchain.compile_c(
        [*(toolchain.CMODEL / name for name in sources), harness],
        out,
        include_dirs=[toolchain.CMODEL],
        defines=lq_cases.hypot_defines(),
        visibility_hidden=False,
        warnings_as_errors=True,
    )


def modes_row(m: schedule.Modes) -> list[float]:
    """What the harness writes of a Modes: lam, V, V^-1 (re, im each), v_norm, vinv_norm, gain."""
    out = []
    for z in [*m.lam, *(x for row in m.v for x in row), *(x for row in m.vinv for x in row)]:
        z = complex(z)
        out += [z.real, z.imag]
    return out + [m.v_norm, m.vinv_norm, m.gain]


def design_row(d: schedule.Design) -> list[float]:
    return [*flat(d.k_plus), *flat(d.k_minus), *modes_row(d.up), *modes_row(d.down)]


def limits_row(limits: schedule.Limits) -> list[float]:
    return [
        limits.safe_margin,
        limits.board_half_width,
        limits.ball_edge,
        limits.max_joint_speed,
        limits.max_board_speed,
        limits.grid,
    ]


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
        lib.h_sizes.restype = n
        lib.h_modes_init.argtypes = [n, d, d, i, s, n]
        lib.h_design_init.argtypes = [p, d, d, s, n]
        lib.h_modes_op.argtypes = [p, ctypes.c_int, n, d, d, i, s, n]
        lib.h_modes_path.argtypes = [p, ctypes.c_int, d, n, d, d, s, n]
        lib.h_reach.argtypes = [p, p, n, d, d, i, s, n]
        lib.h_point.argtypes = [n, d, d]
        lib.h_margins.argtypes = [d, n, d, d, d]
        lib.h_keeps_limits.argtypes = [d, d, n, d, d, d, d, d]
        lib.h_check.argtypes = [d, d, d, n, d, d, d, ctypes.c_double, d, s, n]
        lib.h_predict.argtypes = [p, d, d, n, ctypes.POINTER(ctypes.c_long), i, s, n]
        lib.h_predict.restype = ctypes.c_long
        lib.h_plan.argtypes = [p, ctypes.c_int, d, d, d, i, ctypes.c_int, d, i, s, n]
        lib.h_ball_edge_within_board.argtypes = [n, d, d, i, s, n]
        lib.h_design_modes.argtypes = [p, ctypes.c_int]
        lib.h_design_modes.restype = p
        self.modes_size, self.design_size = lib.h_sizes(0), lib.h_sizes(1)

    @staticmethod
    def _bulk(fn, count: int, width: int, *inputs, lead: tuple = ()) -> Results:
        out = (ctypes.c_double * max(1, count * width))(*([math.nan] * (count * width)))
        kinds, msg = (ctypes.c_int * max(1, count))(), ctypes.create_string_buffer(max(1, count) * STRIDE)
        fn(*lead, count, *inputs, out, kinds, msg, STRIDE)
        raw = msg.raw
        messages = [raw[k * STRIDE : (k + 1) * STRIDE].split(b"\0", 1)[0].decode() for k in range(count)]
        return Results(list(out), width, list(kinds)[:count], messages)

    def modes_init(self, matrices) -> Results:
        return self._bulk(
            self.lib.h_modes_init, len(matrices), MODES_OUT, doubles([x for m in matrices for x in flat(m)])
        )

    def designs(self, weights) -> tuple[ctypes.Array, list[tuple[list[float], int, str]]]:
        """Designs of the weights in one array of C Designs, and each one's (values, kind, message)."""
        memory = ctypes.create_string_buffer(self.design_size * max(1, len(weights)))
        base = ctypes.addressof(memory)
        got = []
        for k, w in enumerate(weights):
            out = (ctypes.c_double * (16 + 2 * MODES_OUT))()
            msg = ctypes.create_string_buffer(STRIDE)
            kind = self.lib.h_design_init(
                base + k * self.design_size, doubles([w.q_ball, w.q_board, w.q_psi, w.r_mu]), out, msg, STRIDE
            )
            got.append((list(out), kind, _message(msg)))
        return memory, got

    def design_at(self, memory, k: int) -> int:
        return ctypes.addressof(memory) + k * self.design_size

    def modes_at(self, memory, k: int, which: str) -> int:
        """The address of design k's up or down Modes."""
        return self.lib.h_design_modes(self.design_at(memory, k), 0 if which == "up" else 1)

    def modes_op(self, modes: int, op: int, rows) -> Results:
        return self._bulk(self.lib.h_modes_op, len(rows), 8, doubles(flat(rows)), lead=(modes, op))

    def modes_path(self, modes: int, apply: bool, x, s) -> tuple[list[list[float]], int, str]:
        out = (ctypes.c_double * max(1, 4 * len(s)))()
        msg = ctypes.create_string_buffer(STRIDE)
        kind = self.lib.h_modes_path(
            modes, int(apply), doubles(flat(x) if apply else list(x)), len(s), doubles(s), out, msg, STRIDE
        )
        values = list(out)
        return [values[4 * k : 4 * k + 4] for k in range(len(s))], kind, _message(msg)

    def reach(self, out_modes: int, back_modes: int, rows) -> Results:
        return self._bulk(self.lib.h_reach, len(rows), 1, doubles(flat(rows)), lead=(out_modes, back_modes))

    def point(self, rows) -> list[float]:
        out = (ctypes.c_double * (2 * len(rows)))()
        self.lib.h_point(len(rows), doubles(flat(rows)), out)
        return list(out)

    def margins(self, geometry, xe, ye) -> list[float]:
        out = (ctypes.c_double * max(1, len(xe)))()
        self.lib.h_margins(doubles([geometry.l, geometry.d]), len(xe), doubles(xe), doubles(ye), out)
        return list(out)[: len(xe)]

    def keeps_limits(self, geometry, limits, e, v, bx, by) -> tuple[float, bool]:
        out = (ctypes.c_double * 2)()
        g = doubles([geometry.l, geometry.d])
        self.lib.h_keeps_limits(
            g, doubles(limits_row(limits)), len(bx), doubles(flat(e)), doubles(flat(v)), doubles(bx), doubles(by), out
        )
        return out[0], bool(out[1])

    def check(self, geometry, goal, limits, xi, tau, gain, mu3) -> tuple[object, int, str]:
        out = (ctypes.c_double * 2)()
        msg = ctypes.create_string_buffer(STRIDE)
        g = doubles([geometry.l, geometry.d])
        kind = self.lib.h_check(
            g,
            doubles(goal),
            doubles(limits_row(limits)),
            len(tau),
            doubles(flat(xi)),
            doubles(tau),
            doubles(flat(gain)),
            mu3,
            out,
            msg,
            STRIDE,
        )
        return ((out[0], bool(out[1])) if kind == 0 else None), kind, _message(msg)

    def predict(self, design: int, direction, xi0, tau0, threshold, tau_max, grid, capacity: int = 200_000):
        """(Path or None, kind, message)."""
        out = (ctypes.c_double * (5 * capacity))()
        turn, kind = ctypes.c_long(), ctypes.c_int()
        msg = ctypes.create_string_buffer(STRIDE)
        rows = self.lib.h_predict(
            design,
            doubles([direction, *xi0, tau0, threshold, tau_max, grid]),
            out,
            capacity,
            ctypes.byref(turn),
            ctypes.byref(kind),
            msg,
            STRIDE,
        )
        if kind.value or rows < 0:
            return None, kind.value, _message(msg)
        values = out[: 5 * rows]
        xi = [tuple(values[5 * k : 5 * k + 4]) for k in range(rows)]
        tau = [values[5 * k + 4] for k in range(rows)]
        return schedule.Path(xi, tau, turn.value), 0, ""

    def plan(self, memory, n_designs, geometry, goal, limits, xi0, tau0, threshold, tau_max, mu3, directions=(1, -1)):
        """(Plan or None, kind, message)."""
        out = (ctypes.c_double * 6)()
        kind = ctypes.c_int()
        msg = ctypes.create_string_buffer(STRIDE)
        found = self.lib.h_plan(
            memory,
            n_designs,
            doubles([geometry.l, geometry.d]),
            doubles(limits_row(limits)),
            doubles([*goal, *xi0, tau0, threshold, tau_max, mu3]),
            (ctypes.c_int * len(directions))(*directions),
            len(directions),
            out,
            ctypes.byref(kind),
            msg,
            STRIDE,
        )
        if kind.value or not found:
            return None, kind.value, _message(msg)
        v = list(out)
        return schedule.Plan(int(v[0]), int(v[1]), v[2], v[3], v[4], bool(v[5])), 0, ""

    def ball_edge_within_board(self, rows) -> Results:
        return self._bulk(self.lib.h_ball_edge_within_board, len(rows), 0, doubles(flat(rows)))


def python(f, *args):
    return outcome(f, *args)
