"""compat.c against the running Python, bit for bit: the ctypes binding of the compiled library
(compat.c with tests/cmodel/compat_harness.c, whose bulk calls apply one operation to whole
arrays), the seeded inputs, and the comparisons. Each comparison returns what differs (empty: all
the same): the value's bits (NaNs too), the exception's type and message.

No import of ballplate or pytest, so that another Python runs the same comparisons on a library
compiled once: `python3.13 tests/helpers/compat_cases.py LIB.so` prints what differs there."""

from __future__ import annotations

import cmath
import ctypes
import math
import operator
import random
import re
import struct
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

HARNESS = Path(__file__).resolve().parents[1] / "cmodel" / "compat_harness.c"

# compat.h's py_exc, and the Python exception (or outcome) each stands for
OK, VALUE, OVERFLOW, ZERO_DIVISION, COMPLEX_RESULT, INT_RANGE = range(6)
EXCEPTIONS = {ValueError: VALUE, OverflowError: OVERFLOW, ZeroDivisionError: ZERO_DIVISION}

# the harness's operations, in its tables' order, with the Python each mirrors
UNARY = {
    "sqrt": math.sqrt,
    "exp": math.exp,
    "expm1": math.expm1,
    "cos": math.cos,
    "sin": math.sin,
    "log": math.log,
    "degrees": math.degrees,
    "radians": math.radians,
    "fabs": abs,
}
BINARY = {
    "div": operator.truediv,
    "pow": operator.pow,
    "atan2": math.atan2,
    "remainder": math.remainder,
    "fmod": math.fmod,
    "copysign": math.copysign,
    "hypot": math.hypot,
    "hypot_311": math.hypot,  # the running Python's only under 3.11
    "hypot_312": math.hypot,  # ... under 3.12 and 3.13
    "min": min,
    "max": max,
}
TO_INT = {"ceil": math.ceil, "floor": math.floor, "round": round}
COMPLEX = {  # a, b complex; x = b.real where a float is mixed in
    "sum": operator.add,
    "diff": operator.sub,
    "prod": operator.mul,
    "quot": operator.truediv,
    "neg": lambda a, b: -a,
    "conj": lambda a, b: a.conjugate(),
    "exp": lambda a, b: cmath.exp(a),
    "sqrt": lambda a, b: cmath.sqrt(a),
    "abs": lambda a, b: complex(abs(a), 0.0),
    "rsum": lambda a, b: b.real + a,
    "rdiff": lambda a, b: b.real - a,
    "diffr": lambda a, b: a - b.real,
    "rprod": lambda a, b: b.real * a,
    "rquot": lambda a, b: b.real / a,
    "quotr": lambda a, b: a / b.real,
}
HYPOT_OF_THIS_PYTHON = "hypot_311" if sys.version_info < (3, 12) else "hypot_312"

DBL_MAX, DBL_MIN, TINY = sys.float_info.max, sys.float_info.min, 5e-324


def from_bits(bits: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", bits))[0]


def bits_of(x: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def quiet(x: float) -> float:
    """x, a signaling NaN made quiet (its quiet bit set). No arithmetic makes a signaling NaN;
    given one, Python's x - 0.0 or x * 1.0 quiets it, where the C compiler may have folded the
    operation away (compat.h says so): the comparisons take quiet NaNs only."""
    return from_bits(bits_of(x) | 0x0008000000000000) if math.isnan(x) else x


# the special values: zeros, infinities, NaNs (the default one, negative, with a payload),
# subnormals, the ends of the normal range, and ordinary numbers between
SPECIALS = [
    0.0,
    -0.0,
    math.inf,
    -math.inf,
    math.nan,
    from_bits(0xFFF8000000000000),
    from_bits(0x7FF8000000000123),
    TINY,
    -TINY,
    DBL_MIN,
    DBL_MIN - TINY,
    -DBL_MIN,
    DBL_MAX,
    -DBL_MAX,
    1.0,
    -1.0,
    0.5,
    -0.5,
    2.0,
    -2.0,
    3.0,
    -3.0,
    0.1,
    1e-300,
    1e300,
    math.pi,
    -1e16,
    710.0,
    -745.5,
]


class Compat:
    """The compiled compat library (with the harness), its bulk calls typed for ctypes."""

    def __init__(self, path: str | Path):
        self.lib = lib = ctypes.CDLL(str(path))
        d, i, n = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int), ctypes.c_size_t
        msgs = ctypes.POINTER(ctypes.c_char_p)
        lib.h_unary.argtypes = [ctypes.c_int, n, d, d, i, msgs]
        lib.h_binary.argtypes = [ctypes.c_int, n, d, d, d, i, msgs]
        lib.h_to_int.argtypes = [ctypes.c_int, n, d, ctypes.POINTER(ctypes.c_int64), i, msgs]
        lib.h_complex.argtypes = [ctypes.c_int, n, d, d, d, i, msgs]
        lib.h_texts.argtypes = [n, d, ctypes.c_char_p, ctypes.c_char_p, n]
        lib.h_texts.restype = n
        for name in ("py_repr", "py_repr_int64", "py_format", "py_repr_tuple"):
            getattr(lib, name).restype = ctypes.c_int
        lib.py_repr.argtypes = [ctypes.c_double, ctypes.c_char_p, n]
        lib.py_format.argtypes = [ctypes.c_double, ctypes.c_char_p, ctypes.c_char_p, n]
        lib.py_repr_int64.argtypes = [ctypes.c_int64, ctypes.c_char_p, n]
        lib.py_repr_tuple.argtypes = [d, n, ctypes.c_char_p, n]
        lib.py_exc_name.restype = ctypes.c_char_p

    def _run(self, fn, op: int, count: int, inputs, out_type=ctypes.c_double, width: int = 1):
        out = (out_type * (count * width))()
        err, msg = (ctypes.c_int * count)(), (ctypes.c_char_p * count)()
        fn(op, count, *inputs, out, err, msg)
        return list(out), list(err), [m.decode() if m else "" for m in msg]

    @staticmethod
    def _doubles(values: Sequence[float]):
        return (ctypes.c_double * len(values))(*values)

    def unary(self, name: str, xs: Sequence[float]):
        """(values, py_exc codes, messages) of the unary operation `name` on xs."""
        return self._run(self.lib.h_unary, list(UNARY).index(name), len(xs), [self._doubles(xs)])

    def binary(self, name: str, xs: Sequence[float], ys: Sequence[float]):
        inputs = [self._doubles(xs), self._doubles(ys)]
        return self._run(self.lib.h_binary, list(BINARY).index(name), len(xs), inputs)

    def to_int(self, name: str, xs: Sequence[float]):
        return self._run(self.lib.h_to_int, list(TO_INT).index(name), len(xs), [self._doubles(xs)], ctypes.c_int64)

    def complex(self, name: str, zs: Sequence[complex], ws: Sequence[complex]):
        """(values as complex, codes, messages) of the complex operation `name`."""
        pairs = [self._doubles([p for z in v for p in (z.real, z.imag)]) for v in (zs, ws)]
        out, err, msg = self._run(self.lib.h_complex, list(COMPLEX).index(name), len(zs), pairs, width=2)
        return [complex(out[2 * k], out[2 * k + 1]) for k in range(len(zs))], err, msg

    def texts(self, xs: Sequence[float], spec: str | None) -> list[str] | None:
        """repr (spec None) or format(x, spec) of each x; None if a spec is refused."""
        numbers = [int(m) for m in re.findall(r"\d+", spec or "")]  # a width and a precision add to the text
        cap = len(xs) * (40 + sum(numbers) + (330 if spec and spec[-1] in "fF%" else 0)) + 1024
        buf = ctypes.create_string_buffer(cap)
        used = self.lib.h_texts(len(xs), self._doubles(xs), None if spec is None else spec.encode(), buf, cap)
        if used == ctypes.c_size_t(-1).value:
            return None
        return buf.raw[:used].decode().split("\n")[:-1]

    def call_text(self, name: str, *args, size: int = 512) -> tuple[int, bytes]:
        """(return value, buffer bytes) of the formatting function `name` into a buffer of `size`."""
        buf = ctypes.create_string_buffer(size)
        return getattr(self.lib, name)(*args, buf, size), buf.raw


def outcome(f: Callable, *args):
    """(value, py_exc code, message) of f(*args) in this Python."""
    if f is operator.pow and -math.inf < args[0] < 0 and math.isfinite(args[1]) and args[1] != math.floor(args[1]):
        return None, COMPLEX_RESULT, ""  # a complex power (or OverflowError "complex exponentiation")
    try:
        value = f(*args)
    except tuple(EXCEPTIONS) as exc:
        return None, EXCEPTIONS[type(exc)], str(exc)
    if isinstance(value, int) and not -(2**63) <= value < 2**63:
        return None, INT_RANGE, ""
    return value, OK, ""


def _same(a, b, nan_bits: bool = True) -> bool:
    """Equal to the bit, for floats, ints and complex numbers; a NaN's sign and payload too unless
    not nan_bits (then any NaN is the same as any other)."""
    if isinstance(a, complex) or isinstance(b, complex):
        a, b = complex(a), complex(b)
        return _same(a.real, b.real, nan_bits) and _same(a.imag, b.imag, nan_bits)
    if isinstance(a, float) or isinstance(b, float):
        return bits_of(float(a)) == bits_of(float(b)) or (not nan_bits and math.isnan(a) and math.isnan(b))
    return a == b


def differences(
    label: str, args: Sequence[tuple], expected: list, got: tuple, limit: int = 5, nan_bits: bool = True
) -> list[str]:
    """What differs between this Python's outcomes and the C ones (values, codes, messages), the
    first `limit` cases named; NaNs to the bit if nan_bits."""
    values, codes, messages = got
    found = []
    for k, (want, args_k) in enumerate(zip(expected, args)):
        value, code, message = want
        if code != codes[k] or (code in (VALUE, OVERFLOW, ZERO_DIVISION) and message != messages[k]):
            found.append(f"{label}{args_k!r}: Python {code} {message!r}, C {codes[k]} {messages[k]!r}")
        elif code == OK and not _same(value, values[k], nan_bits):
            found.append(f"{label}{args_k!r}: Python {value!r}, C {values[k]!r}")
    return found[:limit] + ([f"... {len(found)} in all of {len(expected)}"] if len(found) > limit else [])


def check_unary(lib: Compat, name: str, xs: Sequence[float]) -> list[str]:
    expected = [outcome(UNARY[name], x) for x in xs]
    return differences(name, [(x,) for x in xs], expected, lib.unary(name, xs))


def check_binary(lib: Compat, name: str, xs: Sequence[float], ys: Sequence[float]) -> list[str]:
    expected = [outcome(BINARY[name], x, y) for x, y in zip(xs, ys)]
    return differences(name, list(zip(xs, ys)), expected, lib.binary(name, xs, ys))


def check_to_int(lib: Compat, name: str, xs: Sequence[float]) -> list[str]:
    expected = [outcome(TO_INT[name], x) for x in xs]
    return differences(name, [(x,) for x in xs], expected, lib.to_int(name, xs))


def check_complex(lib: Compat, name: str, zs: Sequence[complex], ws: Sequence[complex]) -> list[str]:
    """The complex operation `name` against Python's, any NaN the same as any other: where two NaNs
    meet in a + b or a * b, x86 returns the first operand's, and compilers swap the operands of
    these commutative operations as they like (gcc compiled CPython's, clang compat.c); a NaN is a
    NaN either way, its sign and payload are not a property of the source."""
    expected = [outcome(COMPLEX[name], z, w) for z, w in zip(zs, ws)]
    return differences(name, list(zip(zs, ws)), expected, lib.complex(name, zs, ws), nan_bits=False)


def check_texts(lib: Compat, xs: Sequence[float], spec: str | None, limit: int = 5) -> list[str]:
    """repr (spec None) or format(x, spec) of C against this Python's."""
    got = lib.texts(xs, spec)
    if got is None:
        return [f"format spec {spec!r} refused"]
    want = [repr(x) if spec is None else format(x, spec) for x in xs]
    found = [f"{spec!r} of {x!r}: Python {w!r}, C {g!r}" for x, w, g in zip(xs, want, got) if w != g]
    return found[:limit] + ([f"... {len(found)} in all of {len(xs)}"] if len(found) > limit else [])


# ---- seeded inputs ----------------------------------------------------------------------------


def sample(rng: random.Random, n: int, kinds: Sequence[str] = ("unit", "moderate", "wide", "bits")) -> list[float]:
    """n floats of several magnitudes, the kinds taken in turn: unit [0, 1), moderate [-10, 10),
    wide (a random sign times 2**[-1074, 1024), finite), bits (any 64-bit pattern: NaNs and
    infinities too), subnormal, integer (small integers as floats), half (n + 0.5), big (1e3 to
    1e6)."""
    make = {
        "unit": lambda: rng.random(),
        "moderate": lambda: rng.uniform(-10.0, 10.0),
        "wide": lambda: math.copysign(min(2.0 ** rng.uniform(-1074.0, 1024.0), DBL_MAX), rng.random() - 0.5),
        "bits": lambda: quiet(from_bits(rng.getrandbits(64))),
        "subnormal": lambda: math.copysign(rng.random() * DBL_MIN, rng.random() - 0.5),
        "integer": lambda: float(rng.randint(-100, 100)),
        "half": lambda: rng.randint(-1000, 1000) + 0.5,
        "big": lambda: math.copysign(10.0 ** rng.uniform(3.0, 6.0), rng.random() - 0.5),
    }
    return [make[kinds[k % len(kinds)]]() for k in range(n)]


def special_pairs() -> tuple[list[float], list[float]]:
    """Every pair of SPECIALS."""
    return [x for x in SPECIALS for _ in SPECIALS], [y for _ in SPECIALS for y in SPECIALS]


def halfway_cases(rng: random.Random, n: int) -> list[tuple[float, str]]:
    """(x, spec) where x lies exactly halfway between two texts of spec: x = K / 2**s (K odd) has
    s decimals, its last a 5, and D significant digits; '.{s-1}f', '.{D-1}g' and '.{D-2}e' round
    it at that 5 (half to even, as Python does on the exact binary value)."""
    cases = []
    while len(cases) < n:
        k, s = rng.randrange(1, 2**20, 2), rng.randint(1, 12)
        x = math.copysign(k / 2.0**s, rng.random() - 0.5)
        digits = len(str(k * 5**s).rstrip("0"))  # x = k * 5**s / 10**s
        cases += [(x, f".{s - 1}f"), (x, f".{digits - 1}g")] + ([(x, f".{digits - 2}e")] if digits > 1 else [])
    return cases[:n]


# ---- every comparison, by name (the standalone run) -----------------------------------------------


def all_checks(lib: Compat, seed: int = 20260611, n: int = 20000) -> dict[str, list[str]]:
    """Each comparison of the tests, on n inputs each (fewer than the tests' for a quick run)."""
    rng = random.Random(seed)
    out: dict[str, list[str]] = {}
    xs = sample(rng, n, ("unit", "moderate", "wide", "bits", "subnormal", "integer", "half", "big"))
    sx, sy = special_pairs()
    for name in UNARY:
        out[f"math {name}"] = check_unary(lib, name, xs + SPECIALS)
    ys = sample(rng, n, ("unit", "moderate", "wide", "bits", "subnormal", "integer", "half", "big"))
    for name in BINARY:
        if name.startswith("hypot") and name != HYPOT_OF_THIS_PYTHON:
            continue  # py_hypot is 3.12's algorithm (the C against the C below)
        out[f"math {name}"] = check_binary(lib, name, xs + sx, ys + sy)
    default, v312 = lib.binary("hypot", xs + sx, ys + sy)[0], lib.binary("hypot_312", xs + sx, ys + sy)[0]
    out["math hypot is 3.12's"] = [f"hypot{a}" for a, p, q in zip(zip(xs, ys), default, v312) if not _same(p, q)]
    for name in TO_INT:
        out[f"int {name}"] = check_to_int(lib, name, xs + SPECIALS)
    zs = [complex(a, b) for a, b in zip(xs, ys)]
    ws = zs[1:] + zs[:1]
    for name in COMPLEX:
        out[f"complex {name}"] = check_complex(lib, name, zs, ws)
    for spec in (None, ".3g", ".4g", ".6g", ".9g", "g", ".0e", ".2f", ".1f", "", ".17g", "e", "+.3e", "z.1f"):
        out[f"text {spec!r}"] = check_texts(lib, xs + SPECIALS, spec)
    for x, spec in halfway_cases(rng, 3000):
        out.setdefault("text halfway", []).extend(check_texts(lib, [x], spec))
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(f"usage: {argv[0]} COMPAT_LIBRARY.so (compat.c and compat_harness.c, default visibility)")
        return 2
    results = all_checks(Compat(argv[1]))
    for name, found in results.items():
        print(f"{name}: {'same' if not found else f'{len(found)} differences'}")
        for line in found:
            print("   ", line)
    bad = sum(1 for found in results.values() if found)
    print(f"Python {sys.version.split()[0]}: {len(results) - bad} comparisons the same, {bad} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
