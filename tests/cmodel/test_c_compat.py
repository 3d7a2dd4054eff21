"""cmodel/compat.c computes and prints floats as the running Python does, bit for bit: each of its
operations against Python's on seeded random inputs of several magnitudes and on the special values
(zeros of both signs, infinities, NaNs, subnormals, the ends of the float range), the exception
Python raises (type and message) included. compat.c is compiled once, with the tests' bulk harness
(tests/cmodel/compat_harness.c) and default visibility, by the native FMUs' toolchain; the
comparisons are in tests/helpers/compat_cases.py, which other Pythons run as a script."""

import ctypes
import math
import random
import sys

import pytest

from ballplate.fmu import toolchain
from helpers import compat_cases as cases

SEED = 20260611
ALL_KINDS = ("unit", "moderate", "wide", "bits", "subnormal", "integer", "half", "big")


@pytest.fixture(scope="module")
def compiled(tmp_path_factory, c_toolchain):
    """compat.c and the harness as one shared library (warnings are errors)."""
    tc = c_toolchain
    out = tmp_path_factory.mktemp("compat") / "compat_test.so"
    sources = [toolchain.CMODEL / "compat.c", cases.HARNESS]
    return toolchain.compile_c(
        sources, out, include_dirs=[toolchain.CMODEL], visibility_hidden=False, warnings_as_errors=True, toolchain=tc
    )


@pytest.fixture(scope="module")
def lib(compiled):
    return cases.Compat(compiled)


def rng(salt: str) -> random.Random:
    return random.Random(f"{SEED}-{salt}")


# ---- the math module and float operations --------------------------------------------------------

# inputs for each one-argument function beyond the common mix: where it changes behaviour
DOMAINS = {
    "exp": lambda r: [r.uniform(-760.0, 760.0) for _ in range(20000)],
    "expm1": lambda r: [r.uniform(-50.0, 720.0) for _ in range(20000)] + [r.uniform(-1e-8, 1e-8) for _ in range(5000)],
    "log": lambda r: [abs(x) for x in cases.sample(r, 20000, ALL_KINDS)],
    "cos": lambda r: [r.uniform(-1e6, 1e6) for _ in range(10000)],
    "sin": lambda r: [r.uniform(-1e6, 1e6) for _ in range(10000)],
}


@pytest.mark.parametrize("name", list(cases.UNARY))
def test_one_argument_math_function_is_pythons(lib, name):
    r = rng(name)
    xs = cases.sample(r, 60000, ALL_KINDS) + DOMAINS.get(name, lambda r: [])(r) + cases.SPECIALS
    assert cases.check_unary(lib, name, xs) == []


def test_pow_is_float_pow(lib):
    r = rng("pow")
    xs = cases.sample(r, 40000, ALL_KINDS) + [-abs(x) for x in cases.sample(r, 20000, ("moderate", "big"))]
    ys = cases.sample(r, 20000, ("integer", "half", "moderate")) + [float(r.randint(-400, 400)) for _ in range(20000)]
    ys += [r.uniform(-1100.0, 1100.0) for _ in range(20000)]
    sx, sy = cases.special_pairs()
    assert cases.check_binary(lib, "pow", xs + sx, ys + sy) == []


def test_x_squared_is_glibcs_pow_not_a_product(lib):
    # glibc's pow(x, 2.0) is not x*x for about 1 in 1200 x: a compiler that made the call a
    # product (clang does without -fno-builtin) would differ here
    r = rng("square")
    xs = [r.uniform(-10.0, 10.0) for _ in range(40000)]
    assert any(x**2 != x * x for x in xs)
    assert cases.check_binary(lib, "pow", xs, [2.0] * len(xs)) == []


def test_atan2_is_math_atan2(lib):
    r = rng("atan2")
    xs, ys = cases.sample(r, 100000, ALL_KINDS), cases.sample(r, 100000, ALL_KINDS)
    sx, sy = cases.special_pairs()
    assert cases.check_binary(lib, "atan2", ys + sy, xs + sx) == []


def test_remainder_is_math_remainder_halfway_cases_too(lib):
    r = rng("remainder")
    xs, ys = cases.sample(r, 80000, ALL_KINDS), cases.sample(r, 80000, ALL_KINDS)
    halves_y = [r.choice([1.0, 0.5, 2.0 * math.pi, 3.0]) for _ in range(20000)]
    halves_x = [(r.randint(-(10**6), 10**6) + 0.5) * y for y in halves_y]  # exactly halfway: n even or odd
    sx, sy = cases.special_pairs()
    assert cases.check_binary(lib, "remainder", xs + halves_x + sx, ys + halves_y + sy) == []


@pytest.mark.parametrize("name", ["div", "fmod", "copysign", "min", "max"])
def test_two_argument_operation_is_pythons(lib, name):
    r = rng(name)
    xs, ys = cases.sample(r, 60000, ALL_KINDS), cases.sample(r, 60000, ALL_KINDS)
    sx, sy = cases.special_pairs()
    assert cases.check_binary(lib, name, xs + sx, ys + sy) == []


def hypot_inputs(r: random.Random) -> tuple[list[float], list[float]]:
    """Pairs of several magnitudes, pairs of close magnitudes, and subnormal pairs."""
    xs, ys = cases.sample(r, 60000, ALL_KINDS), cases.sample(r, 60000, ALL_KINDS)
    close = [2.0 ** r.uniform(-60, 60) for _ in range(20000)]
    xs += close + cases.sample(r, 20000, ("subnormal",))
    ys += [x * r.uniform(0.5, 2.0) for x in close] + cases.sample(r, 20000, ("subnormal",))
    sx, sy = cases.special_pairs()
    return xs + sx, ys + sy


def test_hypot_is_this_pythons_vector_norm(lib):
    # 3.11's and 3.12's algorithms differ for subnormal pairs: each is checked in its Python
    xs, ys = hypot_inputs(rng("hypot"))
    assert cases.check_binary(lib, cases.HYPOT_OF_THIS_PYTHON, xs, ys) == []


def same_bits(a: list[float], b: list[float]) -> bool:
    return [cases.bits_of(v) for v in a] == [cases.bits_of(v) for v in b]


def test_hypot_is_the_3_12_algorithm_by_default(lib):
    xs, ys = hypot_inputs(rng("hypot default"))
    assert same_bits(lib.binary("hypot", xs, ys)[0], lib.binary("hypot_312", xs, ys)[0])


def test_hypot_is_the_3_11_algorithm_when_compiled_for_3_11(compiled, tmp_path):
    sources = [toolchain.CMODEL / "compat.c", cases.HARNESS]
    out = toolchain.compile_c(
        sources,
        tmp_path / "compat_311.so",
        defines=["PYCOMPAT_HYPOT_311"],
        include_dirs=[toolchain.CMODEL],
        visibility_hidden=False,
        warnings_as_errors=True,
    )
    lib311 = cases.Compat(out)
    xs, ys = hypot_inputs(rng("hypot 3.11"))
    assert same_bits(lib311.binary("hypot", xs, ys)[0], lib311.binary("hypot_311", xs, ys)[0])


def test_hypots_of_3_11_and_3_12_differ_only_for_subnormal_pairs(lib):
    r = rng("hypot versions")
    xs, ys = cases.sample(r, 200000, ("unit", "moderate", "wide", "big")), cases.sample(r, 200000, ("wide", "unit"))
    sub_x, sub_y = cases.sample(r, 20000, ("subnormal",)), cases.sample(r, 20000, ("subnormal",))
    assert lib.binary("hypot_311", xs, ys)[0] == lib.binary("hypot_312", xs, ys)[0]
    assert lib.binary("hypot_311", sub_x, sub_y)[0] != lib.binary("hypot_312", sub_x, sub_y)[0]


@pytest.mark.parametrize("name", list(cases.TO_INT))
def test_ceil_floor_and_round_give_pythons_int(lib, name):
    r = rng(name)
    xs = cases.sample(r, 60000, ALL_KINDS) + [r.randint(-(10**15), 10**15) + 0.5 for _ in range(10000)]
    xs += [2.0**63, -(2.0**63), 2.0**63 - 1024.0, 1e300]  # just outside int64 (PY_INT_RANGE), and inside
    assert cases.check_to_int(lib, name, xs + cases.SPECIALS) == []


# ---- complex numbers -----------------------------------------------------------------------------


def complex_inputs(r: random.Random, n: int) -> tuple[list[complex], list[complex]]:
    """Random pairs of complex numbers (parts of several magnitudes, signed zeros, infinities and
    NaNs), then every complex of two SPECIALS against a random partner."""
    parts = ALL_KINDS + ("unit",)
    zs = [complex(a, b) for a, b in zip(cases.sample(r, n, parts), cases.sample(r, n, parts[::-1]))]
    grid = [complex(a, b) for a in cases.SPECIALS for b in cases.SPECIALS]
    zs += grid
    ws = [complex(a, b) for a, b in zip(cases.sample(r, len(zs), parts), cases.sample(r, len(zs), parts))]
    return zs, ws[len(grid) :] + ws[: len(grid)]


@pytest.mark.parametrize("name", list(cases.COMPLEX))
def test_complex_operation_is_pythons(lib, name):
    zs, ws = complex_inputs(rng(f"complex {name}"), 30000)
    assert cases.check_complex(lib, name, zs, ws) == []


def test_cmath_exp_takes_its_overflow_branch_where_python_does(lib):
    r = rng("cexp threshold")
    edge = math.log(sys.float_info.max / 4.0)  # CM_LOG_LARGE_DOUBLE
    res, up, down = [edge], edge, edge
    for _ in range(8):
        up, down = math.nextafter(up, math.inf), math.nextafter(down, -math.inf)
        res += [up, down]
    zs = [complex(x, r.uniform(-4.0, 4.0)) for x in res for _ in range(50)]
    zs += [complex(r.uniform(700.0, 712.0), r.uniform(-4.0, 4.0)) for _ in range(5000)]
    assert cases.check_complex(lib, "exp", zs, zs) == []


def test_a_float_mixed_with_a_complex_is_made_complex_first(lib):
    # 3.11-3.13: -0.0 * (1+1j) is c_prod((-0.0, 0.0), (1, 1)), imaginary part +0.0, not -0.0
    zs = [complex(1.0, 1.0), complex(-0.0, -0.0), complex(1.0, -0.0)]
    got, codes, _ = lib.complex("rprod", zs, [complex(-0.0, 0.0), complex(2.0, 0.0), complex(3.0, 0.0)])
    assert [(math.copysign(1, z.real), math.copysign(1, z.imag)) for z in got] == [(-1, 1), (1, -1), (1, 1)]
    assert [cases.bits_of(z.imag) for z in got] == [
        cases.bits_of(z.imag) for z in (-0.0 * zs[0], 2.0 * zs[1], 3.0 * zs[2])
    ]


# ---- formatting ------------------------------------------------------------------------------------


def test_repr_is_pythons(lib):
    xs = cases.sample(rng("repr"), 150000, ALL_KINDS)
    assert cases.check_texts(lib, xs, None) == []


def test_repr_of_special_values_and_boundaries(lib):
    powers = [2.0**k for k in range(-1074, 1024)] + [10.0**k for k in range(-323, 309)]
    near = [math.nextafter(x, d) for x in powers for d in (0.0, math.inf)]
    edges = [1e16, math.nextafter(1e16, 0.0), 1e-4, math.nextafter(1e-4, 0.0), 9007199254740993.0, 1e22, 1e23]
    xs = cases.SPECIALS + powers + near + edges + [-x for x in powers + edges]
    assert cases.check_texts(lib, xs, None) == []


# the model's message formats first, then the rest of what the spec grammar does for a float
FORMATS = [".3g", ".4g", ".6g", ".9g", "g", ".0e", ".2f", ".1f", ""]
FORMATS += [".17g", ".0g", "e", ".3e", "E", "G", ".12G", ".1", ".3", ".16", "f", ".0f", "F", "%", ".1%", "#g", "#.3g"]
FORMATS += ["#.0f", "#.0e", "#", "+.3g", " .3g", "-g", "z.1f", "z.3g", "z", "+z.2e", ".40f", ".30e", ".25g"]


@pytest.mark.parametrize("spec", FORMATS)
def test_format_is_pythons(lib, spec):
    r = rng(f"format {spec}")
    fixed = spec.endswith(("f", "F", "%"))  # up to 309 digits before the point: fewer inputs
    xs = cases.sample(r, 8000 if fixed else 40000, ALL_KINDS)
    xs += [r.uniform(-1e3, 1e3) for _ in range(20000)] + cases.SPECIALS
    assert cases.check_texts(lib, xs, spec) == []


@pytest.mark.parametrize("spec", [".1100f", ".800e", ".766e", ".780g", "#.780g", ".1000%", "1500.3f", "<1500"])
def test_format_gives_every_digit_of_the_longest_floats(lib, spec):
    # (2**53 - 1) * 2**-1074 has 767 significant digits, the most a float has
    xs = [5e-324, (2**53 - 1) * 5e-324, sys.float_info.min, sys.float_info.max, 1e-320, 0.1, 1 / 3]
    assert cases.check_texts(lib, xs + [-x for x in xs], spec) == []


def test_format_rounds_exact_halves_to_even_as_python_does(lib):
    found = []
    for x, spec in cases.halfway_cases(rng("halfway"), 30000):
        neighbours = [x, math.nextafter(x, -math.inf), math.nextafter(x, math.inf)]
        found += cases.check_texts(lib, neighbours, spec)
    assert found == []


@pytest.mark.parametrize(
    "spec", ["10", "<10", ">10.3f", "^11.2e", "=+12.4g", "*^15", "0>9.1f", "010.2f", "+010.3e", "-08", " 07g", "x<3"]
)
def test_format_width_fill_and_alignment_are_pythons(lib, spec):
    xs = [0.0, -0.0, 1.5, -1.5, 123456.789, -1e-7, math.inf, -math.inf, math.nan, 1e300, -2.5e-310]
    assert cases.check_texts(lib, xs, spec) == []


@pytest.mark.parametrize(
    "spec", ["n", ",", "_", ".2n", ",.2f", "_g", "d", "x", "s", ".", "10.", "gg", "1000001", ".1000001f"]
)
def test_format_refuses_what_python_refuses_or_is_not_supported(lib, spec):
    value, raw = lib.call_text("py_format", 1.5, spec.encode(), size=16)
    assert value == -1 and raw[0] == 0


def test_text_is_cut_at_the_end_of_the_buffer_and_never_past_it(lib):
    full = repr(-1.2345678901234567e-300)
    for size in range(len(full) + 3):
        buf = ctypes.create_string_buffer(b"\xaa" * (size + 8), size + 8)
        length = lib.lib.py_repr(-1.2345678901234567e-300, buf, size)
        assert length == len(full)
        if size == 0:
            assert buf.raw == b"\xaa" * 8
            continue
        kept = min(size - 1, len(full))
        assert buf.raw[:kept] == full.encode()[:kept] and buf.raw[kept] == 0
        assert buf.raw[kept + 1 :] == b"\xaa" * (size + 8 - kept - 1)


def test_int_repr_is_pythons(lib):
    r = rng("ints")
    values = [0, 1, -1, 2**63 - 1, -(2**63), 10**18, -(10**18)] + [r.randint(-(2**63), 2**63 - 1) for _ in range(2000)]
    assert [lib.call_text("py_repr_int64", v)[1].split(b"\0")[0].decode() for v in values] == [repr(v) for v in values]


@pytest.mark.parametrize("count", [0, 1, 2, 4])
def test_tuple_of_floats_repr_is_pythons(lib, count):
    values = [1.0, -0.0, math.nan, 1e-310][:count]
    array = (ctypes.c_double * 4)(*values)
    length, raw = lib.call_text("py_repr_tuple", array, count)
    assert raw[:length].decode() == repr(tuple(values))


# ---- errors ---------------------------------------------------------------------------------------


class PyErr(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("message", ctypes.c_char_p)]


def test_the_first_error_of_a_sequence_is_kept(lib):
    err = PyErr(0, None)
    for name, args in (("py_div", (1.0, 0.0)), ("py_log", (-1.0,)), ("py_exp", (1e6,))):
        fn = getattr(lib.lib, name)
        fn.restype, fn.argtypes = ctypes.c_double, [ctypes.c_double] * len(args) + [ctypes.POINTER(PyErr)]
        fn(*args, ctypes.byref(err))
    assert (err.type, err.message) == (cases.ZERO_DIVISION, b"float division by zero")
    assert lib.lib.py_exc_name(err.type) == b"ZeroDivisionError"


def test_no_error_leaves_the_record_alone_and_null_is_allowed(lib):
    fn = lib.lib.py_sqrt
    fn.restype, fn.argtypes = ctypes.c_double, [ctypes.c_double, ctypes.POINTER(PyErr)]
    err = PyErr(0, None)
    assert fn(4.0, ctypes.byref(err)) == 2.0 and (err.type, err.message) == (0, None)
    assert math.isnan(fn(-1.0, None))


# ---- what the library needs --------------------------------------------------------------------------


def test_the_library_needs_only_libc_and_libm_of_glibc_2_17(compiled):
    if not toolchain.find_toolchain().zig:
        pytest.skip(f"${toolchain.ENVIRONMENT_VARIABLE} names a system compiler: it links this machine's glibc")
    needs = toolchain.elf_needs(compiled)
    assert set(needs.needed) <= toolchain.ALLOWED_LIBRARIES and "libm.so.6" in needs.needed
    assert needs.glibc_versions() and max(needs.glibc_versions()) <= (2, 17)
    assert toolchain.audit(compiled) == []


def test_compat_has_no_writable_global_data(compiled, tmp_path):
    # no .data, .bss or thread-local sections: nothing to share between threads (or FMU instances)
    out = toolchain.compile_c([toolchain.CMODEL / "compat.c"], tmp_path / "alone.so", visibility_hidden=False)
    sections = toolchain.elf_sections(out)
    assert sections.get(".text", 0) > 10000
    assert {
        name: size for name, size in sections.items() if name in (".data", ".bss", ".tdata", ".tbss") and size
    } == {}


def hypot_n(lib, version: int, rows: list[list[float]], width: int) -> list[float]:
    out = (ctypes.c_double * len(rows))()
    flat = (ctypes.c_double * max(1, width * len(rows)))(*(x for row in rows for x in row))
    lib.lib.h_hypot_n.argtypes = [ctypes.c_int, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_void_p]
    lib.lib.h_hypot_n(version, len(rows), width, flat, out)
    return list(out)


@pytest.mark.parametrize("width", [0, 1, 2, 3, 4, 8])
def test_hypot_of_n_coordinates_is_this_pythons(lib, width):
    """math.hypot(*x) (ControllerParams' goal_is_rotation takes it of 4): random rows of each kind,
    rows of close magnitudes, subnormal rows and the special values in every place."""
    r = rng(f"hypot n {width}")
    rows = [cases.sample(r, width, ALL_KINDS) for _ in range(20000)]
    rows += [[2.0 ** r.uniform(-60, 60) * r.uniform(0.5, 2.0) for _ in range(width)] for _ in range(5000)]
    rows += [cases.sample(r, width, ("subnormal",)) for _ in range(5000)]
    specials = [0.0, -0.0, math.inf, -math.inf, math.nan, 5e-324, 1.7976931348623157e308, 1.0]
    rows += [[specials[(k + j) % len(specials)] for j in range(width)] for k in range(len(specials))]
    rows += [[s] + [1.0] * (width - 1) for s in specials] if width else []
    version = 1 if sys.version_info < (3, 12) else 2
    got = hypot_n(lib, version, rows, width)
    assert same_bits(got, [math.hypot(*row) for row in rows])
    assert same_bits(hypot_n(lib, 0, rows, width), hypot_n(lib, 2, rows, width))  # py_hypot_n is 3.12's by default
    if width == 2:
        assert same_bits(got, lib.binary(cases.HYPOT_OF_THIS_PYTHON, [a for a, _ in rows], [b for _, b in rows])[0])
