/* linalg.c: model/linalg.py in C (linalg.h). Each function is written in the Python's order of
 * operations; the comments say where a value is a Python float and where a complex. */
#include "linalg.h"

#include <math.h>

static const pycomplex ZERO = {0.0, 0.0}; /* 0j */
static const pycomplex ONE = {1.0, 0.0};  /* 1 + 0j */

/* z == 0 (and z == 0.0) of a Python complex: both parts zero. */
static int is_zero(pycomplex z) { return z.re == 0.0 && z.im == 0.0; }

/* The C alone bounds the sizes: a ValueError naming the function. */
static int too_big(const char *name, int n, int m, ModelError *err)
{
    if (n >= 0 && m >= 0 && n <= LINALG_MAX && m <= LINALG_MAX)
        return 0;
    return model_fail(err, ERR_VALUE, "{s}: at most {d} rows and columns here, got {d} x {d}", name,
                      (long long)LINALG_MAX, (long long)n, (long long)m);
}

void linalg_complex(int n, int m, const double *a, pycomplex *out)
{
    for (int k = 0; k < n * m; k++)
        out[k] = c_real(a[k]);
}

void linalg_identity(int n, double *out)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            out[i * n + j] = i == j ? 1.0 : 0.0;
}

void linalg_transpose(int n, int m, const double *a, double *out)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < m; j++)
            out[j * n + i] = a[i * m + j];
}

double linalg_dot(int n, const double *x, const double *y)
{
    double total = 0.0;
    for (int k = 0; k < n; k++)
        total += x[k] * y[k];
    return total;
}

pycomplex linalg_dot_complex(int n, const pycomplex *x, const pycomplex *y)
{
    pycomplex total = ZERO; /* 0.0 + z is complex(0.0) + z */
    for (int k = 0; k < n; k++)
        total = c_sum(total, c_prod(x[k], y[k]));
    return total;
}

void linalg_matvec(int n, int m, const double *a, const double *x, double *out)
{
    for (int i = 0; i < n; i++)
        out[i] = linalg_dot(m, a + i * m, x);
}

void linalg_matmul(int n, int m, int p, const double *a, const double *b, double *out)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < p; j++) {
            double total = 0.0; /* dot(row, column) */
            for (int k = 0; k < m; k++)
                total += a[i * m + k] * b[k * p + j];
            out[i * p + j] = total;
        }
}

void linalg_add(int n, int m, const double *a, const double *b, double scale, double *out)
{
    for (int k = 0; k < n * m; k++)
        out[k] = a[k] + scale * b[k];
}

double linalg_max_abs(int n, int m, const double *a)
{
    if (n * m <= 0)
        return 0.0;
    double best = fabs(a[0]);
    for (int k = 1; k < n * m; k++)
        best = py_max(best, fabs(a[k]));
    return best;
}

/* max_abs of complex entries, the error of abs recorded in pe. */
static double max_abs_c(int count, const pycomplex *a, py_err *pe)
{
    if (count <= 0)
        return 0.0;
    double best = c_abs(a[0], pe);
    for (int k = 1; k < count; k++)
        best = py_max(best, c_abs(a[k], pe));
    return best;
}

int linalg_max_abs_complex(int n, int m, const pycomplex *a, double *out, ModelError *err)
{
    py_err pe = {PY_OK, NULL};
    *out = max_abs_c(n * m, a, &pe);
    return model_from_py(err, &pe);
}

/* ---- solve ------------------------------------------------------------------------------- */

/* The working rows of solve: [a | b], n rows of width n + m, taken in the order of row[]. */
typedef struct {
    int n, width, row[LINALG_MAX];
    double m[LINALG_MAX * 2 * LINALG_MAX];
} RealSystem;

typedef struct {
    int n, width, row[LINALG_MAX];
    pycomplex m[LINALG_MAX * 2 * LINALG_MAX];
} ComplexSystem;

/* The elimination with partial pivoting of solve, on floats: max(range(k, n), key=abs) keeps the
 * first of equal keys (a later one must be greater). */
static int eliminate(RealSystem *s, ModelError *err)
{
    int n = s->n, width = s->width;
    for (int k = 0; k < n; k++) {
        int p = k;
        double best = fabs(s->m[s->row[k] * width + k]);
        for (int i = k + 1; i < n; i++) {
            double key = fabs(s->m[s->row[i] * width + k]);
            if (key > best)
                p = i, best = key;
        }
        if (s->m[s->row[p] * width + k] == 0.0)
            return model_fail(err, ERR_VALUE, "solve: the matrix is singular");
        int swap = s->row[k];
        s->row[k] = s->row[p], s->row[p] = swap;
        const double *pivot = s->m + s->row[k] * width;
        for (int i = k + 1; i < n; i++) {
            double *row = s->m + s->row[i] * width;
            double f = row[k] / pivot[k];
            if (f != 0.0)
                for (int j = k; j < width; j++)
                    row[j] -= f * pivot[j];
        }
    }
    return 0;
}

int linalg_solve(int n, int m, const double *a, const double *b, double *x, ModelError *err)
{
    RealSystem s;
    int rc = too_big("solve", n, m, err);
    if (rc)
        return rc;
    s.n = n, s.width = n + m;
    for (int i = 0; i < n; i++) {
        s.row[i] = i;
        for (int j = 0; j < n; j++)
            s.m[i * s.width + j] = a[i * n + j];
        for (int j = 0; j < m; j++)
            s.m[i * s.width + n + j] = b[i * m + j];
    }
    if ((rc = eliminate(&s, err)) != 0)
        return rc;
    for (int i = n - 1; i >= 0; i--) {
        const double *row = s.m + s.row[i] * s.width;
        for (int j = 0; j < m; j++) {
            double sum = row[n + j];
            for (int k = i + 1; k < n; k++)
                sum -= row[k] * x[k * m + j];
            x[i * m + j] = sum / row[i];
        }
    }
    return 0;
}

/* eliminate on complex numbers: abs is c_abs, f = m[i][k] / pivot[k] complex. */
static int eliminate_complex(ComplexSystem *s, py_err *pe, ModelError *err)
{
    int n = s->n, width = s->width;
    for (int k = 0; k < n; k++) {
        int p = k;
        double best = c_abs(s->m[s->row[k] * width + k], pe);
        for (int i = k + 1; i < n; i++) {
            double key = c_abs(s->m[s->row[i] * width + k], pe);
            if (key > best)
                p = i, best = key;
        }
        if (pe->type != PY_OK)
            return model_from_py(err, pe);
        if (is_zero(s->m[s->row[p] * width + k]))
            return model_fail(err, ERR_VALUE, "solve: the matrix is singular");
        int swap = s->row[k];
        s->row[k] = s->row[p], s->row[p] = swap;
        const pycomplex *pivot = s->m + s->row[k] * width;
        for (int i = k + 1; i < n; i++) {
            pycomplex *row = s->m + s->row[i] * width;
            pycomplex f = c_quot(row[k], pivot[k], pe);
            if (!is_zero(f))
                for (int j = k; j < width; j++)
                    row[j] = c_diff(row[j], c_prod(f, pivot[j]));
        }
    }
    return 0;
}

int linalg_solve_complex(int n, int m, const pycomplex *a, const pycomplex *b, pycomplex *x, ModelError *err)
{
    ComplexSystem s;
    py_err pe = {PY_OK, NULL};
    int rc = too_big("solve", n, m, err);
    if (rc)
        return rc;
    s.n = n, s.width = n + m;
    for (int i = 0; i < n; i++) {
        s.row[i] = i;
        for (int j = 0; j < n; j++)
            s.m[i * s.width + j] = a[i * n + j];
        for (int j = 0; j < m; j++)
            s.m[i * s.width + n + j] = b[i * m + j];
    }
    if ((rc = eliminate_complex(&s, &pe, err)) != 0)
        return rc;
    for (int i = n - 1; i >= 0; i--) {
        const pycomplex *row = s.m + s.row[i] * s.width;
        for (int j = 0; j < m; j++) {
            pycomplex sum = row[n + j];
            for (int k = i + 1; k < n; k++)
                sum = c_diff(sum, c_prod(row[k], x[k * m + j]));
            x[i * m + j] = c_quot(sum, row[i], &pe);
        }
    }
    return model_from_py(err, &pe);
}

int linalg_inv(int n, const double *a, double *out, ModelError *err)
{
    double eye[LINALG_MAX * LINALG_MAX];
    int rc = too_big("solve", n, n, err);
    if (rc)
        return rc;
    linalg_identity(n, eye);
    return linalg_solve(n, n, a, eye, out, err);
}

int linalg_inv_complex(int n, const pycomplex *a, pycomplex *out, ModelError *err)
{
    double eye[LINALG_MAX * LINALG_MAX];
    pycomplex b[LINALG_MAX * LINALG_MAX];
    int rc = too_big("solve", n, n, err);
    if (rc)
        return rc;
    linalg_identity(n, eye);
    linalg_complex(n, n, eye, b); /* the floats of identity(n), mixed with complex numbers */
    return linalg_solve_complex(n, n, a, b, out, err);
}

/* ---- the Hessenberg and Schur forms ------------------------------------------------------- */

/* _norm(x): the Euclidean norm of a complex vector, a float (sqrt cannot raise for a sum of
 * squares). */
static double norm(int n, const pycomplex *x)
{
    double total = 0.0;
    for (int i = 0; i < n; i++)
        total += x[i].re * x[i].re + x[i].im * x[i].im;
    return sqrt(total);
}

/* The Householder vector v of hessenberg's step k (len entries, rows k+1..n-1); 0 when alpha is
 * 0.0 (no reflection). */
static int householder(int n, int k, const pycomplex *h, pycomplex *v, py_err *pe)
{
    int len = n - k - 1;
    pycomplex x[LINALG_MAX];
    for (int i = 0; i < len; i++)
        x[i] = h[(k + 1 + i) * n + k];
    double alpha = norm(len, x);
    if (alpha == 0.0)
        return 0;
    if (!is_zero(x[0])) { /* phase = x[0] / abs(x[0]), complex; x[0] += phase * alpha */
        pycomplex phase = c_quotr(x[0], c_abs(x[0], pe), pe);
        x[0] = c_sum(x[0], c_prod(phase, c_real(alpha)));
    } else { /* phase = 1.0, a float: 1.0 * alpha is a float */
        x[0] = c_sum(x[0], c_real(1.0 * alpha));
    }
    double scale = norm(len, x);
    for (int i = 0; i < len; i++)
        v[i] = c_quotr(x[i], scale, pe);
    return 1;
}

/* m <- m (I - 2 v v^H) on the columns k+1..k+len of the rows of m (n x n). */
static void reflect_columns(int n, int k, int len, pycomplex *m, const pycomplex *v)
{
    for (int r = 0; r < n; r++) {
        pycomplex *row = m + r * n;
        pycomplex s = ZERO;
        for (int i = 0; i < len; i++)
            s = c_sum(s, c_prod(row[k + 1 + i], v[i]));
        for (int i = 0; i < len; i++)
            row[k + 1 + i] = c_diff(row[k + 1 + i], c_prod(c_rprod(2.0, s), c_conj(v[i])));
    }
}

int linalg_hessenberg(int n, const pycomplex *a, pycomplex *h, pycomplex *q, ModelError *err)
{
    py_err pe = {PY_OK, NULL};
    pycomplex v[LINALG_MAX];
    int rc = too_big("hessenberg", n, n, err);
    if (rc)
        return rc;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            h[i * n + j] = a[i * n + j], q[i * n + j] = i == j ? ONE : ZERO;
    for (int k = 0; k < n - 2; k++) {
        int len = n - k - 1;
        if (!householder(n, k, h, v, &pe))
            continue;
        for (int j = 0; j < n; j++) { /* h <- (I - 2 v v^H) h */
            pycomplex s = ZERO;
            for (int i = 0; i < len; i++)
                s = c_sum(s, c_prod(c_conj(v[i]), h[(k + 1 + i) * n + j]));
            for (int i = 0; i < len; i++)
                h[(k + 1 + i) * n + j] = c_diff(h[(k + 1 + i) * n + j], c_prod(c_rprod(2.0, v[i]), s));
        }
        reflect_columns(n, k, len, h, v);
        reflect_columns(n, k, len, q, v);
        for (int i = k + 2; i < n; i++)
            h[i * n + k] = ZERO;
    }
    return model_from_py(err, &pe);
}

/* _rotation(x, y): (c, s), c a float, s complex. */
static double rotation(pycomplex x, pycomplex y, pycomplex *s, py_err *pe)
{
    double ax = c_abs(x, pe); /* in the Python's order: the first error is kept */
    double ay = c_abs(y, pe);
    double r = py_hypot(ax, ay);
    if (r == 0.0) {
        *s = ZERO;
        return 1.0;
    }
    if (is_zero(x)) {
        *s = ONE;
        return 0.0;
    }
    *s = c_quotr(c_prod(c_quotr(x, c_abs(x, pe), pe), c_conj(y)), r, pe);
    return c_abs(x, pe) / r;
}

/* The last negligible subdiagonal entry of the active block ending at hi (made 0j), or 0. */
static int deflate(int n, pycomplex *t, int hi, py_err *pe)
{
    int lo = hi;
    while (lo > 0) {
        double first = c_abs(t[(lo - 1) * n + lo - 1], pe);
        double size = first + c_abs(t[lo * n + lo], pe);
        if (size == 0.0)
            size = max_abs_c(n * n, t, pe);
        if (c_abs(t[lo * n + lo - 1], pe) <= EPS * size) {
            t[lo * n + lo - 1] = ZERO;
            break;
        }
        lo -= 1;
    }
    return lo;
}

/* The shift of QR step `iterations` on the trailing 2 x 2 block at hi: exceptional every tenth,
 * else Wilkinson's. */
static pycomplex shift_of(int n, const pycomplex *t, int hi, int iterations, py_err *pe)
{
    pycomplex p = t[(hi - 1) * n + hi - 1], q = t[(hi - 1) * n + hi];
    pycomplex r = t[hi * n + hi - 1], s = t[hi * n + hi];
    if (iterations % 10 == 0)
        return c_sum(s, c_real(0.75 * c_abs(r, pe))); /* complex + float */
    pycomplex half = c_rprod(0.5, c_diff(p, s));
    pycomplex root = c_sqrt(c_sum(c_prod(half, half), c_prod(q, r)));
    if (c_prod(c_conj(half), root).re < 0.0)
        root = c_neg(root);
    pycomplex denominator = c_sum(half, root);
    return c_diff(s, !is_zero(denominator) ? c_quot(c_prod(q, r), denominator, pe) : ZERO);
}

/* Columns k, k+1 of rows 0..rows-1 of m (n x n) from the right by the rotation (c, sn). */
static void rotate_columns(int n, pycomplex *m, int rows, int k, double c, pycomplex sn, pycomplex cs)
{
    for (int i = 0; i < rows; i++) {
        pycomplex a1 = m[i * n + k], a2 = m[i * n + k + 1];
        m[i * n + k] = c_sum(c_rprod(c, a1), c_prod(cs, a2));
        m[i * n + k + 1] = c_diff(c_rprod(c, a2), c_prod(sn, a1));
    }
}

/* One implicit single-shift QR step on the active block lo..hi of t, z accumulating. */
static void qr_step(int n, pycomplex *t, pycomplex *z, int lo, int hi, pycomplex shift, py_err *pe)
{
    pycomplex x = c_diff(t[lo * n + lo], shift), y = t[(lo + 1) * n + lo];
    for (int k = lo; k < hi; k++) {
        pycomplex sn;
        double c = rotation(x, y, &sn, pe);
        pycomplex cs = c_conj(sn);
        for (int j = k - 1 > lo ? k - 1 : lo; j < n; j++) { /* rows k, k+1 from the left */
            pycomplex a1 = t[k * n + j], a2 = t[(k + 1) * n + j];
            t[k * n + j] = c_sum(c_rprod(c, a1), c_prod(sn, a2));
            t[(k + 1) * n + j] = c_diff(c_rprod(c, a2), c_prod(cs, a1));
        }
        rotate_columns(n, t, (k + 2 < hi ? k + 2 : hi) + 1, k, c, sn, cs);
        rotate_columns(n, z, n, k, c, sn, cs);
        if (k > lo)
            t[(k + 1) * n + k - 1] = ZERO;
        if (k + 1 < hi)
            x = t[(k + 1) * n + k], y = t[(k + 2) * n + k];
    }
}

int linalg_schur(int n, const pycomplex *a, pycomplex *t, pycomplex *z, ModelError *err)
{
    int rc = linalg_hessenberg(n, a, t, z, err);
    if (rc)
        return rc;
    py_err pe = {PY_OK, NULL};
    int hi = n - 1, iterations = 0;
    while (hi > 0 && pe.type == PY_OK) {
        int lo = deflate(n, t, hi, &pe);
        if (pe.type != PY_OK)
            break;
        if (lo == hi) { /* t[hi][hi] has converged */
            hi -= 1, iterations = 0;
            continue;
        }
        iterations += 1;
        if (iterations > MAX_QR_STEPS)
            return model_fail(err, ERR_ARITHMETIC, "eig: the QR iteration did not converge");
        pycomplex shift = shift_of(n, t, hi, iterations, &pe);
        if (pe.type == PY_OK)
            qr_step(n, t, z, lo, hi, shift, &pe);
    }
    if (pe.type != PY_OK)
        return model_from_py(err, &pe);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < i; j++)
            t[i * n + j] = ZERO;
    return 0;
}

/* ---- eigenvalues and eigenvectors --------------------------------------------------------- */

/* Column k of eig's v: t y = lam_k y by back-substitution, then z y of unit norm. */
static void eigenvector(int n, const pycomplex *t, const pycomplex *z, int k, double smallest, pycomplex *v,
                        py_err *pe)
{
    pycomplex y[LINALG_MAX], x[LINALG_MAX];
    pycomplex lam = t[k * n + k];
    for (int i = 0; i < n; i++)
        y[i] = ZERO;
    y[k] = ONE;
    for (int j = k - 1; j >= 0; j--) {
        pycomplex s = ZERO;
        for (int m = j + 1; m <= k; m++)
            s = c_sum(s, c_prod(t[j * n + m], y[m]));
        pycomplex d = c_diff(t[j * n + j], lam);
        if (c_abs(d, pe) < smallest) /* d = smallest, a float: -s / d is complex / float */
            y[j] = c_quotr(c_neg(s), smallest, pe);
        else
            y[j] = c_quot(c_neg(s), d, pe);
    }
    for (int i = 0; i < n; i++)
        x[i] = linalg_dot_complex(k + 1, z + i * n, y);
    double scale = norm(n, x);
    for (int i = 0; i < n; i++)
        v[i * n + k] = c_quotr(x[i], scale, pe);
}

int linalg_eig(int n, const pycomplex *a, pycomplex *lam, pycomplex *v, ModelError *err)
{
    pycomplex t[LINALG_MAX * LINALG_MAX], z[LINALG_MAX * LINALG_MAX];
    int rc = linalg_schur(n, a, t, z, err);
    if (rc)
        return rc;
    py_err pe = {PY_OK, NULL};
    for (int k = 0; k < n; k++)
        lam[k] = t[k * n + k];
    double smallest = py_max(EPS * max_abs_c(n * n, t, &pe), 1e-300);
    for (int k = 0; k < n && pe.type == PY_OK; k++)
        eigenvector(n, t, z, k, smallest, v, &pe);
    return model_from_py(err, &pe);
}

int linalg_eigvals(int n, const pycomplex *a, pycomplex *lam, ModelError *err)
{
    pycomplex t[LINALG_MAX * LINALG_MAX], z[LINALG_MAX * LINALG_MAX];
    int rc = linalg_schur(n, a, t, z, err);
    if (rc)
        return rc;
    for (int k = 0; k < n; k++)
        lam[k] = t[k * n + k];
    return 0;
}

/* The order of _nans_last in linalg.py: ascending, NaNs after every number. */
static int ascending_nans_last(double a, double b)
{
    return !isnan(a) && (isnan(b) || a < b);
}

/* sorted(x, key=_nans_last): a stable binary insertion sort. The order is a strict weak order (equal
 * values such as 0.0 and -0.0 keep their places), so any stable sort gives Python's result. */
static void sort_floats(int n, double *x)
{
    for (int start = 1; start < n; start++) {
        double pivot = x[start];
        int l = 0, r = start;
        while (l < r) {
            int p = l + ((r - l) >> 1);
            if (ascending_nans_last(pivot, x[p]))
                r = p;
            else
                l = p + 1;
        }
        for (int p = start; p > l; p--)
            x[p] = x[p - 1];
        x[l] = pivot;
    }
}

/* One cyclic sweep of Jacobi rotations over the pairs (p, q) of m (n x n). */
static void jacobi_sweep(int n, double *m)
{
    for (int p = 0; p < n - 1; p++)
        for (int q = p + 1; q < n; q++) {
            if (m[p * n + q] == 0.0)
                continue;
            double theta = (m[q * n + q] - m[p * n + p]) / (2.0 * m[p * n + q]);
            double t = py_copysign(1.0, theta) / (fabs(theta) + sqrt(theta * theta + 1.0));
            double c = 1.0 / sqrt(t * t + 1.0);
            double s = t * c;
            for (int k = 0; k < n; k++) { /* columns p, q, then rows p, q: m <- J' m J */
                double mkp = m[k * n + p], mkq = m[k * n + q];
                m[k * n + p] = c * mkp - s * mkq, m[k * n + q] = s * mkp + c * mkq;
            }
            for (int k = 0; k < n; k++) {
                double mpk = m[p * n + k], mqk = m[q * n + k];
                m[p * n + k] = c * mpk - s * mqk, m[q * n + k] = s * mpk + c * mqk;
            }
            m[p * n + q] = m[q * n + p] = 0.0;
        }
}

int linalg_eigvalsh(int n, const double *a, double *out, ModelError *err)
{
    double m[LINALG_MAX * LINALG_MAX];
    int rc = too_big("eigvalsh", n, n, err);
    if (rc)
        return rc;
    for (int k = 0; k < n * n; k++)
        m[k] = a[k];
    for (int sweep = 0; sweep < MAX_JACOBI_SWEEPS; sweep++) {
        double off = 0.0, diagonal = 0.0;
        for (int i = 0; i < n; i++)
            for (int j = i + 1; j < n; j++)
                off += m[i * n + j] * m[i * n + j];
        for (int i = 0; i < n; i++)
            diagonal += m[i * n + i] * m[i * n + i];
        if (off <= (EPS * EPS) * diagonal || off == 0.0) {
            for (int i = 0; i < n; i++)
                out[i] = m[i * n + i];
            sort_floats(n, out);
            return 0;
        }
        jacobi_sweep(n, m);
    }
    return model_fail(err, ERR_ARITHMETIC, "eigvalsh: the Jacobi iteration did not converge");
}
