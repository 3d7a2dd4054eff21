/* compat.c: CPython's float and complex operations, math functions and float formatting, in C.
 * See compat.h: each function names what it mirrors. The CPython sources read for it are those of
 * 3.11 to 3.13 (Objects/floatobject.c, Objects/complexobject.c, Modules/mathmodule.c,
 * Modules/cmathmodule.c, Python/pystrtod.c, Python/dtoa.c, Python/formatter_unicode.c); this is a
 * rewrite of what they do, not a copy. Where the versions differ, compat.h says so. */
#define _GNU_SOURCE /* sincos (glibc) */
#include "compat.h"

#include <errno.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <string.h>

#define PY_MATH_PI 3.14159265358979323846 /* Include/pymath.h Py_MATH_PI */
#define PY_MATH_E 2.7182818284590452354   /* Py_MATH_E */
#define PY_NAN ((double)NAN)              /* Py_NAN: the positive quiet NaN 0x7ff8000000000000 */
/* cmathmodule.c CM_LOG_LARGE_DOUBLE, log(DBL_MAX / 4.), which CPython computes at each call: its value
 * (708.3964185322641); a threshold, so another libm's last bit would not matter */
#define CM_LOG_LARGE_DOUBLE 0x1.6232bdd7abcd2p+9

static const char MSG_DOMAIN[] = "math domain error";
static const char MSG_RANGE[] = "math range error";

/* Record the first error: what Python raises at the first failing operation. */
static void set_error(py_err *err, py_exc type, const char *message)
{
    if (err != NULL && err->type == PY_OK) {
        err->type = type;
        err->message = message;
    }
}

const char *py_exc_name(py_exc type)
{
    switch (type) {
    case PY_VALUE_ERROR: return "ValueError";
    case PY_OVERFLOW_ERROR: return "OverflowError";
    case PY_ZERO_DIVISION_ERROR: return "ZeroDivisionError";
    case PY_COMPLEX_RESULT: return "complex result";
    case PY_INT_RANGE: return "int outside int64";
    default: return "";
    }
}

/* ---- float operations ------------------------------------------------------------------- */

double py_div(double x, double y, py_err *err)
{
    if (y == 0.0) { /* floatobject.c float_div */
        set_error(err, PY_ZERO_DIVISION_ERROR, "float division by zero");
        return 0.0;
    }
    return x / y;
}

/* floatobject.c DOUBLE_IS_ODD_INTEGER */
static int is_odd_integer(double x) { return fmod(fabs(x), 2.0) == 1.0; }

/* float_pow's special cases before libm: sets *r and returns 1 when one applies. */
static int pow_special(double v, double w, double *r, py_err *err)
{
    if (w == 0.0) { *r = 1.0; return 1; }      /* v**0 is 1, even 0**0 and nan**0 */
    if (isnan(v)) { *r = v; return 1; }        /* nan**w = nan, unless w == 0 */
    if (isnan(w)) { *r = v == 1.0 ? 1.0 : w; return 1; } /* 1**nan = 1 */
    if (isinf(w)) {                            /* |v| < 1: 0 (inf if w < 0); |v| > 1: inf (0) */
        double av = fabs(v);
        *r = av == 1.0 ? 1.0 : ((w > 0.0) == (av > 1.0) ? fabs(w) : 0.0);
        return 1;
    }
    if (isinf(v)) {                            /* (+-inf)**w, signed for odd integer w */
        int odd = is_odd_integer(w);
        *r = w > 0.0 ? (odd ? v : fabs(v)) : (odd ? copysign(0.0, v) : 0.0);
        return 1;
    }
    if (v == 0.0) {                            /* 0**w: 0 for w > 0, an error for w < 0 */
        if (w < 0.0)
            set_error(err, PY_ZERO_DIVISION_ERROR, "0.0 cannot be raised to a negative power");
        *r = w < 0.0 ? 0.0 : (is_odd_integer(w) ? v : 0.0);
        return 1;
    }
    return 0;
}

double py_pow(double x, double y, py_err *err)
{
    double r;
    int negate = 0;
    if (pow_special(x, y, &r, err))
        return r;
    if (x < 0.0) {
        if (y != floor(y)) { /* a negative number to a fractional power: complex */
            set_error(err, PY_COMPLEX_RESULT, "negative base, fractional exponent: a complex result");
            return PY_NAN;
        }
        x = -x;
        negate = is_odd_integer(y);
    }
    if (x == 1.0) /* 1**w, and (-1)**w for integer w */
        return negate ? -1.0 : 1.0;
    int saved = errno;
    errno = 0;
    r = pow(x, y);
    int e = errno;
    errno = saved;
    if (e == 0 && (r == HUGE_VAL || r == -HUGE_VAL)) /* _Py_ADJUST_ERANGE1 */
        e = ERANGE;
    else if (e == ERANGE && r == 0.0)
        e = 0;
    if (negate)
        r = -r;
    if (e == ERANGE)
        set_error(err, PY_OVERFLOW_ERROR, "(34, 'Numerical result out of range')");
    else if (e != 0)
        set_error(err, PY_VALUE_ERROR, "(33, 'Numerical argument out of domain')");
    return r;
}

/* longobject.c PyLong_FromDouble, limited to int64 (a double of magnitude >= 2**63 does not fit). */
static int64_t to_int(double x, py_err *err)
{
    if (isinf(x)) {
        set_error(err, PY_OVERFLOW_ERROR, "cannot convert float infinity to integer");
        return x > 0 ? INT64_MAX : INT64_MIN;
    }
    if (isnan(x)) {
        set_error(err, PY_VALUE_ERROR, "cannot convert float NaN to integer");
        return 0;
    }
    if (x >= 9223372036854775808.0 || x < -9223372036854775808.0) {
        set_error(err, PY_INT_RANGE, "int outside int64");
        return x > 0 ? INT64_MAX : INT64_MIN;
    }
    return (int64_t)x;
}

int64_t py_round(double x, py_err *err)
{
    double rounded = round(x); /* float___round___impl, ndigits None */
    if (fabs(x - rounded) == 0.5)
        rounded = 2.0 * round(x / 2.0); /* halfway: to even */
    return to_int(rounded, err);
}


/* ---- the math module -------------------------------------------------------------------- */

/* mathmodule.c math_1_to_whatever and is_error: the error of r = f(x) with errno e. */
static double math_1(double x, double r, int e, int can_overflow, py_err *err)
{
    if (isnan(r) && !isnan(x))
        set_error(err, PY_VALUE_ERROR, MSG_DOMAIN); /* invalid argument */
    else if (isinf(r) && isfinite(x))
        set_error(err, can_overflow ? PY_OVERFLOW_ERROR : PY_VALUE_ERROR, can_overflow ? MSG_RANGE : MSG_DOMAIN);
    else if (isfinite(r) && e == EDOM)
        set_error(err, PY_VALUE_ERROR, MSG_DOMAIN);
    else if (isfinite(r) && e == ERANGE && fabs(r) >= 1.5) /* underflow is no error */
        set_error(err, PY_OVERFLOW_ERROR, MSG_RANGE);
    return r;
}

/* Call a libm function of one argument as math_1 does: errno cleared before, read after (and
 * given back its value, so that the C model sees no change of errno). */
static double call_1(double (*f)(double), double x, int can_overflow, py_err *err)
{
    int saved = errno;
    errno = 0;
    double r = f(x);
    int e = errno;
    errno = saved;
    return math_1(x, r, e, can_overflow, err);
}

double py_sqrt(double x, py_err *err) { return call_1(sqrt, x, 0, err); }
double py_exp(double x, py_err *err) { return call_1(exp, x, 1, err); }
double py_expm1(double x, py_err *err) { return call_1(expm1, x, 1, err); }
double py_cos(double x, py_err *err) { return call_1(cos, x, 0, err); }
double py_sin(double x, py_err *err) { return call_1(sin, x, 0, err); }

/* cos(x) and sin(x) of a finite x in one call where the C library has one that gives their bits
 * (glibc's sincos: checked against cos and sin over 2e7 arguments of every size, 2026-12-25). */
static void cos_sin(double x, double *c, double *s)
{
#ifdef __GLIBC__
    sincos(x, s, c);
#else
    *c = cos(x), *s = sin(x);
#endif
}

void py_cos_sin(double x, double *c, double *s, py_err *err)
{
    if (isfinite(x)) { /* no error, and errno untouched */
        cos_sin(x, c, s);
        return;
    }
    *c = py_cos(x, err);
    *s = py_sin(x, err);
}

/* mathmodule.c m_log: the special values without libm, log of a positive finite x. */
static double m_log(double x)
{
    if (isfinite(x))
        return x > 0.0 ? log(x) : (x == 0.0 ? -HUGE_VAL : PY_NAN);
    if (isnan(x) || x > 0.0)
        return x; /* log(nan) = nan, log(inf) = inf */
    return PY_NAN; /* log(-inf) */
}

double py_log(double x, py_err *err) { return call_1(m_log, x, 0, err); }

double py_atan2(double y, double x)
{
    if (isnan(x) || isnan(y)) /* mathmodule.c m_atan2 */
        return PY_NAN;
    if (isinf(y)) {
        if (isinf(x)) /* atan2(+-inf, +inf) = +-pi/4, atan2(+-inf, -inf) = +-3pi/4 */
            return copysign(copysign(1.0, x) == 1.0 ? 0.25 * PY_MATH_PI : 0.75 * PY_MATH_PI, y);
        return copysign(0.5 * PY_MATH_PI, y);
    }
    if (isinf(x) || y == 0.0) /* atan2(+-y, +inf) = atan2(+-0, +x) = +-0; -inf, -x: +-pi */
        return copysign(1.0, x) == 1.0 ? copysign(0.0, y) : copysign(PY_MATH_PI, y);
    int saved = errno;
    double r = atan2(y, x);
    errno = saved;
    return r;
}

/* mathmodule.c math_2: the error of a two-argument function's r (errno is never EDOM or an
 * overflow with a finite result for the functions here). */
static double math_2(double x, double y, double r, py_err *err)
{
    if (isnan(r) && !isnan(x) && !isnan(y))
        set_error(err, PY_VALUE_ERROR, MSG_DOMAIN);
    else if (isinf(r) && isfinite(x) && isfinite(y))
        set_error(err, PY_OVERFLOW_ERROR, MSG_RANGE);
    return r;
}

/* mathmodule.c m_remainder: x - n*y for the nearest multiple n*y, n even at a tie; exact. */
static double m_remainder(double x, double y)
{
    if (isfinite(x) && isfinite(y)) {
        if (y == 0.0)
            return PY_NAN;
        double absx = fabs(x), absy = fabs(y), m = fmod(absx, absy);
        double c = absy - m, r; /* m < absy/2 exactly when m < c (see CPython's comment) */
        if (m < c)
            r = m;
        else if (m > c)
            r = -c;
        else /* halfway: absx = n*absy + m; m for even n, -m for odd n */
            r = m - 2.0 * fmod(0.5 * (absx - m), absy);
        return copysign(1.0, x) * r;
    }
    if (isnan(x))
        return x;
    if (isnan(y))
        return y;
    if (isinf(x))
        return PY_NAN;
    return x; /* y infinite */
}

double py_remainder(double x, double y, py_err *err)
{
    int saved = errno;
    double r = m_remainder(x, y);
    errno = saved;
    return math_2(x, y, r, err);
}

double py_fmod(double x, double y, py_err *err)
{
    if (isinf(y) && isfinite(x)) /* mathmodule.c math_fmod_impl */
        return x;
    int saved = errno;
    double r = fmod(x, y);
    errno = saved;
    if (isnan(r) && !isnan(x) && !isnan(y))
        set_error(err, PY_VALUE_ERROR, MSG_DOMAIN);
    return r;
}

double py_copysign(double x, double y) { return copysign(x, y); }
double py_fabs(double x) { return fabs(x); }

/* mathmodule.c degToRad, radToDeg: constants of one correctly rounded division. */
static const double DEG_TO_RAD = PY_MATH_PI / 180.0;
static const double RAD_TO_DEG = 180.0 / PY_MATH_PI;

double py_degrees(double x) { return x * RAD_TO_DEG; }
double py_radians(double x) { return x * DEG_TO_RAD; }

/* math_hypot's arguments: the n magnitudes into v, the larger (NaN never larger), whether a NaN is
 * there. */
static int hypot_args(size_t n, double *v, const double *x, double *max)
{
    int found_nan = 0;
    *max = 0.0;
    for (size_t i = 0; i < n; i++) {
        v[i] = fabs(x[i]);
        found_nan |= isnan(v[i]);
        if (v[i] > *max)
            *max = v[i];
    }
    return found_nan;
}

/* One term of 3.11's compensated sum: csum += x, frac += what that lost. */
static void sum_311(double *csum, double *frac, double x)
{
    double oldcsum = *csum;
    *csum += x;
    *frac += (oldcsum - *csum) + x;
}

/* 3.11's Veltkamp-Dekker split of x into hi + lo, hi of half precision. */
static void split_311(double x, double *hi, double *lo)
{
    const double T27 = 134217729.0; /* 2**27 + 1 */
    double t = x * T27;
    *hi = t - (t - x);
    *lo = x - *hi;
}

/* The exponent e of frexp(x, &e) of a finite nonzero x (x = m 2**e, 0.5 <= |m| < 1): read from the
 * bits of a normal x, libm's frexp for a subnormal one. */
static int frexp_exponent(double x)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    int field = (int)((bits >> 52) & 0x7ff);
    if (field == 0) {
        int e;
        frexp(x, &e);
        return e;
    }
    return field - 1022;
}

/* ldexp(1.0, k) = 2**k, exact: made from its bits in the normal range, by libm outside it. */
static double power_of_two(int k)
{
    if (k < -1022 || k > 1023)
        return ldexp(1.0, k);
    uint64_t bits = (uint64_t)(k + 1023) << 52;
    double r;
    memcpy(&r, &bits, sizeof r);
    return r;
}

/* 3.11's vector_norm (mathmodule.c) of n >= 2 magnitudes, for a finite nonzero max. */
static double vector_norm_311(size_t n, const double *vec, double max)
{
    double csum = 1.0, frac1 = 0.0, frac2 = 0.0, frac3 = 0.0, hi, lo, x;
    int max_e = frexp_exponent(max);
    if (max_e < -1023) { /* ldexp(1.0, -max_e) would overflow: divide by max instead */
        for (size_t i = 0; i < n; i++) {
            x = vec[i] / max;
            sum_311(&csum, &frac1, x * x);
        }
        return max * sqrt(csum - 1.0 + frac1);
    }
    double scale = power_of_two(-max_e);
    for (size_t i = 0; i < n; i++) {
        split_311(vec[i] * scale, &hi, &lo);
        sum_311(&csum, &frac1, hi * hi);
        sum_311(&csum, &frac2, 2.0 * hi * lo);
        frac3 += lo * lo;
    }
    double h = sqrt(csum - 1.0 + (frac1 + frac2 + frac3));
    split_311(h, &hi, &lo);
    sum_311(&csum, &frac1, -hi * hi);
    sum_311(&csum, &frac2, -2.0 * hi * lo);
    sum_311(&csum, &frac3, -lo * lo);
    x = csum - 1.0 + (frac1 + frac2 + frac3);
    return (h + x / (2.0 * h)) / scale;
}

/* 3.12's vector_norm (mathmodule.c, dl_mul with fma and dl_fast_sum) of n >= 2 magnitudes, for a
 * finite nonzero max; vec is scaled in place where they are subnormal, as CPython does. */
static double vector_norm_312(size_t n, double *vec, double max)
{
    double csum = 1.0, frac1 = 0.0, frac2 = 0.0;
    int max_e = frexp_exponent(max);
    if (max_e < -1023) { /* convert subnormals to normals */
        for (size_t i = 0; i < n; i++)
            vec[i] /= DBL_MIN;
        return DBL_MIN * vector_norm_312(n, vec, max / DBL_MIN);
    }
    double scale = power_of_two(-max_e);
    for (size_t i = 0; i < n; i++) {
        double x = vec[i] * scale;
        double hi = x * x, lo = fma(x, x, -hi); /* dl_mul: lossless squaring */
        double s = csum + hi;                    /* dl_fast_sum: lossless addition */
        frac2 += (csum - s) + hi;
        csum = s;
        frac1 += lo;
    }
    double h = sqrt(csum - 1.0 + (frac1 + frac2));
    double hi = -h * h, lo = fma(-h, h, -hi);
    double s = csum + hi;
    frac2 += (csum - s) + hi;
    csum = s;
    frac1 += lo;
    double x = csum - 1.0 + (frac1 + frac2);
    h += x / (2.0 * h); /* differential correction */
    return h / scale;
}

/* math_hypot of n coordinates with one version's vector_norm (312: 1, 311: 0). */
static double hypot_n(size_t n, const double *x, int v312)
{
    double v[PY_HYPOT_MAX], max;
    if (n > PY_HYPOT_MAX)
        return PY_NAN; /* not a call the model makes */
    int found_nan = hypot_args(n, v, x, &max);
    if (isinf(max))
        return max; /* an infinity wins over a NaN */
    if (found_nan)
        return PY_NAN;
    if (max == 0.0 || n <= 1)
        return max;
    return v312 ? vector_norm_312(n, v, max) : vector_norm_311(n, v, max);
}

double py_hypot_311(double x, double y)
{
    const double v[2] = {x, y};
    return hypot_n(2, v, 0);
}

double py_hypot_312(double x, double y)
{
    const double v[2] = {x, y};
    return hypot_n(2, v, 1);
}

double py_hypot(double x, double y)
{
#ifdef PYCOMPAT_HYPOT_311
    return py_hypot_311(x, y);
#else
    return py_hypot_312(x, y);
#endif
}

double py_hypot_n_311(size_t n, const double *x) { return hypot_n(n, x, 0); }
double py_hypot_n_312(size_t n, const double *x) { return hypot_n(n, x, 1); }

double py_hypot_n(size_t n, const double *x)
{
#ifdef PYCOMPAT_HYPOT_311
    return hypot_n(n, x, 0);
#else
    return hypot_n(n, x, 1);
#endif
}

int64_t py_ceil(double x, py_err *err) { return to_int(ceil(x), err); }
int64_t py_floor(double x, py_err *err) { return to_int(floor(x), err); }

/* ---- complex numbers ---------------------------------------------------------------------- */

pycomplex c_quot(pycomplex a, pycomplex b, py_err *err)
{
    double abs_breal = b.re < 0 ? -b.re : b.re, abs_bimag = b.im < 0 ? -b.im : b.im;
    if (abs_breal >= abs_bimag) { /* divide tops and bottom by b.re */
        if (abs_breal == 0.0) {
            set_error(err, PY_ZERO_DIVISION_ERROR, "complex division by zero");
            return c_make(0.0, 0.0);
        }
        double ratio = b.im / b.re, denom = b.re + b.im * ratio;
        return c_make((a.re + a.im * ratio) / denom, (a.im - a.re * ratio) / denom);
    }
    if (abs_bimag >= abs_breal) { /* divide tops and bottom by b.im */
        double ratio = b.re / b.im, denom = b.re * ratio + b.im;
        return c_make((a.re * ratio + a.im) / denom, (a.im * ratio - a.re) / denom);
    }
    return c_make(PY_NAN, PY_NAN); /* b.re or b.im is a NaN */
}

pycomplex c_rquot(double x, pycomplex z, py_err *err) { return c_quot(c_real(x), z, err); }
pycomplex c_quotr(pycomplex z, double x, py_err *err) { return c_quot(z, c_real(x), err); }

double c_abs(pycomplex z, py_err *err)
{
    if (!isfinite(z.re) || !isfinite(z.im)) { /* complexobject.c _Py_c_abs: C99's rules */
        if (isinf(z.re))
            return fabs(z.re);
        if (isinf(z.im))
            return fabs(z.im);
        return PY_NAN;
    }
    int saved = errno;
    double r = hypot(z.re, z.im);
    errno = saved;
    if (!isfinite(r))
        set_error(err, PY_OVERFLOW_ERROR, "absolute value too large");
    return r;
}

/* cmathmodule.c special_type: the row and column of the special value tables. */
enum { ST_NINF, ST_NEG, ST_NZERO, ST_PZERO, ST_POS, ST_PINF, ST_NAN };

static int special_type(double d)
{
    if (isfinite(d)) {
        if (d != 0)
            return copysign(1.0, d) == 1.0 ? ST_POS : ST_NEG;
        return copysign(1.0, d) == 1.0 ? ST_PZERO : ST_NZERO;
    }
    if (isnan(d))
        return ST_NAN;
    return copysign(1.0, d) == 1.0 ? ST_PINF : ST_NINF;
}

#define INF_ HUGE_VAL
#define N_ PY_NAN
#define U_ -9.5426319407711027e33 /* cmathmodule.c: never used (finite parts) */

/* cmathmodule.c exp_special_values: exp of z with a non-finite part, [real type][imag type]. */
static const pycomplex EXP_SPECIAL[7][7] = {
    {{0., 0.}, {U_, U_}, {0., -0.}, {0., 0.}, {U_, U_}, {0., 0.}, {0., 0.}},
    {{N_, N_}, {U_, U_}, {U_, U_}, {U_, U_}, {U_, U_}, {N_, N_}, {N_, N_}},
    {{N_, N_}, {U_, U_}, {1., -0.}, {1., 0.}, {U_, U_}, {N_, N_}, {N_, N_}},
    {{N_, N_}, {U_, U_}, {1., -0.}, {1., 0.}, {U_, U_}, {N_, N_}, {N_, N_}},
    {{N_, N_}, {U_, U_}, {U_, U_}, {U_, U_}, {U_, U_}, {N_, N_}, {N_, N_}},
    {{INF_, N_}, {U_, U_}, {INF_, -0.}, {INF_, 0.}, {U_, U_}, {INF_, N_}, {INF_, N_}},
    {{N_, N_}, {N_, N_}, {N_, -0.}, {N_, 0.}, {N_, N_}, {N_, N_}, {N_, N_}},
};

/* cmathmodule.c sqrt_special_values. */
static const pycomplex SQRT_SPECIAL[7][7] = {
    {{INF_, -INF_}, {0., -INF_}, {0., -INF_}, {0., INF_}, {0., INF_}, {INF_, INF_}, {N_, INF_}},
    {{INF_, -INF_}, {U_, U_}, {U_, U_}, {U_, U_}, {U_, U_}, {INF_, INF_}, {N_, N_}},
    {{INF_, -INF_}, {U_, U_}, {0., -0.}, {0., 0.}, {U_, U_}, {INF_, INF_}, {N_, N_}},
    {{INF_, -INF_}, {U_, U_}, {0., -0.}, {0., 0.}, {U_, U_}, {INF_, INF_}, {N_, N_}},
    {{INF_, -INF_}, {U_, U_}, {U_, U_}, {U_, U_}, {U_, U_}, {INF_, INF_}, {N_, N_}},
    {{INF_, -INF_}, {INF_, -0.}, {INF_, -0.}, {INF_, 0.}, {INF_, 0.}, {INF_, INF_}, {INF_, N_}},
    {{INF_, -INF_}, {N_, N_}, {N_, N_}, {N_, N_}, {N_, N_}, {INF_, INF_}, {N_, N_}},
};

/* cmath_exp_impl for a non-finite part; *edom is whether Python raises ValueError. */
static pycomplex exp_special(pycomplex z, int *edom)
{
    pycomplex r;
    if (isinf(z.re) && isfinite(z.im) && z.im != 0.0) {
        double c = cos(z.im), s = sin(z.im);
        r = z.re > 0 ? c_make(copysign(INF_, c), copysign(INF_, s)) : c_make(copysign(0., c), copysign(0., s));
    } else {
        r = EXP_SPECIAL[special_type(z.re)][special_type(z.im)];
    }
    /* EDOM for an infinite imaginary part with a real part that is finite or +inf */
    *edom = isinf(z.im) && (isfinite(z.re) || (isinf(z.re) && z.re > 0));
    return r;
}

pycomplex c_exp(pycomplex z, py_err *err)
{
    int saved = errno, edom = 0;
    pycomplex r;
    if (!isfinite(z.re) || !isfinite(z.im)) {
        r = exp_special(z, &edom);
    } else if (z.re > CM_LOG_LARGE_DOUBLE) { /* avoid a needless overflow */
        double l = exp(z.re - 1.), c, s;
        cos_sin(z.im, &c, &s);
        r = c_make(l * c * PY_MATH_E, l * s * PY_MATH_E);
    } else {
        double l = exp(z.re), c, s;
        cos_sin(z.im, &c, &s);
        r = c_make(l * c, l * s);
    }
    errno = saved;
    if (edom)
        set_error(err, PY_VALUE_ERROR, MSG_DOMAIN);
    else if (isfinite(z.re) && isfinite(z.im) && (isinf(r.re) || isinf(r.im)))
        set_error(err, PY_OVERFLOW_ERROR, MSG_RANGE);
    return r;
}

pycomplex c_sqrt(pycomplex z)
{
    if (!isfinite(z.re) || !isfinite(z.im)) /* cmathmodule.c cmath_sqrt_impl */
        return SQRT_SPECIAL[special_type(z.re)][special_type(z.im)];
    if (z.re == 0. && z.im == 0.)
        return c_make(0., z.im);
    int saved = errno;
    double ax = fabs(z.re), ay = fabs(z.im), s;
    if (ax < DBL_MIN && ay < DBL_MIN) { /* hypot(ax, ay) may be subnormal: scale up by 2**53 */
        ax = ldexp(ax, 53);
        s = ldexp(sqrt(ax + hypot(ax, ldexp(ay, 53))), -27);
    } else {
        ax /= 8.;
        s = 2. * sqrt(ax + hypot(ax, ay / 8.));
    }
    double d = ay / (2. * s);
    errno = saved;
    return z.re >= 0. ? c_make(s, copysign(d, z.im)) : c_make(d, copysign(s, z.im));
}

/* ---- float to decimal digits: Python/dtoa.c _Py_dg_dtoa, in exact integer arithmetic -------- */

/* A nonnegative integer of up to BN_WORDS 32-bit words, least significant first. The largest
 * number the conversion needs has about 820 bits (the digits of 5e-324: 4*f*5**324 against 2**750). */
#define BN_WORDS 36

typedef struct {
    uint32_t w[BN_WORDS];
    int n; /* words in use; no leading zero word */
} bignum;

static void bn_set(bignum *a, uint64_t v)
{
    a->w[0] = (uint32_t)v;
    a->w[1] = (uint32_t)(v >> 32);
    a->n = a->w[1] ? 2 : (a->w[0] ? 1 : 0);
}

static void bn_mul_small(bignum *a, uint32_t m)
{
    uint64_t carry = 0;
    for (int i = 0; i < a->n; i++) {
        uint64_t t = (uint64_t)a->w[i] * m + carry;
        a->w[i] = (uint32_t)t;
        carry = t >> 32;
    }
    if (carry && a->n < BN_WORDS)
        a->w[a->n++] = (uint32_t)carry;
}

static void bn_mul_pow5(bignum *a, int e)
{
    for (; e >= 13; e -= 13)
        bn_mul_small(a, 1220703125u); /* 5**13 */
    static const uint32_t small[13] = {1, 5, 25, 125, 625, 3125, 15625, 78125, 390625, 1953125,
                                       9765625, 48828125, 244140625};
    bn_mul_small(a, small[e]);
}

static void bn_shl(bignum *a, int bits)
{
    int words = bits / 32, shift = bits % 32;
    if (a->n == 0)
        return;
    if (a->n + words + 1 > BN_WORDS)
        words = BN_WORDS - a->n - 1; /* cannot happen for a double (see BN_WORDS) */
    uint32_t top = shift ? a->w[a->n - 1] >> (32 - shift) : 0;
    for (int i = a->n - 1; i >= 0; i--) {
        uint32_t lower = (shift && i > 0) ? a->w[i - 1] >> (32 - shift) : 0;
        a->w[i + words] = (a->w[i] << shift) | lower;
    }
    for (int i = 0; i < words; i++)
        a->w[i] = 0;
    a->n += words;
    if (top)
        a->w[a->n++] = top;
}

static int bn_cmp(const bignum *a, const bignum *b)
{
    if (a->n != b->n)
        return a->n < b->n ? -1 : 1;
    for (int i = a->n - 1; i >= 0; i--)
        if (a->w[i] != b->w[i])
            return a->w[i] < b->w[i] ? -1 : 1;
    return 0;
}

static void bn_sub(bignum *a, const bignum *b) /* a -= b, for a >= b */
{
    int64_t borrow = 0;
    for (int i = 0; i < a->n; i++) {
        int64_t t = (int64_t)a->w[i] - (i < b->n ? b->w[i] : 0) - borrow;
        borrow = t < 0;
        a->w[i] = (uint32_t)(t + (borrow << 32));
    }
    while (a->n > 0 && a->w[a->n - 1] == 0)
        a->n--;
}

static void bn_add(bignum *r, const bignum *a, const bignum *b) /* r = a + b */
{
    uint64_t carry = 0;
    int n = a->n > b->n ? a->n : b->n;
    for (int i = 0; i < n; i++) {
        carry += (uint64_t)(i < a->n ? a->w[i] : 0) + (i < b->n ? b->w[i] : 0);
        r->w[i] = (uint32_t)carry;
        carry >>= 32;
    }
    r->n = n;
    if (carry && n < BN_WORDS)
        r->w[r->n++] = (uint32_t)carry;
}

/* a -= m * b, for a >= m * b. */
static void bn_sub_mul(bignum *a, const bignum *b, uint32_t m)
{
    uint64_t carry = 0;
    int64_t borrow = 0;
    for (int i = 0; i < a->n; i++) {
        uint64_t p = (i < b->n ? (uint64_t)b->w[i] * m : 0) + carry;
        carry = p >> 32;
        int64_t t = (int64_t)a->w[i] - (int64_t)(uint32_t)p - borrow;
        borrow = t < 0;
        a->w[i] = (uint32_t)(t + (borrow << 32));
    }
    while (a->n > 0 && a->w[a->n - 1] == 0)
        a->n--;
}

/* Words top down to top - 3 of a as a double: a / 2**(32 * (top - 3)), about. */
static double bn_top(const bignum *a, int top)
{
    double v = 0.0;
    for (int i = top; i >= top - 3; i--)
        v = v * 4294967296.0 + (i >= 0 && i < a->n ? a->w[i] : 0);
    return v;
}

/* The next digit: q = floor(b / s) for b < 10 s, and b becomes b mod s (dtoa.c quorem): q is
 * estimated from the leading words (one low at most, so that b stays >= 0), then corrected. */
static int bn_digit(bignum *b, const bignum *s)
{
    if (bn_cmp(b, s) < 0)
        return 0;
    int q = (int)(bn_top(b, s->n) / bn_top(s, s->n - 1) * 4294967296.0) - 1; /* b/s, less 1 */
    q = q < 0 ? 0 : (q > 9 ? 9 : q);
    if (q > 0)
        bn_sub_mul(b, s, (uint32_t)q);
    while (q < 9 && bn_cmp(b, s) >= 0) {
        bn_sub(b, s);
        q++;
    }
    return q;
}

/* The digits _Py_dg_dtoa returns: no trailing zeros; the value is 0.DIGITS * 10**decpt. */
#define PY_DIGITS_MAX 800 /* a double has at most 767 significant decimal digits */

typedef struct {
    char d[PY_DIGITS_MAX];
    int len, decpt;
} pydigits;

/* The exact state of a conversion: d / 10**k = b / s, and the half gaps to the neighbouring doubles
 * (mlo below, mhi above) on the scale of b. */
typedef struct {
    bignum b, s, mlo, mhi;
    int k, even, spec; /* spec: d is a power of 2 and mhi = 2 mlo */
} scaled;

/* Set up d = f * 2**e (f the integer significand) as b / s = d / 10**k with 1 <= b/s < 10. */
static void scale_setup(scaled *c, double d)
{
    uint64_t bits;
    memcpy(&bits, &d, sizeof bits);
    int biased = (int)((bits >> 52) & 0x7ff);
    uint64_t f = bits & ((UINT64_C(1) << 52) - 1);
    int e = biased ? biased - 1075 : -1074;
    f |= biased ? UINT64_C(1) << 52 : 0;
    int spec = biased > 1 && f == (UINT64_C(1) << 52); /* a power of 2: the lower gap is half */
    int top = 63;
    while (!(f >> top))
        top--;
    int e2 = e + top; /* d is in [2**e2, 2**(e2+1)) */
    long t = e2 * 78913L; /* about e2 * log10(2) * 2**18 */
    int k = (int)(t >= 0 ? t >> 18 : -((-t + 262143) >> 18)); /* its floor; corrected below */
    int p2 = e - k;
    c->even = (f & 1) == 0;
    bn_set(&c->b, f << (spec ? 2 : 1));  /* b, s, mlo: all times 2 (times 4 for a power of 2) */
    bn_set(&c->s, spec ? 4 : 2);
    bn_set(&c->mlo, 1);
    bn_mul_pow5(k < 0 ? &c->b : &c->s, k < 0 ? -k : k);
    if (k < 0)
        bn_mul_pow5(&c->mlo, -k);
    bn_shl(p2 >= 0 ? &c->b : &c->s, p2 >= 0 ? p2 : -p2);
    if (p2 > 0)
        bn_shl(&c->mlo, p2);
    c->mhi = c->mlo;
    if (spec)
        bn_shl(&c->mhi, 1);
    c->k = k;
    c->spec = spec;
}

/* Correct the estimate of k so that 1 <= b/s < 10. */
static void scale_fix(scaled *c)
{
    bignum ten_s = c->s;
    bn_mul_small(&ten_s, 10);
    while (bn_cmp(&c->b, &ten_s) >= 0) {
        c->s = ten_s;
        bn_mul_small(&ten_s, 10);
        c->k++;
    }
    while (bn_cmp(&c->b, &c->s) < 0) {
        bn_mul_small(&c->b, 10);
        bn_mul_small(&c->mlo, 10);
        bn_mul_small(&c->mhi, 10);
        c->k--;
    }
}

/* Round the digits up by one unit in the last place (dtoa.c roundoff): 9s carry. */
static void round_up(pydigits *out, int *k)
{
    while (out->len > 0 && out->d[out->len - 1] == '9')
        out->len--;
    if (out->len == 0) {
        out->d[out->len++] = '1';
        (*k)++;
    } else {
        out->d[out->len - 1]++;
    }
}

/* Mode 0, the shortest digits that read back as d (Steele & White's free-format digits with
 * Gay's rules at the boundaries: a bound is allowed when the significand is even, and of two
 * candidates the nearer wins, the even digit at a tie). */
static void digits_shortest(scaled *c, pydigits *out)
{
    bignum t;
    for (;;) {
        int dig = bn_digit(&c->b, &c->s);
        int j = bn_cmp(&c->b, &c->mlo); /* < 0: dig (rounded down) is within the lower gap */
        bn_add(&t, &c->b, &c->mhi);
        int j1 = bn_cmp(&t, &c->s); /* > 0: dig + 1 (rounded up) is within the upper gap */
        if (j1 == 0 && c->even) { /* dig + 1 is the upper bound itself, allowed */
            out->d[out->len++] = (char)('0' + dig);
            if (dig == 9 || j > 0) /* Gay's dtoa rounds a 9 up even when dig would do */
                round_up(out, &c->k);
            return;
        }
        if (j < 0 || (j == 0 && c->even)) {
            if (c->b.n != 0 && j1 > 0) { /* both candidates: the nearer, even at a tie */
                t = c->b;
                bn_shl(&t, 1);
                int half = bn_cmp(&t, &c->s);
                if (half > 0 || (half == 0 && (dig & 1))) {
                    out->d[out->len++] = (char)('0' + dig);
                    round_up(out, &c->k);
                    return;
                }
            }
            out->d[out->len++] = (char)('0' + dig);
            return;
        }
        out->d[out->len++] = (char)('0' + dig);
        if (j1 > 0) {
            round_up(out, &c->k);
            return;
        }
        bn_mul_small(&c->b, 10);
        bn_mul_small(&c->mlo, 10);
        if (c->spec)
            bn_mul_small(&c->mhi, 10);
        else
            c->mhi = c->mlo;
    }
}

/* Modes 2 and 3: the first ilim digits, rounded half to even on the exact value; trailing zeros
 * dropped. */
static void digits_fixed(scaled *c, pydigits *out, int ilim)
{
    int dig = 0;
    for (;;) {
        dig = bn_digit(&c->b, &c->s);
        out->d[out->len++] = (char)('0' + dig);
        if (c->b.n == 0)
            return; /* exact */
        if (out->len >= ilim || out->len == PY_DIGITS_MAX)
            break;
        bn_mul_small(&c->b, 10);
    }
    bn_shl(&c->b, 1);
    int j = bn_cmp(&c->b, &c->s);
    if (j > 0 || (j == 0 && (dig & 1)))
        round_up(out, &c->k);
    else
        while (out->len > 0 && out->d[out->len - 1] == '0')
            out->len--;
}

/* _Py_dg_dtoa(d, mode, ndigits) for a finite d >= 0: mode 0 shortest, 2 ndigits significant
 * digits (at least 1), 3 ndigits past the decimal point (maybe none: then decpt = -ndigits). */
static void dtoa(double d, int mode, int ndigits, pydigits *out)
{
    scaled c;
    out->len = 0;
    if (d == 0.0) {
        out->d[out->len++] = '0';
        out->decpt = 1;
        return;
    }
    scale_setup(&c, d);
    scale_fix(&c);
    if (mode == 0) {
        digits_shortest(&c, out);
    } else if (mode == 2) {
        digits_fixed(&c, out, ndigits < 1 ? 1 : ndigits);
    } else {
        int ilim = c.k + 1 + ndigits;
        if (ilim <= 0) { /* rounds to 0 or to one unit of the last place */
            bn_mul_small(&c.s, 5);
            if (ilim < 0 || bn_cmp(&c.b, &c.s) <= 0) {
                out->decpt = -ndigits;
                return;
            }
            out->d[out->len++] = '1';
            out->decpt = c.k + 2;
            return;
        }
        digits_fixed(&c, out, ilim);
    }
    out->decpt = c.k + 1;
}

/* ---- the text of a float: Python/pystrtod.c format_float_short ----------------------------- */

/* Output into the caller's buffer, cut at its end; len counts the whole text (as snprintf). */
typedef struct {
    char *buf;
    size_t cap, len;
} sink;

static void put_n(sink *o, char ch, size_t count)
{
    for (size_t i = 0; i < count && o->len + i + 1 < o->cap; i++)
        o->buf[o->len + i] = ch;
    o->len += count;
}

static void put_s(sink *o, const char *s, size_t count)
{
    for (size_t i = 0; i < count && o->len + i + 1 < o->cap; i++)
        o->buf[o->len + i] = s[i];
    o->len += count;
}

static int finish(sink *o)
{
    if (o->cap > 0)
        o->buf[o->len < o->cap ? o->len : o->cap - 1] = '\0';
    return o->len > INT_MAX ? INT_MAX : (int)o->len;
}

/* How format_float_short lays out digits: code 'e', 'f', 'g' or 'r' (repr), precision as
 * PyOS_double_to_string passes it (for 'e' already one more), the Py_DTSF_* flags. */
typedef struct {
    char code;
    int precision, add_dot_0, alt, upper;
} layout;

/* The exponent: 'e' or 'E', its sign, at least two digits ("%+.02d"). */
static void put_exponent(sink *o, int exp, int upper)
{
    char text[8];
    int n = 0, a = exp < 0 ? -exp : exp;
    do {
        text[n++] = (char)('0' + a % 10);
        a /= 10;
    } while (a > 0);
    if (n < 2)
        text[n++] = '0';
    put_n(o, upper ? 'E' : 'e', 1);
    put_n(o, exp < 0 ? '-' : '+', 1);
    while (n > 0)
        put_n(o, text[--n], 1);
}

/* format_float_short after _Py_dg_dtoa, for a finite float: the digits padded with zeros on both
 * sides to the slice [vstart, vend) of the virtual digit string, the point at decpt (no sign). */
static void put_digits(sink *o, const pydigits *dg, const layout *ly)
{
    long decpt = dg->decpt, len = dg->len, vend = len, exp = 0;
    int use_exp = 0;
    if (ly->code == 'e') {
        use_exp = 1;
        vend = ly->precision;
    } else if (ly->code == 'f') {
        vend = decpt + ly->precision;
    } else if (ly->code == 'g') {
        use_exp = decpt <= -4 || decpt > (ly->add_dot_0 ? ly->precision - 1 : ly->precision);
        vend = ly->alt ? ly->precision : vend;
    } else {
        use_exp = decpt <= -4 || decpt > 16; /* repr: exponent notation from 1e16 on */
    }
    if (use_exp) {
        exp = decpt - 1;
        decpt = 1;
    }
    long vstart = decpt <= 0 ? decpt - 1 : 0, least = decpt + (!use_exp && ly->add_dot_0);
    vend = vend > least ? vend : least;
    size_t point = ly->alt || vend > decpt; /* a trailing point is dropped, unless '#' */
    if (decpt <= 0) {
        put_n(o, '0', (size_t)(decpt - vstart));
        put_n(o, '.', point);
        put_n(o, '0', (size_t)-decpt);
    }
    if (0 < decpt && decpt <= len) {
        put_s(o, dg->d, (size_t)decpt);
        put_n(o, '.', point);
        put_s(o, dg->d + decpt, (size_t)(len - decpt));
    } else {
        put_s(o, dg->d, (size_t)len);
    }
    if (len < decpt) {
        put_n(o, '0', (size_t)(decpt - len));
        put_n(o, '.', point);
        put_n(o, '0', (size_t)(vend - decpt));
    } else {
        put_n(o, '0', (size_t)(vend - len));
    }
    if (use_exp)
        put_exponent(o, (int)exp, ly->upper);
}

/* PyOS_double_to_string (pystrtod.c) without the sign: "inf", "nan" (every NaN; "INF", "NAN" for
 * upper) or the digits of |x| laid out; *negative tells the sign, which a NaN has not, nor a zero
 * that rounds to no nonzero digit when no_neg_0 ('z', Py_DTSF_NO_NEG_0, 3.11 on). */
static void put_float(sink *o, double x, const layout *ly, int no_neg_0, int *negative)
{
    *negative = 0;
    if (isnan(x)) {
        put_s(o, ly->upper ? "NAN" : "nan", 3);
        return;
    }
    if (isinf(x)) {
        *negative = x < 0;
        put_s(o, ly->upper ? "INF" : "inf", 3);
        return;
    }
    pydigits dg;
    int mode = ly->code == 'r' ? 0 : (ly->code == 'f' ? 3 : 2);
    dtoa(fabs(x), mode, ly->precision, &dg);
    *negative = signbit(x) != 0;
    if (no_neg_0 && (dg.len == 0 || (dg.len == 1 && dg.d[0] == '0')))
        *negative = 0;
    put_digits(o, &dg, ly);
}

int py_repr(double x, char *buf, size_t n)
{
    sink o = {buf, n, 0};
    layout ly = {'r', 0, 1, 0, 0}; /* float_repr: 'r', Py_DTSF_ADD_DOT_0 */
    int negative;
    put_n(&o, '-', !isnan(x) && signbit(x));
    put_float(&o, x, &ly, 0, &negative);
    return finish(&o);
}

/* A parsed format spec (formatter_unicode.c parse_internal_render_format_spec). */
typedef struct {
    char fill, align, sign, type;
    int no_neg_0, alt, width, precision; /* width, precision: -1 when not given */
} fspec;

#define SPEC_LIMIT 100000 /* the largest width and precision taken here */

static int is_align(char c) { return c == '<' || c == '>' || c == '=' || c == '^'; }

/* A decimal integer at *p: the number of digits read (0: none), -1 over SPEC_LIMIT. */
static int spec_integer(const char **p, int *value)
{
    int count = 0;
    *value = 0;
    for (; **p >= '0' && **p <= '9'; (*p)++, count++) {
        *value = *value * 10 + (**p - '0');
        if (*value > SPEC_LIMIT)
            return -1;
    }
    return count;
}

static int parse_spec(const char *p, fspec *f)
{
    int fill_given = 0, align_given = 0;
    *f = (fspec){' ', '>', '-', '\0', 0, 0, -1, -1};
    if (p[0] != '\0' && is_align(p[1]) && (unsigned char)p[0] < 128) {
        f->fill = p[0];
        f->align = p[1];
        fill_given = align_given = 1;
        p += 2;
    } else if (is_align(p[0])) {
        f->align = *p++;
        align_given = 1;
    }
    if (*p == '+' || *p == '-' || *p == ' ')
        f->sign = *p++;
    if (*p == 'z')
        f->no_neg_0 = 1, p++;
    if (*p == '#')
        f->alt = 1, p++;
    if (!fill_given && *p == '0') { /* 0-padding: fill '0', and '=' unless aligned */
        f->fill = '0';
        f->align = align_given ? f->align : '=';
        p++;
    }
    int got = spec_integer(&p, &f->width);
    if (got < 0)
        return -1;
    f->width = got ? f->width : -1;
    if (*p == '.') {
        p++;
        if (spec_integer(&p, &f->precision) <= 0) /* missing precision, or too big */
            return -1;
    }
    if (*p != '\0' && p[1] != '\0')
        return -1; /* more than one character left: an invalid spec (or ',' / '_') */
    f->type = *p;
    return strchr("eEfFgG%", f->type) != NULL ? 0 : -1; /* strchr finds the '\0' of no type */
}

/* format_float_internal: the layout of the spec's type, and x (times 100 for '%'). */
static layout spec_layout(const fspec *f, double *x)
{
    layout ly = {f->type, f->precision < 0 ? 6 : f->precision, 0, f->alt, 0};
    if (f->type == '\0') { /* no type: repr without a precision, else 'g' keeping a '.0' */
        ly.add_dot_0 = 1;
        ly.code = f->precision < 0 ? 'r' : 'g';
        ly.precision = f->precision < 0 ? 0 : f->precision;
    } else if (f->type == '%') {
        ly.code = 'f';
        *x *= 100;
    } else if (f->type == 'E' || f->type == 'F' || f->type == 'G') {
        ly.code = (char)(f->type - 'A' + 'a');
        ly.upper = 1;
    }
    if (ly.code == 'e')
        ly.precision++; /* PyOS_double_to_string: mode 2 with precision + 1 digits */
    if (ly.code == 'g' && ly.precision == 0)
        ly.precision = 1;
    return ly;
}

int py_format(double x, const char *spec, char *buf, size_t n)
{
    sink o = {buf, n, 0}, count = {NULL, 0, 0};
    fspec f;
    if (spec == NULL || parse_spec(spec, &f) != 0) {
        finish(&o);
        return -1;
    }
    layout ly = spec_layout(&f, &x);
    int negative;
    put_float(&count, x, &ly, f.no_neg_0, &negative); /* calc_number_widths: the padding */
    size_t body = count.len + (f.type == '%');
    size_t sign = negative || f.sign == '+' || f.sign == ' ';
    size_t pad = f.width > 0 && (size_t)f.width > body + sign ? (size_t)f.width - body - sign : 0;
    size_t left = f.align == '>' ? pad : (f.align == '^' ? pad / 2 : 0);
    put_n(&o, f.fill, left);
    put_n(&o, negative ? '-' : f.sign, sign);
    put_n(&o, f.fill, f.align == '=' ? pad : 0);
    put_float(&o, x, &ly, f.no_neg_0, &negative);
    put_n(&o, '%', f.type == '%');
    put_n(&o, f.fill, f.align == '<' ? pad : (f.align == '^' ? pad - pad / 2 : 0));
    return finish(&o);
}

int py_repr_int64(int64_t v, char *buf, size_t n)
{
    char text[24];
    int len = 0;
    uint64_t a = v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v; /* INT64_MIN too */
    do {
        text[len++] = (char)('0' + a % 10);
        a /= 10;
    } while (a > 0);
    sink o = {buf, n, 0};
    put_n(&o, '-', v < 0);
    while (len > 0)
        put_n(&o, text[--len], 1);
    return finish(&o);
}

int py_repr_tuple(const double *v, size_t count, char *buf, size_t n)
{
    sink o = {buf, n, 0};
    put_n(&o, '(', 1);
    for (size_t i = 0; i < count; i++) {
        char item[32]; /* a float's repr has at most 24 characters */
        int len = py_repr(v[i], item, sizeof item);
        put_s(&o, ", ", i > 0 ? 2 : 0);
        put_s(&o, item, (size_t)len);
    }
    put_s(&o, ",", count == 1); /* (x,) */
    put_n(&o, ')', 1);
    return finish(&o);
}
