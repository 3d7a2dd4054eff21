/* lq.h: the time-state form (eq. 20) and its LQ design, the mirror of model/lq.py (README.md).
 *
 * Matrices are as in linalg.h: n rows of m entries in a caller's array, row after row. The
 * time-state form has 4 states xi and 2 inputs (mu1, mu2): Q is 4 x 4, R 2 x 2, a gain K 2 x 4.
 * A, B and C_PSI are lq.c's tables (static); closed_loop(K) of a zero gain is A.
 *
 * The functions that can fail return 0 or the ErrorKind of the Python's exception, with its
 * message (errors.h): the refusals of care and lq_gains are ValueErrors; an ArithmeticError of
 * linalg (eigvalsh's Jacobi iteration, abs() overflowing) passes as the Python lets it pass.
 */
#ifndef BALLPLATE_LQ_H
#define BALLPLATE_LQ_H

#include "compat.h"
#include "errors.h"

#define LQ_STATES 4 /* xi = (xb, yb, xe - xg, ye - yg) */
#define LQ_INPUTS 2 /* (mu1, mu2) */

#define CARE_MAX_STATES 4 /* care's n: its Lyapunov system has n^2 <= LINALG_MAX unknowns */
#define CARE_MAX_INPUTS 4 /* care's m */

#define RESIDUAL_TOL 1e-10 /* largest |Riccati residual|, relative to the size of its terms Q and P g P */
#define BALANCE_BAND 0x1p8 /* 2.0**8: |Q| and |g| within this factor: the Hamiltonian is not rescaled */
#define SLOWEST_POLE 1e-3  /* per rad of tau: a Hamiltonian eigenvalue with |Re| at or below is refused */

/* The scalar LQ weights (dimensionless): Q = diag(q_ball I, q_board I) + q_psi C_psi' C_psi,
 * R = r_mu I. Their ranges are checked where an LqWeights is made, not here. */
typedef struct {
    double q_ball;
    double q_board;
    double q_psi;
    double r_mu;
} LqWeights;

/* LqWeights.matrices(): Q (4 x 4) and R (2 x 2). */
void LqWeights_matrices(const LqWeights *w, double *Q, double *R);

/* LqWeights.gains(): lq_gains of the weights' matrices, K+ and K- (2 x 4 each); a ValueError's
 * message is prefixed "LQ weights q_ball = ..., r_mu = ...: ", other errors pass as they are. */
int LqWeights_gains(const LqWeights *w, double *k_plus, double *k_minus, ModelError *err);

/* balance(Q, g) of n x n matrices: the power of 2 s into *s; the ValueError or OverflowError of
 * math.log2, round() and 2.0 ** k where |Q| / |g| is 0, infinite or NaN. */
int lq_balance(int n, const double *Q, const double *g, double *s, ModelError *err);

/* care(a, b, Q, R): the stabilising solution P (n x n) of a' P + P a - P b R^-1 b' P + Q = 0, for a
 * (n x n), b (n x m), Q (n x n), R (m x m); n <= CARE_MAX_STATES, m <= CARE_MAX_INPUTS (a ValueError
 * of the C alone). ValueError "LQ design: ..." as the Python refuses. */
int lq_care(int n, int m, const double *a, const double *b, const double *Q, const double *R, double *P,
            ModelError *err);

/* lq_gains(Q, R): K+ and K- (2 x 4 each) for tau increasing and decreasing; ValueError when Q or R
 * is not finite, not symmetric, Q not positive semidefinite or R not positive definite. */
int lq_gains(const double *Q, const double *R, double *k_plus, double *k_minus, ModelError *err);

/* closed_loop(k): A - B K (4 x 4) of a gain K (2 x 4). */
void lq_closed_loop(const double *k, double *out);

/* closed_loop_poles(k_plus, k_minus): the eigenvalues of A - B K+ and of -(A - B K-) (4 each). */
int lq_closed_loop_poles(const double *k_plus, const double *k_minus, pycomplex *plus, pycomplex *minus,
                         ModelError *err);

#endif /* BALLPLATE_LQ_H */
