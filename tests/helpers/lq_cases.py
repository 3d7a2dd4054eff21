"""cmodel/linalg.c and lq.c against model/linalg.py and lq.py, bit for bit: the ctypes binding of the
compiled library (linalg.c, lq.c through tests/cmodel/lq_harness.c, which reaches lq.c's static
_residual and _lyapunov, compat.c and errors.c), whose calls take and return what the Python's do
(lists of rows of float or complex) and raise what the Python raises (ValueError, or
ArithmeticError for its subclasses), and the comparisons.

A comparison runs the Python function and its C twin on the same arguments and reports what differs:
a value's type (float or complex: the C mirrors the Python's types), its bits (the two parts of a
complex apart, signed zeros too; any NaN is the same as any other, as compat_cases.check_complex
says why), or the exception's kind and message."""

from __future__ import annotations

import ctypes
import math
import struct
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

HARNESS = Path(__file__).resolve().parents[1] / "cmodel" / "lq_harness.c"
MODEL_SOURCES = ("linalg.c", "compat.c", "errors.c")  # lq.c comes in through the harness

ERR_NONE, ERR_VALUE, ERR_KINEMATICS, ERR_SINGULARITY, ERR_BALL_LEFT_BOARD, ERR_ARITHMETIC = range(6)  # errors.h
MODEL_MESSAGE_SIZE = 1024


class PyComplex(ctypes.Structure):
    _fields_ = [("re", ctypes.c_double), ("im", ctypes.c_double)]


class ModelError(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("message", ctypes.c_char * MODEL_MESSAGE_SIZE)]


class LqWeights(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in ("q_ball", "q_board", "q_psi", "r_mu")]


def hypot_defines() -> list[str]:
    """The define that makes compat's py_hypot this Python's math.hypot (3.11's differs below 2**-1022)."""
    return ["PYCOMPAT_HYPOT_311"] if sys.version_info < (3, 12) else []


def compile_library(out: Path, toolchain_module, tc=None) -> Path:
    """The library, warnings as errors, default visibility; math.hypot is this Python's algorithm."""
    cmodel = toolchain_module.CMODEL
    return toolchain_module.compile_c(
        [*(cmodel / name for name in MODEL_SOURCES), HARNESS],
        out,
        include_dirs=[cmodel],
        defines=hypot_defines(),
        visibility_hidden=False,
        warnings_as_errors=True,
        toolchain=tc,
    )


# ---- values in and out ------------------------------------------------------------------------


def _doubles(values: Sequence[float], size: int | None = None):
    array = (ctypes.c_double * max(size or len(values), 1))()
    for k, x in enumerate(values):
        array[k] = x
    return array


def _complexes(values: Sequence[complex], size: int | None = None):
    array = (PyComplex * max(size or len(values), 1))()
    for k, z in enumerate(values):
        z = complex(z)  # complex(x) of a float is (x, 0.0), as c_real makes it
        array[k] = PyComplex(z.real, z.imag)
    return array


def _flat(rows: Sequence[Sequence]) -> list:
    return [x for row in rows for x in row]


def _rows(array, n: int, m: int, kind=float) -> list[list]:
    if kind is complex:
        return [[complex(array[i * m + j].re, array[i * m + j].im) for j in range(m)] for i in range(n)]
    return [[array[i * m + j] for j in range(m)] for i in range(n)]


def _vector(array, n: int, kind=float) -> list:
    return _rows(array, 1, n, kind)[0]


class Lib:
    """The compiled library; each call is its Python twin's, in the Python's shapes."""

    def __init__(self, path: str | Path):
        self.lib = lib = ctypes.CDLL(str(path))
        lib.h_layout.restype = ctypes.c_size_t
        lib.linalg_dot.restype = ctypes.c_double
        lib.linalg_dot_complex.restype = PyComplex
        lib.linalg_max_abs.restype = ctypes.c_double
        p = ctypes.c_void_p
        lib.linalg_add.argtypes = [ctypes.c_int, ctypes.c_int, p, p, ctypes.c_double, p]  # the one double argument

    def layout(self) -> tuple[int, int, int, int]:
        """sizeof(pycomplex), sizeof(ModelError), offsetof(ModelError, message), sizeof(LqWeights)."""
        return tuple(self.lib.h_layout(k) for k in range(4))

    @staticmethod
    def _check(rc: int, err: ModelError) -> None:
        """Raise the Python exception the C reported."""
        if rc == ERR_NONE:
            return
        message = err.message.decode()
        if rc != err.kind:
            raise AssertionError(f"the C returned {rc} but recorded {err.kind} {message!r}")
        raise (ArithmeticError if rc == ERR_ARITHMETIC else ValueError)(message)

    def _call(self, name: str, *args) -> None:
        err = ModelError()
        self._check(getattr(self.lib, name)(*args, ctypes.byref(err)), err)

    # ---- linalg
    def identity(self, n: int) -> list[list[float]]:
        out = _doubles([], n * n)
        self.lib.linalg_identity(n, out)
        return _rows(out, n, n)

    def transpose(self, a) -> list[list[float]]:
        n, m = len(a), len(a[0])
        out = _doubles([], n * m)
        self.lib.linalg_transpose(n, m, _doubles(_flat(a)), out)
        return _rows(out, m, n)

    def dot(self, x, y) -> float:
        return self.lib.linalg_dot(len(x), _doubles(x), _doubles(y))

    def dot_complex(self, x, y) -> complex:
        z = self.lib.linalg_dot_complex(len(x), _complexes(x), _complexes(y))
        return complex(z.re, z.im)

    def matvec(self, a, x) -> list[float]:
        out = _doubles([], len(a))
        self.lib.linalg_matvec(len(a), len(x), _doubles(_flat(a)), _doubles(x), out)
        return _vector(out, len(a))

    def matmul(self, a, b) -> list[list[float]]:
        n, m, p = len(a), len(b), len(b[0])
        out = _doubles([], n * p)
        self.lib.linalg_matmul(n, m, p, _doubles(_flat(a)), _doubles(_flat(b)), out)
        return _rows(out, n, p)

    def add(self, a, b, scale: float = 1.0) -> list[list[float]]:
        n, m = len(a), len(a[0])
        out = _doubles([], n * m)
        self.lib.linalg_add(n, m, _doubles(_flat(a)), _doubles(_flat(b)), scale, out)
        return _rows(out, n, m)

    def max_abs(self, a) -> float:
        return self.lib.linalg_max_abs(len(a), len(a[0]) if a else 0, _doubles(_flat(a)))

    def max_abs_complex(self, a) -> float:
        out = ctypes.c_double()
        self._call("linalg_max_abs_complex", len(a), len(a[0]), _complexes(_flat(a)), ctypes.byref(out))
        return out.value

    def _solve(self, name, pack, kind, a, b):
        vector = len(b) > 0 and not isinstance(b[0], (list, tuple))
        rhs = [[x] for x in b] if vector else b
        n, m = len(a), len(rhs[0])
        x = pack([], n * m)
        self._call(name, n, m, pack(_flat(a)), pack(_flat(rhs)), x)
        return [row[0] for row in _rows(x, n, m, kind)] if vector else _rows(x, n, m, kind)

    def solve(self, a, b) -> list:
        """solve of floats: a and b real."""
        return self._solve("linalg_solve", _doubles, float, a, b)

    def solve_complex(self, a, b) -> list:
        """solve of a complex a, b complex or real."""
        return self._solve("linalg_solve_complex", _complexes, complex, a, b)

    def inv(self, a) -> list[list[float]]:
        out = _doubles([], len(a) ** 2)
        self._call("linalg_inv", len(a), _doubles(_flat(a)), out)
        return _rows(out, len(a), len(a))

    def inv_complex(self, a) -> list[list[complex]]:
        out = _complexes([], len(a) ** 2)
        self._call("linalg_inv_complex", len(a), _complexes(_flat(a)), out)
        return _rows(out, len(a), len(a), complex)

    def _two(self, name: str, a) -> tuple[list, list]:
        n = len(a)
        t, z = _complexes([], n * n), _complexes([], n * n)
        self._call(name, n, _complexes(_flat(a)), t, z)
        return _rows(t, n, n, complex), _rows(z, n, n, complex)

    def hessenberg(self, a) -> tuple[list, list]:
        return self._two("linalg_hessenberg", a)

    def schur(self, a) -> tuple[list, list]:
        return self._two("linalg_schur", a)

    def eig(self, a) -> tuple[list, list]:
        n = len(a)
        lam, v = _complexes([], n), _complexes([], n * n)
        self._call("linalg_eig", n, _complexes(_flat(a)), lam, v)
        return _vector(lam, n, complex), _rows(v, n, n, complex)

    def eigvals(self, a) -> list[complex]:
        n = len(a)
        lam = _complexes([], n)
        self._call("linalg_eigvals", n, _complexes(_flat(a)), lam)
        return _vector(lam, n, complex)

    def eigvalsh(self, a) -> list[float]:
        n = len(a)
        out = _doubles([], n)
        self._call("linalg_eigvalsh", n, _doubles(_flat(a)), out)
        return _vector(out, n)

    # ---- lq
    def matrices(self, w) -> tuple[list, list]:
        """LqWeights.matrices() of the weights w (an lq.LqWeights or four floats)."""
        q, r = _doubles([], 16), _doubles([], 4)
        self.lib.LqWeights_matrices(ctypes.byref(weights(w)), q, r)
        return _rows(q, 4, 4), _rows(r, 2, 2)

    def gains(self, w) -> tuple[list, list]:
        """LqWeights.gains()."""
        kp, km = _doubles([], 8), _doubles([], 8)
        self._call("LqWeights_gains", ctypes.byref(weights(w)), kp, km)
        return _rows(kp, 2, 4), _rows(km, 2, 4)

    def balance(self, Q, g) -> float:
        s = ctypes.c_double()
        self._call("lq_balance", len(Q), _doubles(_flat(Q)), _doubles(_flat(g)), ctypes.byref(s))
        return s.value

    def care(self, a, b, Q, R) -> list[list[float]]:
        n, m = len(a), len(b[0])
        P = _doubles([], n * n)
        args = (_doubles(_flat(x)) for x in (a, b, Q, R))
        self._call("lq_care", n, m, *args, P)
        return _rows(P, n, n)

    def lq_gains(self, Q, R) -> tuple[list, list]:
        kp, km = _doubles([], 8), _doubles([], 8)
        self._call("lq_gains", _doubles(_flat(Q)), _doubles(_flat(R)), kp, km)
        return _rows(kp, 2, 4), _rows(km, 2, 4)

    def closed_loop(self, k) -> list[list[float]]:
        out = _doubles([], 16)
        self.lib.lq_closed_loop(_doubles(_flat(k)), out)
        return _rows(out, 4, 4)

    def closed_loop_poles(self, k_plus, k_minus) -> tuple[list, list]:
        plus, minus = _complexes([], 4), _complexes([], 4)
        self._call("lq_closed_loop_poles", _doubles(_flat(k_plus)), _doubles(_flat(k_minus)), plus, minus)
        return _vector(plus, 4, complex), _vector(minus, 4, complex)

    def residual(self, a, g, Q, P) -> list[list[float]]:
        n = len(a)
        out = _doubles([], n * n)
        self.lib.h_residual(n, *(_doubles(_flat(x)) for x in (a, g, Q, P)), out)
        return _rows(out, n, n)

    def lyapunov(self, m, w) -> list[list[float]]:
        n = len(m)
        out = _doubles([], n * n)
        self._call("h_lyapunov", n, _doubles(_flat(m)), _doubles(_flat(w)), out)
        return _rows(out, n, n)


def weights(w) -> LqWeights:
    """The C LqWeights of an lq.LqWeights or of four floats."""
    values = (w.q_ball, w.q_board, w.q_psi, w.r_mu) if hasattr(w, "q_ball") else tuple(w)
    return LqWeights(*values)


# ---- the comparisons --------------------------------------------------------------------------


def bits_of(x: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def outcome(f: Callable, *args):
    """('ok', value) of f(*args), or the exception's kind ('ValueError' or 'ArithmeticError', the
    kinds the C reports) and str()."""
    try:
        return "ok", f(*args)
    except ValueError as exc:
        return "ValueError", str(exc)
    except ArithmeticError as exc:  # OverflowError and ZeroDivisionError too
        return "ArithmeticError", str(exc)


def difference(python, c, where: str = "") -> str | None:
    """Where the Python value and the C value differ (None when they are the same): sequences entry
    by entry, then the type (float or complex), then the bits of each part (any NaN alike)."""
    if isinstance(python, (list, tuple)):
        if not isinstance(c, (list, tuple)) or len(python) != len(c):
            return f"{where}: Python {python!r}, C {c!r}"
        for k, (p, q) in enumerate(zip(python, c)):
            found = difference(p, q, f"{where}[{k}]")
            if found:
                return found
        return None
    if type(python) is not type(c):
        return f"{where}: Python {type(python).__name__} {python!r}, C {type(c).__name__} {c!r}"
    parts = [(python.real, c.real), (python.imag, c.imag)] if isinstance(python, complex) else [(python, c)]
    for p, q in parts:
        if bits_of(p) != bits_of(q) and not (math.isnan(p) and math.isnan(q)):
            return f"{where}: Python {python!r}, C {c!r}"
    return None


def differences(python: Callable, c: Callable, cases: Iterable[tuple], limit: int = 5) -> list[str]:
    """What differs between python(*case) and c(*case) over the cases (outcomes: values or
    exceptions), the first `limit` named; empty when every case is the same."""
    found, count = [], 0
    for case in cases:
        count += 1
        want, got = outcome(python, *case), outcome(c, *case)
        if want[0] != got[0] or (want[0] != "ok" and want[1] != got[1]):
            found.append(f"{python.__name__}{case!r}: Python {want}, C {got}")
        elif want[0] == "ok":
            where = difference(want[1], got[1])
            if where:
                found.append(f"{python.__name__}{case!r}{where}")
    return found[:limit] + ([f"... {len(found)} in all of {count}"] if len(found) > limit else [])
