"""The C model (src/ballplate/cmodel/) against the Python model, bit for bit: the ctypes binding of
the compiled model with its tests' harness (tests/cmodel/model_harness.c, whose calls apply one
function to whole arrays of cases), and the comparisons. A comparison returns what differs (empty:
all the same): a value's bits (any NaN equals any NaN: compat.h says why), the error's kind and
message (str() of the Python exception)."""

from __future__ import annotations

import ctypes
import math
import struct
from collections.abc import Callable, Sequence
from pathlib import Path

from ballplate.fmu import toolchain
from ballplate.model.pantograph import KinematicsError, Pose, SingularityError
from ballplate.model.plant import BallLeftBoard, PlantParams, PlantState

HARNESS = Path(__file__).resolve().parents[1] / "cmodel" / "model_harness.c"
# the C model's files, each beside the Python module it mirrors (compat and errors under them all)
MODULES = ("pantograph", "orientation", "sensor", "plant")
SOURCES = tuple(toolchain.CMODEL / f"{name}.c" for name in ("compat", "errors", *MODULES))

# errors.h's ErrorKind
ERR_NONE, ERR_VALUE, ERR_KINEMATICS, ERR_SINGULARITY, ERR_BALL_LEFT_BOARD, ERR_ARITHMETIC = range(6)
STRIDE = 512  # bytes of a message in the harness's arrays (the longest is about 250)

# the harness's orientation operations, in its order
ORIENTATION = (
    "angular_velocity",
    "integral_of_omega",
    "commutator_term",
    "from_rotation_vector",
    "multiply",
    "normalised",
    "advance",
    "rotate",
    "conjugate",
    "rotation_vector",
    "angle_between",
    "body_z",
    "tilt_between",
    "rotation_to",
    "COMMUTATOR_WEIGHT",
    "IDENTITY",
)
ORIENTATION_IN = 10  # doubles in per case


def compile_model(out: str | Path) -> Path:
    """The C model and the harness as one shared library, warnings as errors."""
    return toolchain.compile_c(
        [*SOURCES, HARNESS], out, include_dirs=[toolchain.CMODEL], visibility_hidden=False, warnings_as_errors=True
    )


def kind_of(exc: BaseException) -> int:
    """The ErrorKind a Python exception of the model stands for."""
    for cls, kind in (
        (BallLeftBoard, ERR_BALL_LEFT_BOARD),
        (SingularityError, ERR_SINGULARITY),
        (KinematicsError, ERR_KINEMATICS),
        (ValueError, ERR_VALUE),
        (ArithmeticError, ERR_ARITHMETIC),
    ):
        if isinstance(exc, cls):
            return kind
    raise TypeError(f"not an exception of the model: {exc!r}")


def outcome(f: Callable, *args) -> tuple[object, int, str]:
    """(value, kind, message) of f(*args) in Python: (None, kind, str(exc)) where it raises one of
    the model's exceptions, with the state a BallLeftBoard carries as the value."""
    try:
        return f(*args), ERR_NONE, ""
    except (ValueError, ArithmeticError) as exc:
        return getattr(exc, "state", None), kind_of(exc), str(exc)


def bits(x: float) -> int:
    """The bits of x; every NaN the same."""
    return 0x7FF8000000000000 if math.isnan(x) else struct.unpack("<Q", struct.pack("<d", x))[0]


def same(a: Sequence[float], b: Sequence[float]) -> bool:
    """Whether a and b have the same bits (any NaN equal to any NaN)."""
    if len(a) != len(b):
        return False
    if struct.pack(f"<{len(a)}d", *a) == struct.pack(f"<{len(b)}d", *b):
        return True
    return all(bits(x) == bits(y) for x, y in zip(a, b))


def doubles(values: Sequence[float]):
    return (ctypes.c_double * len(values))(*values)


def flat(rows: Sequence[Sequence[float]]) -> list[float]:
    return [float(v) for row in rows for v in row]


def plant_params_row(p: PlantParams) -> list[float]:
    """The harness's 9 parameters of a PlantParams."""
    g = p.geometry
    mode = float(int(p.speed_limit_mode))
    return [g.l, g.d, p.board_half_width, p.margin_limit, p.max_joint_speed, mode, p.ball_radius, p.rolling_ratio] + [
        p.motor_lag
    ]


class Results:
    """The harness's answer for n cases: values (width per case), kinds, messages."""

    def __init__(self, values: list[float], width: int, kinds: list[int], messages: list[str]):
        self.values, self.width, self.kinds, self.messages = values, width, kinds, messages

    def __len__(self) -> int:
        return len(self.kinds)

    def value(self, i: int) -> list[float]:
        return self.values[self.width * i : self.width * (i + 1)]

    def differences(self, expected: Sequence[tuple[object, int, str]], to_row: Callable = tuple) -> list[str]:
        """What differs from the Python's outcomes (value, kind, message) case by case; a value is
        compared where the Python has one (to_row makes it a row of floats, which is compared with
        as many of the case's values)."""
        found = []
        for i, (value, kind, message) in enumerate(expected):
            got = (self.kinds[i], self.messages[i])
            if got != (kind, message):
                found.append(f"case {i}: C {got}, Python {(kind, message)}")
            elif value is not None:
                row = [float(v) for v in to_row(value)]
                if not same(self.value(i)[: len(row)], row):
                    found.append(f"case {i}: C {self.value(i)}, Python {row}")
        return found


class Model:
    """The compiled C model with the harness, its bulk calls."""

    def __init__(self, path: str | Path):
        self.lib = lib = ctypes.CDLL(str(path))
        d, i, n, s = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int), ctypes.c_size_t, ctypes.c_char_p
        u64 = ctypes.POINTER(ctypes.c_uint64)
        lib.h_d_below_two_l.argtypes = [n, d, d, i, s, n]
        lib.h_forward.argtypes = [n, d, d, i, i, s, n]
        lib.h_inverse.argtypes = [n, d, d, i, s, n]
        lib.h_joint_speeds.argtypes = [n, d, d, d, i, s, n]
        lib.h_orientation.argtypes = [ctypes.c_int, n, d, d, i, s, n]
        lib.h_sensor_size.restype = n
        lib.h_gaussian_pair.argtypes = [n, u64, u64, d]
        lib.h_sensor_init.argtypes = [ctypes.c_void_p, d, ctypes.c_uint64, s, n]
        lib.h_sensor_read.argtypes = [ctypes.c_void_p, n, d, d, i, s, n]
        lib.h_sensor_samples.argtypes = [ctypes.c_void_p]
        lib.h_sensor_samples.restype = ctypes.c_uint64
        lib.h_plant_constants.argtypes = [d]
        lib.h_initial_state.argtypes = [n, d, d, d, i, s, n]
        lib.h_step.argtypes = [n, d, d, d, d, i, s, n]
        lib.h_run.argtypes = [d, d, n, d, ctypes.c_int, d, i, s, n]
        lib.h_run.restype = n
        lib.h_outputs.argtypes = [n, d, d, d, i, s, n]
        lib.h_derivatives.argtypes = [n, d, d, d, d, i, s, n]
        lib.h_event_indicators.argtypes = [n, d, d, d, i, s, n]
        lib.h_at_event.argtypes = [n, d, d, d, d, i, s, n]
        lib.h_check_state.argtypes = [n, d, d, d, i, s, n]

    @staticmethod
    def _call(fn, count: int, width: int, *inputs, lead: tuple = (), found: bool | None = None) -> Results:
        """fn(*lead, count, *inputs, out[, found], kinds, messages, STRIDE) as Results (.found: the
        flags of forward_or_none, where asked for)."""
        out = (ctypes.c_double * max(1, count * width))(*([math.nan] * (count * width)))
        kinds, msg = (ctypes.c_int * max(1, count))(), ctypes.create_string_buffer(max(1, count) * STRIDE)
        flags = (ctypes.c_int * max(1, count))() if found else None
        fn(*lead, count, *inputs, out, *(() if found is None else (flags,)), kinds, msg, STRIDE)
        raw = msg.raw
        messages = [raw[k * STRIDE : (k + 1) * STRIDE].split(b"\0", 1)[0].decode() for k in range(count)]
        results = Results(list(out), width, list(kinds)[:count], messages)
        results.found = list(flags)[:count] if flags is not None else None
        return results

    # -- pantograph: rows (l, d, a, b) --
    def d_below_two_l(self, rows) -> Results:
        return self._call(self.lib.h_d_below_two_l, len(rows), 0, doubles(flat(rows)))

    def forward(self, rows, or_none: bool = False) -> Results:
        return self._call(self.lib.h_forward, len(rows), 14, doubles(flat(rows)), found=or_none)

    def inverse(self, rows) -> Results:
        return self._call(self.lib.h_inverse, len(rows), 2, doubles(flat(rows)))

    def joint_speeds(self, poses: Sequence[Pose], rows) -> Results:
        return self._call(self.lib.h_joint_speeds, len(rows), 2, doubles(flat(poses)), doubles(flat(rows)))

    # -- orientation: rows of up to ORIENTATION_IN doubles --
    def orientation(self, name: str, rows) -> Results:
        padded = [list(r) + [0.0] * (ORIENTATION_IN - len(r)) for r in rows]
        return self._call(self.lib.h_orientation, len(rows), 4, doubles(flat(padded)), lead=(ORIENTATION.index(name),))

    # -- sensor --
    def gaussian_pairs(self, seeds: Sequence[int], indices: Sequence[int]) -> list[float]:
        out = (ctypes.c_double * (2 * len(seeds)))()
        u64 = ctypes.c_uint64 * len(seeds)
        self.lib.h_gaussian_pair(len(seeds), u64(*seeds), u64(*indices), out)
        return list(out)

    def sensor(self, noise: float, seed: int, delay: int, orientation_noise: float) -> CSensor:
        return CSensor(self, noise, seed, delay, orientation_noise)

    # -- plant --
    def plant_constants(self) -> list[float]:
        out = (ctypes.c_double * 19)()
        self.lib.h_plant_constants(out)
        return list(out)

    def initial_state(self, params: Sequence[PlantParams], rows) -> Results:
        p = doubles(flat(plant_params_row(x) for x in params))
        return self._call(self.lib.h_initial_state, len(rows), 13, p, doubles(flat(rows)))

    def step(self, params: Sequence[PlantParams], states: Sequence[PlantState], commands) -> Results:
        """commands: rows (q1_dot, q2_dot, q3_dot, h, attitude)."""
        p = doubles(flat(plant_params_row(x) for x in params))
        return self._call(self.lib.h_step, len(states), 13, p, doubles(flat(states)), doubles(flat(commands)))

    def outputs(self, params: Sequence[PlantParams], states: Sequence[PlantState]) -> Results:
        p = doubles(flat(plant_params_row(x) for x in params))
        return self._call(self.lib.h_outputs, len(states), 20, p, doubles(flat(states)))

    def derivatives(self, params: Sequence[PlantParams], states: Sequence[PlantState], commands) -> Results:
        """commands: rows (q1_dot, q2_dot, q3_dot)."""
        p = doubles(flat(plant_params_row(x) for x in params))
        return self._call(self.lib.h_derivatives, len(states), 13, p, doubles(flat(states)), doubles(flat(commands)))

    def event_indicators(self, params: Sequence[PlantParams], states: Sequence[PlantState]) -> Results:
        p = doubles(flat(plant_params_row(x) for x in params))
        return self._call(self.lib.h_event_indicators, len(states), 2, p, doubles(flat(states)))

    def check_state(self, params: Sequence[PlantParams], states: Sequence[PlantState]) -> Results:
        p = doubles(flat(plant_params_row(x) for x in params))
        return self._call(self.lib.h_check_state, len(states), 0, p, doubles(flat(states)))

    def at_event(self, params: Sequence[PlantParams], states: Sequence[PlantState], commands) -> Results:
        """commands: rows (q1_dot, q2_dot, q3_dot)."""
        p = doubles(flat(plant_params_row(x) for x in params))
        return self._call(self.lib.h_at_event, len(states), 13, p, doubles(flat(states)), doubles(flat(commands)))

    def run(self, params: PlantParams, state: PlantState, commands, attitude: bool = True):
        """One plant stepped with each command (q1_dot, q2_dot, q3_dot, h) in turn: the states after
        each step made ([13 floats], the state reached included when the ball left the board), and
        the error that stopped it (kind, message; ERR_NONE, '' for none)."""
        count = len(commands)
        out = (ctypes.c_double * max(1, 13 * count))()
        kind, msg = ctypes.c_int(), ctypes.create_string_buffer(STRIDE)
        made = self.lib.h_run(
            doubles(plant_params_row(params)),
            doubles(list(state)),
            count,
            doubles(flat(commands)),
            attitude,
            out,
            ctypes.byref(kind),
            msg,
            STRIDE,
        )
        rows = made + (kind.value == ERR_BALL_LEFT_BOARD)
        values = list(out)
        return [values[13 * k : 13 * (k + 1)] for k in range(rows)], (kind.value, msg.value.decode())


class CSensor:
    """A C Sensor in memory this object owns (a plain struct: copy() is a saved state)."""

    def __init__(self, model: Model, noise: float, seed: int, delay: int, orientation_noise: float):
        self.model = model
        self.memory = ctypes.create_string_buffer(model.lib.h_sensor_size())
        msg = ctypes.create_string_buffer(STRIDE)
        self.kind = model.lib.h_sensor_init(self.memory, doubles([noise, delay, orientation_noise]), seed, msg, STRIDE)
        self.message = msg.value.decode()

    @property
    def samples(self) -> int:
        return self.model.lib.h_sensor_samples(self.memory)

    def read(self, rows) -> Results:
        """Readings in a row of (xb, yb, qw, qx, qy, qz)."""
        return Model._call(self.model.lib.h_sensor_read, len(rows), 6, doubles(flat(rows)), lead=(self.memory,))

    def save(self) -> bytes:
        return self.memory.raw

    def restore(self, saved: bytes) -> None:
        ctypes.memmove(self.memory, saved, len(saved))
