/* linalg.h: dense linear algebra on small matrices, the mirror of model/linalg.py (README.md).
 *
 * A matrix of n rows and m columns is n * m entries in a caller's array, row after row: entry
 * (i, j) is a[i * m + j]. A vector of n entries is n entries. Sizes are 1 to LINALG_MAX (16: the
 * Lyapunov system of lq has 4^2 unknowns); nothing is allocated, and an output may not share an
 * array with an input unless its comment says so.
 *
 * Real and complex: where the Python works on floats the function takes doubles; where it works
 * on Python complex numbers it takes pycomplex (compat.h) and computes each operation as CPython
 * does, in the Python's order, so that the bits are the same. A float that the Python mixes with a
 * complex number is made complex first, as CPython 3.11-3.13 do (compat.h c_real), so a float
 * argument of a complex function is passed as c_real(x): `linalg_complex` makes a real matrix so,
 * as complex(x) does (hessenberg, and so eig and eigvals, make their input complex that way).
 *
 * Errors: the functions that can fail return 0 or the ErrorKind of the exception the Python raises
 * (errors.h), with its message: ValueError "solve: the matrix is singular", ArithmeticError "eig:
 * the QR iteration did not converge" and "eigvalsh: the Jacobi iteration did not converge", and
 * what a complex operation raises in CPython (OverflowError "absolute value too large" of abs(z),
 * ZeroDivisionError "complex division by zero", both ArithmeticError). A size over LINALG_MAX is
 * refused with a ValueError of the C alone (the Python has no bound).
 */
#ifndef BALLPLATE_LINALG_H
#define BALLPLATE_LINALG_H

#include "compat.h"
#include "errors.h"

#define LINALG_MAX 16 /* the largest n (rows and columns) of a matrix here */

#define EPS 0x1p-52          /* the spacing of floats at 1 (2.0**-52) */
#define MAX_QR_STEPS 30      /* QR steps allowed per eigenvalue before the iteration gives up */
#define MAX_JACOBI_SWEEPS 30 /* Jacobi sweeps allowed */

/* complex(x) of each entry of a real n x m matrix: (x, 0.0). */
void linalg_complex(int n, int m, const double *a, pycomplex *out);

/* identity(n): the n x n identity (1.0 and 0.0). */
void linalg_identity(int n, double *out);

/* transpose(a) of an n x m matrix: out is m x n. */
void linalg_transpose(int n, int m, const double *a, double *out);

/* dot(x, y) of floats: x_0 y_0 + x_1 y_1 + ..., accumulated left to right from 0.0. */
double linalg_dot(int n, const double *x, const double *y);

/* dot(x, y) of complex vectors (no conjugation), from 0.0 (which the first sum makes complex). */
pycomplex linalg_dot_complex(int n, const pycomplex *x, const pycomplex *y);

/* matvec(a, x): a (n x m) times x (m): out (n). */
void linalg_matvec(int n, int m, const double *a, const double *x, double *out);

/* matmul(a, b): a (n x m) times b (m x p): out (n x p), each entry a dot of floats. */
void linalg_matmul(int n, int m, int p, const double *a, const double *b, double *out);

/* add(a, b, scale): a + scale b of n x m matrices (out may be a or b). */
void linalg_add(int n, int m, const double *a, const double *b, double scale, double *out);

/* max_abs(a) of floats: the largest |a_ij| as Python's max() finds it (a NaN first stays, a NaN
 * later is passed over), 0.0 for an empty matrix. */
double linalg_max_abs(int n, int m, const double *a);

/* max_abs(a) of complex entries (abs is c_abs): into *out; OverflowError of abs. */
int linalg_max_abs_complex(int n, int m, const pycomplex *a, double *out, ModelError *err);

/* solve(a, b) of floats: x (n x m) with a x = b for a (n x n) and b (n x m; a vector is m = 1), by
 * Gaussian elimination with partial pivoting. x may be b. ValueError when a is singular. */
int linalg_solve(int n, int m, const double *a, const double *b, double *x, ModelError *err);

/* solve(a, b) of a complex a (every entry a Python complex) and b complex or float (c_real). */
int linalg_solve_complex(int n, int m, const pycomplex *a, const pycomplex *b, pycomplex *x, ModelError *err);

/* inv(a): solve(a, identity(n)), of floats and of a complex a. */
int linalg_inv(int n, const double *a, double *out, ModelError *err);
int linalg_inv_complex(int n, const pycomplex *a, pycomplex *out, ModelError *err);

/* hessenberg(a): h upper Hessenberg and q unitary, a = q h q^H (n x n each), by Householder
 * reflections. */
int linalg_hessenberg(int n, const pycomplex *a, pycomplex *h, pycomplex *q, ModelError *err);

/* schur(a): t upper triangular and z unitary, a = z t z^H; ArithmeticError "eig: the QR iteration
 * did not converge". */
int linalg_schur(int n, const pycomplex *a, pycomplex *t, pycomplex *z, ModelError *err);

/* eig(a): the eigenvalues lam (n) and the eigenvectors, the columns of v (n x n). */
int linalg_eig(int n, const pycomplex *a, pycomplex *lam, pycomplex *v, ModelError *err);

/* eigvals(a): the eigenvalues (n), the diagonal of the Schur form. */
int linalg_eigvals(int n, const pycomplex *a, pycomplex *lam, ModelError *err);

/* eigvalsh(a): the eigenvalues (n) of a real symmetric matrix, ascending as Python's sorted()
 * orders them; ArithmeticError "eigvalsh: the Jacobi iteration did not converge". */
int linalg_eigvalsh(int n, const double *a, double *out, ModelError *err);

#endif /* BALLPLATE_LINALG_H */
