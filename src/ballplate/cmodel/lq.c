/* lq.c: model/lq.py in C (lq.h), on linalg.c. */
#include "lq.h"

#include <math.h>
#include <string.h>

#include "linalg.h"

/* Time-state form, eq. 20 */
static const double A[LQ_STATES * LQ_STATES] = {
    0.0, -0.5, 0.0, 0.0, /* */
    0.5, 0.0,  0.0, 0.0, /* */
    0.0, 0.0,  0.0, 0.0, /* */
    0.0, 0.0,  0.0, 0.0,
};
static const double B[LQ_STATES * LQ_INPUTS] = {
    -0.5, 0.0,  /* */
    0.0,  -0.5, /* */
    1.0,  0.0,  /* */
    0.0,  1.0,
};
/* psi = (xb, yb) + (xe - xg, ye - yg)/2 is moved only by rotating the board */
static const double C_PSI[LQ_INPUTS * LQ_STATES] = {
    1.0, 0.0, 0.5, 0.0, /* */
    0.0, 1.0, 0.0, 0.5,
};

#define SQUARE (CARE_MAX_STATES * CARE_MAX_STATES) /* entries of care's n x n matrices */
#define WIDE (CARE_MAX_STATES * CARE_MAX_INPUTS)   /* entries of b, b' and R^-1 b' */

/* math.log2(x) of a float (Modules/mathmodule.c: loghelper -> math_1(m_log2), which cannot
 * overflow): ValueError "math domain error" for x <= 0 and -inf. Here because compat.h has no
 * log2; glibc's log2 is the one CPython calls. */
static double log2_of(double x, py_err *err)
{
    if (isnan(x) || (x > 0.0 && isinf(x)))
        return x;
    if (x > 0.0)
        return log2(x);
    if (err && err->type == PY_OK)
        err->type = PY_VALUE_ERROR, err->message = "math domain error";
    return x == 0.0 ? -INFINITY : NAN;
}

void LqWeights_matrices(const LqWeights *w, double *Q, double *R)
{
    const double diagonal[LQ_STATES] = {w->q_ball, w->q_ball, w->q_board, w->q_board};
    double ct[LQ_STATES * LQ_INPUTS], psi[LQ_STATES * LQ_STATES];
    linalg_transpose(LQ_INPUTS, LQ_STATES, C_PSI, ct);
    linalg_matmul(LQ_STATES, LQ_INPUTS, LQ_STATES, ct, C_PSI, psi);
    for (int i = 0; i < LQ_STATES; i++)
        for (int j = 0; j < LQ_STATES; j++)
            Q[i * LQ_STATES + j] = (i == j ? diagonal[i] : 0.0) + w->q_psi * psi[i * LQ_STATES + j];
    R[0] = w->r_mu, R[1] = 0.0, R[2] = 0.0, R[3] = w->r_mu;
}

int LqWeights_gains(const LqWeights *w, double *k_plus, double *k_minus, ModelError *err)
{
    double Q[LQ_STATES * LQ_STATES], R[LQ_INPUTS * LQ_INPUTS];
    ModelError inner;
    LqWeights_matrices(w, Q, R);
    int rc = lq_gains(Q, R, k_plus, k_minus, &inner);
    if (rc == ERR_VALUE) /* except ValueError: raise ValueError(...) from None */
        return model_fail(err, ERR_VALUE, "LQ weights q_ball = {r}, q_board = {r}, q_psi = {r}, r_mu = {r}: {s}",
                          w->q_ball, w->q_board, w->q_psi, w->r_mu, inner.message);
    if (rc && err)
        *err = inner;
    return rc;
}

/* _residual(a, g, Q, P): a' P + P a - P g P + Q. */
static void residual(int n, const double *a, const double *g, const double *Q, const double *P, double *out)
{
    double at[SQUARE], ap[SQUARE], pa[SQUARE], pg[SQUARE], pgp[SQUARE];
    linalg_transpose(n, n, a, at);
    linalg_matmul(n, n, n, at, P, ap);
    linalg_matmul(n, n, n, P, a, pa);
    linalg_matmul(n, n, n, P, g, pg);
    linalg_matmul(n, n, n, pg, P, pgp);
    for (int k = 0; k < n * n; k++)
        out[k] = ap[k] + pa[k] - pgp[k] + Q[k];
}

/* _lyapunov(m, w): X with m' X + X m + w = 0, from its n^2 x n^2 linear system (the ValueError of
 * solve when it is singular). */
static int lyapunov(int n, const double *m, const double *w, double *X, ModelError *err)
{
    double system[LINALG_MAX * LINALG_MAX], rhs[LINALG_MAX], x[LINALG_MAX];
    int nn = n * n;
    for (int k = 0; k < nn * nn; k++)
        system[k] = 0.0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double *row = system + (i * n + j) * nn;
            for (int k = 0; k < n; k++) {
                row[k * n + j] += m[k * n + i]; /* (m' X)_ij */
                row[i * n + k] += m[k * n + j]; /* (X m)_ij */
            }
        }
    for (int k = 0; k < nn; k++)
        rhs[k] = -w[k];
    int rc = linalg_solve(nn, 1, system, rhs, x, err);
    if (rc)
        return rc;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            X[i * n + j] = 0.5 * (x[i * n + j] + x[j * n + i]);
    return 0;
}

int lq_balance(int n, const double *Q, const double *g, double *s, ModelError *err)
{
    double q = linalg_max_abs(n, n, Q), r = linalg_max_abs(n, n, g);
    *s = 1.0;
    if (q == 0.0 || r == 0.0)
        return 0;
    double ratio = q / r;
    if (1.0 / BALANCE_BAND <= ratio && ratio <= BALANCE_BAND)
        return 0;
    py_err pe = {PY_OK, NULL};
    double l = log2_of(ratio, &pe);
    int64_t k = pe.type == PY_OK ? py_round(0.5 * l, &pe) : 0;
    if (pe.type == PY_OK)
        *s = py_pow(2.0, (double)k, &pe); /* 2.0 ** an int: the int made a float (exact here) */
    return model_from_py(err, &pe);
}

/* g = b R^-1 b' (n x n) of care. */
static int coupling(int n, int m, const double *b, const double *R, double *g, ModelError *err)
{
    double bt[WIDE], rb[WIDE];
    linalg_transpose(n, m, b, bt);
    int rc = linalg_solve(m, n, R, bt, rb, err);
    if (rc)
        return rc;
    linalg_matmul(n, m, n, b, rb, g);
    return 0;
}

/* The Hamiltonian [[a, -g s], [-Q / s, -a']] (2n x 2n), its floats made complex as hessenberg
 * makes them. */
static void hamiltonian(int n, const double *a, const double *g, const double *Q, double s, pycomplex *h)
{
    int w = 2 * n;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            h[i * w + j] = c_real(a[i * n + j]);
            h[i * w + n + j] = c_real(-g[i * n + j] * s);
            h[(n + i) * w + j] = c_real(-Q[i * n + j] / s); /* s is a power of 2, never 0 */
            h[(n + i) * w + n + j] = c_real(-a[j * n + i]);
        }
}

/* eig of the Hamiltonian: its ArithmeticError (no convergence, abs() overflowing, a division by
 * zero) is care's ValueError "LQ design: ...". */
static int hamiltonian_eig(int n2, const pycomplex *h, pycomplex *lam, pycomplex *vec, ModelError *err)
{
    ModelError inner;
    int rc = linalg_eig(n2, h, lam, vec, &inner);
    if (rc == ERR_ARITHMETIC)
        return model_fail(err, ERR_VALUE, "LQ design: {s}", inner.message);
    if (rc && err)
        *err = inner;
    return rc;
}

/* P = s U2 U1^-1 (symmetrised) from the Hamiltonian's eigenvectors of its stable eigenvalues;
 * ValueError when there are not n of them or one is within SLOWEST_POLE of the axis. */
static int stable_solution(int n, const double *a, const double *g, const double *Q, double s, double *P,
                           ModelError *err)
{
    pycomplex h[4 * SQUARE], lam[2 * CARE_MAX_STATES], vec[4 * SQUARE];
    pycomplex u1t[SQUARE], u2t[SQUARE], pt[SQUARE];
    int stable[2 * CARE_MAX_STATES], count = 0, slow = 0, w = 2 * n;
    hamiltonian(n, a, g, Q, s, h);
    int rc = hamiltonian_eig(w, h, lam, vec, err);
    if (rc)
        return rc;
    for (int k = 0; k < w; k++) {
        if (lam[k].re < -SLOWEST_POLE)
            stable[count++] = k;
        if (fabs(lam[k].re) <= SLOWEST_POLE)
            slow = 1;
    }
    if (count != n || slow)
        return model_fail(err, ERR_VALUE,
                          "LQ design: the closed loop would have a pole with |Re| <= {g} per rad of tau (the "
                          "Hamiltonian's eigenvalue nearest the imaginary axis): no stabilising solution (Q leaves a "
                          "mode of A unobserved, or (A, B) is not stabilisable), or one too slow to converge in any "
                          "excursion",
                          SLOWEST_POLE);
    for (int r = 0; r < n; r++)
        for (int i = 0; i < n; i++) { /* U1', U2' */
            u1t[r * n + i] = vec[i * w + stable[r]];
            u2t[r * n + i] = vec[(n + i) * w + stable[r]];
        }
    if ((rc = linalg_solve_complex(n, n, u1t, u2t, pt, err)) != 0) /* (U2 U1^-1)' */
        return rc;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            P[i * n + j] = s * (0.5 * (pt[j * n + i].re + pt[i * n + j].re));
    return 0;
}

/* One Newton-Kleinman step from P, kept when it lowers the residual; then the residual check. */
static int polish(int n, const double *a, const double *g, const double *Q, double *P, ModelError *err)
{
    double r[SQUARE], closed[SQUARE], pg[SQUARE], pgp[SQUARE], w[SQUARE], polished[SQUARE];
    residual(n, a, g, Q, P, r);
    double error = linalg_max_abs(n, n, r);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double column[CARE_MAX_STATES];
            for (int k = 0; k < n; k++)
                column[k] = P[k * n + j];
            closed[i * n + j] = a[i * n + j] - linalg_dot(n, g + i * n, column);
        }
    linalg_matmul(n, n, n, P, g, pg);
    linalg_matmul(n, n, n, pg, P, pgp);
    for (int k = 0; k < n * n; k++)
        w[k] = Q[k] + pgp[k];
    if (lyapunov(n, closed, w, polished, NULL) == 0) { /* else a singular system (ValueError): no polish */
        residual(n, a, g, Q, polished, r);
        double polished_error = linalg_max_abs(n, n, r);
        if (polished_error < error) {
            memcpy(P, polished, sizeof(double) * (size_t)(n * n));
            error = polished_error;
        }
    }
    linalg_matmul(n, n, n, P, g, pg);
    linalg_matmul(n, n, n, pg, P, pgp);
    double size = py_max(linalg_max_abs(n, n, Q), linalg_max_abs(n, n, pgp));
    if (!(error <= RESIDUAL_TOL * size))
        return model_fail(err, ERR_VALUE,
                          "LQ design: the Riccati equation is solved only to a residual of {.3g} against terms of "
                          "{.3g}: the weights make it too ill-conditioned to solve accurately",
                          error, size);
    return 0;
}

int lq_care(int n, int m, const double *a, const double *b, const double *Q, const double *R, double *P,
            ModelError *err)
{
    double g[SQUARE], s;
    int rc;
    if (n < 1 || m < 1 || n > CARE_MAX_STATES || m > CARE_MAX_INPUTS)
        return model_fail(err, ERR_VALUE, "care: at most {d} states and {d} inputs here, got {d} and {d}",
                          (long long)CARE_MAX_STATES, (long long)CARE_MAX_INPUTS, (long long)n, (long long)m);
    if ((rc = coupling(n, m, b, R, g, err)) != 0 || (rc = lq_balance(n, Q, g, &s, err)) != 0)
        return rc;
    if ((rc = stable_solution(n, a, g, Q, s, P, err)) != 0)
        return rc;
    return polish(n, a, g, Q, P, err);
}

/* Whether m (n x n) is symmetric as numpy.allclose(m, m') finds it. */
static int symmetric(int n, const double *m)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            if (fabs(m[i * n + j] - m[j * n + i]) > 1e-8 + 1e-5 * fabs(m[j * n + i]))
                return 0;
    return 1;
}

/* lq_gains' checks of Q and R (their shapes are the C's types). */
static int check_weights(const double *Q, const double *R, ModelError *err)
{
    double q[LQ_STATES], r[LQ_INPUTS];
    for (int k = 0; k < LQ_STATES * LQ_STATES + LQ_INPUTS * LQ_INPUTS; k++)
        if (!isfinite(k < LQ_STATES * LQ_STATES ? Q[k] : R[k - LQ_STATES * LQ_STATES]))
            return model_fail(err, ERR_VALUE, "LQ weights must be finite");
    if (!symmetric(LQ_STATES, Q) || !symmetric(LQ_INPUTS, R))
        return model_fail(err, ERR_VALUE, "LQ weights Q and R must be symmetric");
    int rc = linalg_eigvalsh(LQ_STATES, Q, q, err);
    if (rc || (rc = linalg_eigvalsh(LQ_INPUTS, R, r, err)) != 0)
        return rc;
    if (q[0] < 0.0 || r[0] <= 0.0)
        return model_fail(err, ERR_VALUE,
                          "LQ weights: Q must be positive semidefinite (smallest eigenvalue {.3g}) "
                          "and R positive definite (smallest eigenvalue {.3g})",
                          q[0], r[0]);
    return 0;
}

int lq_gains(const double *Q, const double *R, double *k_plus, double *k_minus, ModelError *err)
{
    double minus_a[LQ_STATES * LQ_STATES], minus_b[LQ_STATES * LQ_INPUTS], bt[LQ_INPUTS * LQ_STATES];
    double P[LQ_STATES * LQ_STATES], btp[LQ_INPUTS * LQ_STATES];
    int rc = check_weights(Q, R, err);
    if (rc)
        return rc;
    for (int k = 0; k < LQ_STATES * LQ_STATES; k++)
        minus_a[k] = -A[k];
    for (int k = 0; k < LQ_STATES * LQ_INPUTS; k++)
        minus_b[k] = -B[k];
    linalg_transpose(LQ_STATES, LQ_INPUTS, B, bt);
    if ((rc = lq_care(LQ_STATES, LQ_INPUTS, A, B, Q, R, P, err)) != 0)
        return rc;
    linalg_matmul(LQ_INPUTS, LQ_STATES, LQ_STATES, bt, P, btp);
    if ((rc = linalg_solve(LQ_INPUTS, LQ_STATES, R, btp, k_plus, err)) != 0)
        return rc;
    linalg_transpose(LQ_STATES, LQ_INPUTS, minus_b, bt);
    if ((rc = lq_care(LQ_STATES, LQ_INPUTS, minus_a, minus_b, Q, R, P, err)) != 0)
        return rc;
    linalg_matmul(LQ_INPUTS, LQ_STATES, LQ_STATES, bt, P, btp);
    return linalg_solve(LQ_INPUTS, LQ_STATES, R, btp, k_minus, err);
}

void lq_closed_loop(const double *k, double *out)
{
    double bk[LQ_STATES * LQ_STATES];
    linalg_matmul(LQ_STATES, LQ_INPUTS, LQ_STATES, B, k, bk);
    for (int i = 0; i < LQ_STATES * LQ_STATES; i++)
        out[i] = A[i] - bk[i];
}

int lq_closed_loop_poles(const double *k_plus, const double *k_minus, pycomplex *plus, pycomplex *minus,
                         ModelError *err)
{
    double loop[LQ_STATES * LQ_STATES], minus_loop[LQ_STATES * LQ_STATES];
    pycomplex c[LQ_STATES * LQ_STATES];
    lq_closed_loop(k_minus, minus_loop);
    for (int k = 0; k < LQ_STATES * LQ_STATES; k++)
        minus_loop[k] = -minus_loop[k];
    lq_closed_loop(k_plus, loop);
    linalg_complex(LQ_STATES, LQ_STATES, loop, c);
    int rc = linalg_eigvals(LQ_STATES, c, plus, err);
    if (rc)
        return rc;
    linalg_complex(LQ_STATES, LQ_STATES, minus_loop, c);
    return linalg_eigvals(LQ_STATES, c, minus, err);
}
