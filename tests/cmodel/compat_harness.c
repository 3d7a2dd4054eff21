/* The tests' bulk entry points to compat.c: one ctypes call applies one operation to whole arrays
 * (tests/cmodel/compat_lib.py names the operations in the same order). Test code, not the model. */
#include <string.h>

#include "compat.h"

typedef double (*fn1e)(double, py_err *);
typedef double (*fn1)(double);
typedef double (*fn2e)(double, double, py_err *);
typedef double (*fn2)(double, double);
typedef int64_t (*fnint)(double, py_err *);

static double h_atan2(double y, double x, py_err *err)
{
    (void)err;
    return py_atan2(y, x);
}

#define WRAP2(NAME, F)                                     \
    static double NAME(double x, double y, py_err *err)    \
    {                                                      \
        (void)err;                                         \
        return F(x, y);                                    \
    }
WRAP2(h_copysign, py_copysign)
WRAP2(h_hypot, py_hypot)
WRAP2(h_hypot_311, py_hypot_311)
WRAP2(h_hypot_312, py_hypot_312)
WRAP2(h_min, py_min)
WRAP2(h_max, py_max)

static const fn1e UNARY[] = {py_sqrt, py_exp, py_expm1, py_cos, py_sin, py_log};
static const fn1 UNARY_PLAIN[] = {py_degrees, py_radians, py_fabs};
static const fn2e BINARY[] = {py_div, py_pow, h_atan2, py_remainder, py_fmod, h_copysign,
                              h_hypot, h_hypot_311, h_hypot_312, h_min, h_max};
static const fnint TO_INT[] = {py_ceil, py_floor, py_round};

/* Unary operation op (UNARY, then UNARY_PLAIN) on x[0..n): out, and err and msg the py_exc and
 * the message of each (NULL for none). */
void h_unary(int op, size_t n, const double *x, double *out, int *err, const char **msg)
{
    int count = (int)(sizeof UNARY / sizeof UNARY[0]);
    for (size_t i = 0; i < n; i++) {
        py_err e = {PY_OK, NULL};
        out[i] = op < count ? UNARY[op](x[i], &e) : UNARY_PLAIN[op - count](x[i]);
        err[i] = (int)e.type;
        msg[i] = e.message;
    }
}

void h_binary(int op, size_t n, const double *x, const double *y, double *out, int *err, const char **msg)
{
    for (size_t i = 0; i < n; i++) {
        py_err e = {PY_OK, NULL};
        out[i] = BINARY[op](x[i], y[i], &e);
        err[i] = (int)e.type;
        msg[i] = e.message;
    }
}

void h_to_int(int op, size_t n, const double *x, int64_t *out, int *err, const char **msg)
{
    for (size_t i = 0; i < n; i++) {
        py_err e = {PY_OK, NULL};
        out[i] = TO_INT[op](x[i], &e);
        err[i] = (int)e.type;
        msg[i] = e.message;
    }
}

/* Complex operation op on a[i], b[i] (pairs of doubles; the mixed ones take b[i].re as the float,
 * the unary ones ignore b): out[i] a pair (abs in .re). */
static pycomplex complex_op(int op, pycomplex a, pycomplex b, py_err *e)
{
    switch (op) {
    case 0: return c_sum(a, b);
    case 1: return c_diff(a, b);
    case 2: return c_prod(a, b);
    case 3: return c_quot(a, b, e);
    case 4: return c_neg(a);
    case 5: return c_conj(a);
    case 6: return c_exp(a, e);
    case 7: return c_sqrt(a);
    case 8: return c_make(c_abs(a, e), 0.0);
    case 9: return c_rsum(b.re, a);
    case 10: return c_rdiff(b.re, a);
    case 11: return c_diffr(a, b.re);
    case 12: return c_rprod(b.re, a);
    case 13: return c_rquot(b.re, a, e);
    case 14: return c_quotr(a, b.re, e);
    default: return c_real(b.re);
    }
}

void h_complex(int op, size_t n, const double *a, const double *b, double *out, int *err, const char **msg)
{
    for (size_t i = 0; i < n; i++) {
        py_err e = {PY_OK, NULL};
        pycomplex r = complex_op(op, c_make(a[2 * i], a[2 * i + 1]), c_make(b[2 * i], b[2 * i + 1]), &e);
        out[2 * i] = r.re;
        out[2 * i + 1] = r.im;
        err[i] = (int)e.type;
        msg[i] = e.message;
    }
}

/* The texts of x[0..n), each followed by '\n', into out: spec NULL for repr, else format(x, spec).
 * Returns the bytes written, or (size_t)-1 when out is too small or a spec is refused. */
size_t h_texts(size_t n, const double *x, const char *spec, char *out, size_t cap)
{
    size_t used = 0;
    for (size_t i = 0; i < n; i++) {
        int len = spec ? py_format(x[i], spec, out + used, cap - used) : py_repr(x[i], out + used, cap - used);
        if (len < 0 || (size_t)len + 1 >= cap - used)
            return (size_t)-1;
        used += (size_t)len;
        out[used++] = '\n';
    }
    return used;
}

/* py_hypot_n (version 0), py_hypot_n_311 (1) or py_hypot_n_312 (2) of n cases of `width`
 * coordinates each (x: rows of width). */
void h_hypot_n(int version, size_t n, size_t width, const double *x, double *out)
{
    for (size_t i = 0; i < n; i++) {
        const double *row = x + width * i;
        out[i] = version == 0 ? py_hypot_n(width, row) : version == 1 ? py_hypot_n_311(width, row)
                                                                     : py_hypot_n_312(width, row);
    }
}
