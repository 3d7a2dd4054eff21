"""The controller's C structs (cmodel/contract.h) as the rows of doubles that the harnesses of
contract, loops and timestate read and write (tests/cmodel/controller_rows.h, in the Python's field
order), and the library of a controller harness compiled with the C model."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from ballplate.model import attitude, contract
from ballplate.model.contract import (
    Budget,
    Command,
    ControllerParams,
    ControllerState,
    DelayWatch,
    Excursion,
    InputWatch,
    LoopFlight,
    LoopStart,
)
from helpers import lq_cases

CMODEL_TESTS = Path(__file__).resolve().parents[1] / "cmodel"
# the C model's files a controller harness is compiled with (the harness includes the module it tests)
SOURCES = (
    "compat.c",
    "errors.c",
    "linalg.c",
    "lq.c",
    "pantograph.c",
    "orientation.c",
    "plant.c",
    "schedule.c",
    "attitude.c",
)
PARAMS_ROW, STATE_ROW, MEASUREMENT_ROW, COMMAND_ROW, LOOP_ROW = 37, 64, 11, 16, 14


def compile_library(out: Path, toolchain, harness: str, sources=SOURCES) -> Path:
    """The harness (tests/cmodel/<harness>) with the C model's `sources`, warnings as errors,
    default visibility; math.hypot is this Python's algorithm."""
    return toolchain.compile_c(
        [*(toolchain.CMODEL / name for name in sources), CMODEL_TESTS / harness],
        out,
        include_dirs=[toolchain.CMODEL, CMODEL_TESTS],
        defines=lq_cases.hypot_defines(),
        visibility_hidden=False,
        warnings_as_errors=True,
    )


def _flat(x) -> list[float]:
    """A parameter set's values in field order, nested sets in their place."""
    if dataclasses.is_dataclass(x):
        return [v for f in dataclasses.fields(x) for v in _flat(getattr(x, f.name))]
    return [float(x)]


def params_row(p: ControllerParams) -> list[float]:
    row = _flat(p)
    assert len(row) == PARAMS_ROW
    return row


def unchecked_params(**fields) -> ControllerParams:
    """ControllerParams with the given fields, none of them checked (to reach the rules and the
    model's arithmetic with values the checks refuse)."""
    p = object.__new__(ControllerParams)
    for f in dataclasses.fields(ControllerParams):
        object.__setattr__(p, f.name, fields.get(f.name, getattr(ControllerParams(), f.name)))
    return p


def loop_row(loop: attitude.Loop | None) -> list[float]:
    return [0.0] * LOOP_ROW if loop is None else [float(x) for x in (*loop[:9], *loop.times)]


def loop_of(row) -> attitude.Loop:
    return attitude.Loop(*row[:9], times=tuple(row[9:14]))


def _optional(present: bool, values) -> list[float]:
    return [1.0 if present else 0.0, *(float(v) for v in values)]


def state_row(st: ControllerState) -> list[float]:
    d, e, b, f, w = st.delay, st.excursion, st.budget, st.loop, st.watch
    row = [st.phase, st.switches, st.started, st.converged, st.held_start, *st.last_q_dot, *st.motor_speeds]
    row += [d.detected, *_optional(d.theta_prev is not None, [d.theta_prev or 0.0]), d.h_prev, *d.mu3_sent, d.stalled]
    row += [e.direction, e.design, e.recheck_at, b.excursions, b.elapsed, b.holding]
    row += _optional(f.loop is not None, loop_row(f.loop))
    row += _optional(f.start is not None, f.start or [0.0] * 7)
    row += [f.time, f.loops, f.oriented, *f.q_sum, f.q_count]
    row += _optional(w.q_first is not None, w.q_first or [0.0] * 4)
    row += [w.q_moved, w.rolled, *w.centre_prev]
    row = [float(v) for v in row]
    assert len(row) == STATE_ROW
    return row


def state_of(row) -> ControllerState:
    """The ControllerState a row stands for (its ints ints, its bools bools, None where flagged)."""
    r = list(row)
    i = int

    def b(v: float) -> bool:
        return v != 0.0

    head, r = r[:11], r[11:]
    dl, r = r[:7], r[7:]
    eb, r = r[:6], r[6:]
    fl, r = r[:31], r[31:]
    w = r
    return ControllerState(
        phase=i(head[0]),
        switches=i(head[1]),
        started=b(head[2]),
        converged=b(head[3]),
        held_start=b(head[4]),
        last_q_dot=tuple(head[5:8]),
        motor_speeds=tuple(head[8:11]),
        delay=DelayWatch(i(dl[0]), dl[2] if b(dl[1]) else None, dl[3], (dl[4], dl[5]), b(dl[6])),
        excursion=Excursion(i(eb[0]), i(eb[1]), eb[2]),
        budget=Budget(i(eb[3]), eb[4], b(eb[5])),
        loop=LoopFlight(
            loop_of(fl[1:15]) if b(fl[0]) else None,
            LoopStart(*fl[16:23]) if b(fl[15]) else None,
            fl[23],
            i(fl[24]),
            b(fl[25]),
            tuple(fl[26:30]),
            i(fl[30]),
        ),
        watch=InputWatch(tuple(w[1:5]) if b(w[0]) else None, b(w[5]), w[6], (w[7], w[8])),
    )


def measurement_row(y: contract.Measurement) -> list[float]:
    return [float(v) for v in y]


def command_row(c: Command) -> list[float]:
    return [float(v) for v in c]


def command_of(row) -> Command:
    """The Command a row stands for, with each field of its type."""
    values = []
    for name, v in zip(Command._fields, row):
        default = Command._field_defaults[name]
        values.append(bool(v) if isinstance(default, bool) else int(v) if isinstance(default, int) else v)
    return Command(*values)


def random_measurement(r, g=None) -> contract.Measurement:
    """A measurement near the goal box (not a consistent plant state)."""
    return contract.Measurement(
        r.uniform(-0.03, 0.03),
        r.uniform(-0.03, 0.03),
        r.uniform(-0.1, 0.1),
        0.35 + r.uniform(-0.1, 0.1),
        r.uniform(-1.0, 1.0),
        r.uniform(0.5, 2.5),
        r.uniform(0.5, 2.5),
        *_unit(r),
    )


def _unit(r) -> tuple[float, float, float, float]:
    q = [r.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(x * x for x in q))
    return tuple(x / n for x in q)
