/* lq_bench REPEAT q_ball q_board q_psi r_mu [q_ball ...]: the LQ design (LqWeights_gains: two
 * CARE solutions) of each set of weights, all of them REPEAT times; then each design's gains K+
 * and K- as 16 C99 hex floats on a line, or "error KIND MESSAGE". For measuring the C design's
 * cost (valgrind --tool=callgrind: REPEAT 1 less REPEAT 0) and, in tests/cmodel/test_c_lq.py,
 * checking that what it measures is the Python's design. Test code, not the model. */
#include <stdio.h>
#include <stdlib.h>

#include "lq.h"

#define MAX_DESIGNS 64

int main(int argc, char **argv)
{
    LqWeights w[MAX_DESIGNS];
    double k[MAX_DESIGNS][16];
    int rc[MAX_DESIGNS];
    static ModelError err[MAX_DESIGNS]; /* a test program's: 64 KiB off the stack */
    int designs = (argc - 2) / 4;
    if (argc < 6 || (argc - 2) % 4 != 0 || designs > MAX_DESIGNS) {
        fprintf(stderr, "usage: %s REPEAT q_ball q_board q_psi r_mu [...] (at most %d designs)\n", argv[0], MAX_DESIGNS);
        return 2;
    }
    long repeat = strtol(argv[1], NULL, 10);
    for (int d = 0; d < designs; d++) {
        char **v = argv + 2 + 4 * d;
        w[d] = (LqWeights){strtod(v[0], NULL), strtod(v[1], NULL), strtod(v[2], NULL), strtod(v[3], NULL)};
        rc[d] = -1;
    }
    for (long r = 0; r < repeat; r++)
        for (int d = 0; d < designs; d++)
            rc[d] = LqWeights_gains(&w[d], k[d], k[d] + 8, &err[d]);
    for (int d = 0; d < designs && repeat > 0; d++) {
        if (rc[d] != 0) {
            printf("error %d %s\n", rc[d], err[d].message);
            continue;
        }
        for (int j = 0; j < 16; j++)
            printf(j < 15 ? "%a " : "%a\n", k[d][j]);
    }
    return 0;
}
