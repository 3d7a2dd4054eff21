/* The tests' entry points to lq.c's static functions (_residual and _lyapunov of lq.py), and the
 * sizes of the structs that tests/helpers/lq_cases.py restates for ctypes. lq.c is included, not
 * compiled apart. Test code, not the model. */
#include <stddef.h>

#include "lq.c"

void h_residual(int n, const double *a, const double *g, const double *Q, const double *P, double *out)
{
    residual(n, a, g, Q, P, out);
}

int h_lyapunov(int n, const double *m, const double *w, double *X, ModelError *err)
{
    return lyapunov(n, m, w, X, err);
}

/* sizeof(pycomplex), sizeof(ModelError), offsetof(ModelError, message), sizeof(LqWeights). */
size_t h_layout(int which)
{
    switch (which) {
    case 0: return sizeof(pycomplex);
    case 1: return sizeof(ModelError);
    case 2: return offsetof(ModelError, message);
    default: return sizeof(LqWeights);
    }
}
