"""cmodel/timestate.c against model/timestate.py: a Python TimeStateController and a C one stepped
side by side (Twin), every command and every state compared bit for bit (the structs as rows of
doubles, tests/helpers/controller_cases.py), and closed loops with the Python plant that drive them."""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

from ballplate.model import plant, timestate
from ballplate.model.contract import ControllerParams, Measurement
from ballplate.model.lq import LqWeights
from helpers import controller_cases as cases
from helpers.cmodel import STRIDE, doubles, flat, outcome, same

SOURCES = (*cases.SOURCES, "contract.c", "loops.c", "timestate.c")
P, D, S, N = ctypes.c_void_p, ctypes.c_double, ctypes.c_char_p, ctypes.c_size_t


def compile_library(out: Path, toolchain) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(cases.compile_library(out, toolchain, "timestate_harness.c", SOURCES)))
    lib.h_controller_size.restype = N
    lib.h_init.argtypes = [P, P, P, ctypes.c_long, S, N]
    lib.h_step.argtypes = [P, P, D, P, P, S, N]
    lib.h_get_state.argtypes = [P, P]
    lib.h_set_state.argtypes = [P, P]
    lib.h_reset.argtypes = [P]
    lib.h_inspect.argtypes = [P, N, P, P, P, P]
    lib.h_check_measurement.argtypes = [N, P, P, P, P, P, S, N]
    return lib


class Mismatch(AssertionError):
    pass


class Twin:
    """The Python controller and the C one with the same parameters (and family)."""

    def __init__(self, lib, params: ControllerParams, family=None):
        self.lib = lib
        self.params = params
        self.memory = ctypes.create_string_buffer(lib.h_controller_size())
        msg = ctypes.create_string_buffer(STRIDE)
        rows = flat([[w.q_ball, w.q_board, w.q_psi, w.r_mu] for w in family or [LqWeights()]])
        n = -1 if family is None else len(family)
        self.python, self.init_kind, self.init_message = outcome(
            lambda: (
                timestate.TimeStateController(params)
                if family is None
                else timestate.TimeStateController(params, family)
            )
        )
        self.c_kind = lib.h_init(self.memory, doubles(cases.params_row(params)), doubles(rows), n, msg, STRIDE)
        self.c_message = msg.value.decode()
        self.steps = 0

    def state_row(self) -> list[float]:
        out = (ctypes.c_double * cases.STATE_ROW)()
        self.lib.h_get_state(self.memory, out)
        return list(out)

    def step(self, y: Measurement, h: float):
        """Both controllers' step: the Python's (command, kind, message); Mismatch where the C differs."""
        command, state = (ctypes.c_double * cases.COMMAND_ROW)(), (ctypes.c_double * cases.STATE_ROW)()
        msg = ctypes.create_string_buffer(STRIDE)
        kind = self.lib.h_step(self.memory, doubles(list(y)), h, command, state, msg, STRIDE)
        want = outcome(self.python.step, y, h)
        k = self.steps
        self.steps += 1
        if (kind, msg.value.decode()) != want[1:]:
            raise Mismatch(f"step {k}: C {(kind, msg.value.decode())}, Python {want[1:]}")
        if want[0] is not None and not same(list(command), cases.command_row(want[0])):
            raise Mismatch(f"step {k}: C command {list(command)}, Python {list(want[0])}")
        py_state = cases.state_row(self.python.state)
        if not same(list(state), py_state):
            diff = [i for i, (a, b) in enumerate(zip(state, py_state)) if not same([a], [b])]
            raise Mismatch(
                f"step {k}: states differ at {diff}: C {[state[i] for i in diff]}, Python {[py_state[i] for i in diff]}"
            )
        return want

    def set_state(self, st) -> None:
        self.python.state = st
        self.lib.h_set_state(self.memory, doubles(cases.state_row(st)))

    def reset(self) -> None:
        self.python.reset()
        self.lib.h_reset(self.memory)


def closed_loop(
    twin: Twin,
    pp: plant.PlantParams,
    start: dict,
    h: float,
    steps: int,
    delay: int = 0,
    disturb=None,
    stop_converged: bool = True,
):
    """The plant (Python) driven by the twin's commands for up to `steps` steps, Gauss-Seidel (delay 0)
    or each command acting `delay` steps late; disturb(k, y) -> y changes what the controller reads.
    Returns the Python's outcomes, step by step; ends at an error, the ball leaving the board, or
    (stop_converged) once converged."""
    s = plant.initial_state(pp, **start)
    pending = [(0.0, 0.0, 0.0)] * delay
    outcomes = []
    for k in range(steps):
        y = Measurement.of(plant.outputs(pp, s))
        if disturb is not None:
            y = disturb(k, y)
        want = twin.step(y, h)
        outcomes.append(want)
        if want[1]:
            break
        cmd = want[0]
        if stop_converged and cmd.converged:
            break
        pending.append(tuple(cmd[:3]))
        applied = pending.pop(0)
        try:
            s = plant.step(pp, s, *applied, h)
        except (plant.BallLeftBoard, ValueError):
            break
    return outcomes


def nan_free(x: float) -> bool:
    return not math.isnan(x)
