/* compat.h: the C model computes and prints floats exactly as CPython 3.11, 3.12 and 3.13 do.
 *
 * Each function below names the CPython function it mirrors (file and function in CPython's
 * sources). Where the three versions differ, the comment says how. The arithmetic operators + - *
 * of C doubles are already Python's (IEEE 754 binary64, round-half-even, no fusing: the C model is
 * compiled with -ffp-contract=off and -fno-builtin, see ballplate/fmu/toolchain.py); what Python
 * does beyond them is here: its special cases, its exceptions, and its libm calls, made the way
 * CPython makes them (so the same C library computes the same bits).
 *
 * Errors: where Python raises, the function takes a `py_err *err` and records the exception Python
 * would raise (type and message, as str(exception) reads) unless one is recorded already: the
 * first error of a sequence of operations is kept, as Python stops at the first. `err` may be
 * NULL. The value returned on an error is the one CPython's C code computed before raising (an
 * infinity, a NaN, 0...); the C model must not go on with it as if Python had.
 *
 * NaNs: the functions return CPython's NaN bits (Py_NAN, 0x7ff8000000000000, where CPython
 * returns it), with two exceptions that no C code can rule out: where two NaNs meet in a + or a *,
 * x86 returns the first operand's, and compilers order the operands of these commutative operations
 * as they like (gcc compiled CPython, clang compat.c); and a signaling NaN (which no arithmetic
 * makes, only a host's raw bits) comes out quiet from Python's x - 0.0 or x * 1.0 but may come out
 * signaling where the compiler dropped the operation. A NaN is a NaN either way.
 *
 * Formatting: the functions write into a caller's buffer `buf` of `n` bytes and return the length
 * of the whole text (without the NUL), as snprintf does: at most n - 1 bytes and a NUL are written
 * (nothing when n == 0), so a return >= n means the text was cut. No allocation, no global state,
 * no locale: every function is thread-safe.
 */
#ifndef BALLPLATE_COMPAT_H
#define BALLPLATE_COMPAT_H

#include <stddef.h>
#include <stdint.h>

/* ---- Python's exceptions ---------------------------------------------------------------- */

typedef enum {
    PY_OK = 0,
    PY_VALUE_ERROR,
    PY_OVERFLOW_ERROR,
    PY_ZERO_DIVISION_ERROR,
    PY_COMPLEX_RESULT, /* float ** float of a negative base and a non-integer exponent: Python
                          returns a complex number, which the C model does not compute */
    PY_INT_RANGE       /* an int result outside int64: Python returns a bigger int (no exception) */
} py_exc;

typedef struct {
    py_exc type;
    const char *message; /* str() of Python's exception, e.g. "math domain error"; static text */
} py_err;

/* The Python name of an exception type ("ValueError", ...); "" for PY_OK. */
const char *py_exc_name(py_exc type);

/* ---- float operations (Objects/floatobject.c) ------------------------------------------- */

/* x / y: float_div. ZeroDivisionError "float division by zero" (y == 0). */
double py_div(double x, double y, py_err *err);

/* x ** y for floats (and float ** int, the int made a float): float_pow's special cases, then
 * libm pow with _Py_ADJUST_ERANGE1. ZeroDivisionError "0.0 cannot be raised to a negative power";
 * OverflowError "(34, 'Numerical result out of range')" (the errno text of glibc); PY_COMPLEX_RESULT
 * for a negative x and a non-integer y. */
double py_pow(double x, double y, py_err *err);

/* round(x) of a float: float___round___impl with ndigits None (round half to even), as an int:
 * OverflowError "cannot convert float infinity to integer", ValueError "cannot convert float NaN to
 * integer" (PyLong_FromDouble); PY_INT_RANGE outside int64 (returns INT64_MIN or INT64_MAX). */
int64_t py_round(double x, py_err *err);

/* min(a, b) and max(a, b) of two floats: Python/bltinmodule.c min_max keeps the first argument
 * unless the second compares less (greater): min(0.0, -0.0) is 0.0, min(nan, 1.0) is nan and
 * min(1.0, nan) is 1.0 (unlike C's fmin). */
static inline double py_min(double a, double b) { return b < a ? b : a; }
static inline double py_max(double a, double b) { return b > a ? b : a; }

/* ---- the math module (Modules/mathmodule.c) ---------------------------------------------- */

/* math.sqrt, math.exp, math.expm1, math.cos, math.sin: FUNC1 (math_1_to_whatever) around libm:
 * ValueError "math domain error" for a NaN from a non-NaN (sqrt(-1), cos(inf)); an infinity from a
 * finite x is OverflowError "math range error" for exp and expm1 (can_overflow), ValueError else. */
double py_sqrt(double x, py_err *err);
double py_exp(double x, py_err *err);
double py_expm1(double x, py_err *err);
double py_cos(double x, py_err *err);
double py_sin(double x, py_err *err);
/* c, s = math.cos(x), math.sin(x): the same bits and errors, in one libm call where it can */
void py_cos_sin(double x, double *c, double *s, py_err *err);

/* math.log(x) of a float: loghelper -> math_1(m_log, can_overflow 0): ValueError "math domain
 * error" for x <= 0 and -inf. */
double py_log(double x, py_err *err);

/* math.atan2(y, x): m_atan2's special cases (NaN in: Py_NAN out; the infinities and zeros C99 asks
 * for), then libm atan2; math_2 never raises for it. */
double py_atan2(double y, double x);

/* math.remainder(x, y): m_remainder (CPython's own, exact: fmod and a halfway rule), through
 * math_2: ValueError "math domain error" for y == 0 or an infinite x. */
double py_remainder(double x, double y, py_err *err);

/* math.fmod(x, y): math_fmod_impl: x for an infinite y and a finite x, else libm fmod; ValueError
 * "math domain error" for y == 0 or an infinite x. */
double py_fmod(double x, double y, py_err *err);

/* math.copysign(x, y) (math_2 around libm copysign: never raises) and abs(x) of a float. */
double py_copysign(double x, double y);
double py_fabs(double x);

/* math.degrees(x) = x * (180.0 / pi) and math.radians(x) = x * (pi / 180.0): math_degrees_impl,
 * math_radians_impl (one multiplication by a constant rounded once). */
double py_degrees(double x);
double py_radians(double x);

/* math.hypot(x, y): vector_norm of two coordinates (not libm's hypot). 3.12 changed it: 3.11
 * squares with a Veltkamp-Dekker split and three compensation terms, 3.12 and 3.13 with fma() and
 * two. Where the larger magnitude is 2**-1024 or more their results were the same for 100 million
 * random pairs (measured, not proven); below (subnormals) 3.11 divides by the larger and takes a
 * plain square root, where 3.12 and 3.13 scale up by 1/DBL_MIN and keep the accurate path: they
 * differ for about 1 in 200 pairs of random subnormals. 3.12 and 3.13 are the same.
 * py_hypot is the 3.12 and 3.13 algorithm, or 3.11's when compiled with -DPYCOMPAT_HYPOT_311;
 * both are always there by name. math.hypot never raises (an overflow gives inf). */
double py_hypot(double x, double y);
double py_hypot_311(double x, double y);
double py_hypot_312(double x, double y);

/* math.hypot(*x) of n coordinates (n <= PY_HYPOT_MAX; NaN for more): the same vector_norm of each
 * version (math.hypot() is 0.0, math.hypot(x) abs(x)). */
#define PY_HYPOT_MAX 8
double py_hypot_n(size_t n, const double *x);
double py_hypot_n_311(size_t n, const double *x);
double py_hypot_n_312(size_t n, const double *x);

/* math.ceil(x), math.floor(x) of a float: libm ceil / floor, then PyLong_FromDouble (an int):
 * OverflowError "cannot convert float infinity to integer", ValueError "cannot convert float NaN
 * to integer". Python's int has no bound; here PY_INT_RANGE records a result outside int64
 * (returned as INT64_MIN or INT64_MAX). Results below 2**53 in magnitude are exact as doubles. */
int64_t py_ceil(double x, py_err *err);
int64_t py_floor(double x, py_err *err);

/* ---- complex numbers (Objects/complexobject.c, Modules/cmathmodule.c) -------------------- */

/* Python's complex: two doubles, with CPython's own arithmetic (not C99's _Complex, whose
 * multiplication and division recover infinities and may fuse). */
typedef struct {
    double re, im;
} pycomplex;

/* The arithmetic below is inline (a prediction does millions of these); its bits are those of the
 * functions it names, as -ffp-contract=off keeps every product rounded. */

static inline pycomplex c_make(double re, double im) /* complex(re, im) */
{
    pycomplex r = {re, im};
    return r;
}

/* complex(x) of a float, and the operand a float becomes in 3.11-3.13 when mixed with a complex
 * (complexobject.c TO_COMPLEX): (x, 0.0). So x * z is c_prod(c_real(x), z), whose imaginary part is
 * x*z.im + 0.0*z.re: -0.0 * complex(1, 1) is (-0.0+0j) and 2.0 * complex(-0.0, -0.0) is -0j (real
 * +0.0); x + z has imaginary part 0.0 + z.im, +0.0 for z.im == -0.0. (3.14 mixes without making x
 * complex, and its signed zeros differ: not mirrored.) */
static inline pycomplex c_real(double x) { return c_make(x, 0.0); }

/* a + b, a - b, -a (_Py_c_sum, _Py_c_diff, _Py_c_neg) and a.conjugate() */
static inline pycomplex c_sum(pycomplex a, pycomplex b) { return c_make(a.re + b.re, a.im + b.im); }
static inline pycomplex c_diff(pycomplex a, pycomplex b) { return c_make(a.re - b.re, a.im - b.im); }
static inline pycomplex c_neg(pycomplex a) { return c_make(-a.re, -a.im); }
static inline pycomplex c_conj(pycomplex a) { return c_make(a.re, -a.im); }

/* a * b: _Py_c_prod (3.11-3.13: no recovery of infinities from nan+nanj; 3.14 added it) */
static inline pycomplex c_prod(pycomplex a, pycomplex b)
{
    return c_make(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re);
}

/* a / b: _Py_c_quot (Smith's algorithm; 3.11-3.13 without the recovery of infinities and zeros
 * that 3.14 added): ZeroDivisionError "complex division by zero" for b == 0 (complex_div). */
pycomplex c_quot(pycomplex a, pycomplex b, py_err *err);

/* float and complex mixed, as 3.11-3.13 do it (see c_real): x + z, x - z, z - x, x * z (also z * x:
 * c_prod is commutative to the bit), x / z, z / x. */
static inline pycomplex c_rsum(double x, pycomplex z) { return c_sum(c_real(x), z); }
static inline pycomplex c_rdiff(double x, pycomplex z) { return c_diff(c_real(x), z); }
static inline pycomplex c_diffr(pycomplex z, double x) { return c_diff(z, c_real(x)); }
static inline pycomplex c_rprod(double x, pycomplex z) { return c_prod(c_real(x), z); }
pycomplex c_rquot(double x, pycomplex z, py_err *err);
pycomplex c_quotr(pycomplex z, double x, py_err *err);

/* abs(z): _Py_c_abs (an infinite part gives inf even with a NaN; else libm hypot, which is not
 * math.hypot): OverflowError "absolute value too large" (complex_abs). */
double c_abs(pycomplex z, py_err *err);

/* cmath.exp(z): cmath_exp_impl: exp(re)*cos(im), exp(re)*sin(im); above log(DBL_MAX/4) as
 * exp(re-1)*cos(im)*e; C99 Annex G's special values for non-finite parts. OverflowError "math
 * range error" when a part overflows, ValueError "math domain error" for an infinite imaginary
 * part with a finite or +inf real part. */
pycomplex c_exp(pycomplex z, py_err *err);

/* cmath.sqrt(z): cmath_sqrt_impl (scaled by 1/8, subnormals scaled up by 2**53; C99's special
 * values). Never raises. */
pycomplex c_sqrt(pycomplex z);

/* ---- formatting (Python/pystrtod.c, Python/dtoa.c, Python/formatter_unicode.c) ----------- */

/* repr(x) and str(x) of a float (float_repr: PyOS_double_to_string(x, 'r', 0, Py_DTSF_ADD_DOT_0)):
 * the shortest digits that read back as x (_Py_dg_dtoa mode 0, nearest and round-half-even where
 * Gay's dtoa is), exponent notation below 1e-4 and from 1e16 on, '.0' for integers; "inf", "-inf",
 * and "nan" for every NaN (its sign and payload ignored). */
int py_repr(double x, char *buf, size_t n);

/* format(x, spec) of a float, f"{x:spec}" (format_float_internal): spec is
 * [[fill]align][sign][z][#][0][width][.precision][type] with type one of e E f F g G % or none;
 * fill is one ASCII character. 'g' is Python's, not C's %g: "nan" for every NaN ("+nan" with the
 * '+' sign), "-0" for -0.0 (0 with 'z'), "inf"; no type with a precision is 'g' that keeps a '.0'
 * and switches to exponent notation one digit sooner; no type, no precision is repr. Returns -1
 * (writes "") for a spec Python refuses and for what is not supported here: the 'n' type (locale),
 * the ',' and '_' separators, a width or precision over 100000. */
int py_format(double x, const char *spec, char *buf, size_t n);

/* repr(i) and str(i) of an int (long_to_decimal_string). */
int py_repr_int64(int64_t v, char *buf, size_t n);

/* repr() of a tuple of floats (tuplerepr): "()", "(x,)", "(x, y, z)". */
int py_repr_tuple(const double *v, size_t count, char *buf, size_t n);

#endif /* BALLPLATE_COMPAT_H */
