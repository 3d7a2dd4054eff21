/* schedule.h: safe predictive scheduling of the time-state phases, the mirror of
 * model/schedule.py (README.md).
 *
 * A 4-vector xi is double[4]; a gain K (2 x 4) and a 4 x 4 matrix are rows in a flat array, as in
 * linalg.h; eigenvalues and eigenvectors are Python complex numbers (pycomplex). The functions that
 * can fail return 0 or the ErrorKind of the Python's exception with its message (errors.h).
 *
 * The bound on a predicted path (SCHEDULE_MAX_ROWS): predict makes the outbound phase on a grid of
 * `grid` rad up to the turn, and the return on one of |tau_turn| / grid + 1 points. Where the
 * controller calls it (grid = Limits.grid, 0.02 rad, internal; |tau0| <= timestate's ANGLE_LIMIT
 * 1000 rad; the outbound phase turning by tau_max or, for tau_max inf, by HORIZON = 8 pi) a phase
 * has at most (1000 + tau_max) / 0.02 + 2 rows, and at most (1000 + reach) / 0.02 + 2 where the
 * landing is certainly small sooner (`reach`). 65536 rows a phase are 1310 rad of progress: every
 * |tau0| up to ANGLE_LIMIT with tau_max up to 310 rad (the default is 4 pi). A path that needs more
 * is refused (ValueError of the C alone, naming the bound), where the Python would go on (the Python
 * has no bound: for a non-decaying design and a huge tau_max it never ends). `plan` streams its
 * candidates' paths (it stores none: each row is checked as it is made, in the Python's order) and
 * refuses the same paths.
 */
#ifndef BALLPLATE_SCHEDULE_H
#define BALLPLATE_SCHEDULE_H

#include <stdbool.h>
#include <stdint.h>

#include "compat.h"
#include "errors.h"
#include "lq.h"
#include "pantograph.h"

#define FAMILY_SIZE 9                 /* designs in FAMILY */
#define SCHEDULE_MAX_ROWS 65536       /* rows of one phase of a predicted path (see above) */
#define PATH_ROWS (2 * SCHEDULE_MAX_ROWS)
#define HORIZON (8.0 * 3.141592653589793) /* rad of outbound progress predicted when tau_max is inf */

/* schedule.FAMILY: the default family, gentlest first. */
static const LqWeights FAMILY[FAMILY_SIZE] = {
    {1.0, 2.0, 8.0, 1.0},  {1.0, 2.0, 10.0, 1.0},  {1.0, 1.5, 8.0, 1.0},
    {1.0, 1.25, 8.0, 1.0}, {1.0, 1.5, 10.0, 1.0},  {1.0, 1.25, 10.0, 1.0},
    {1.0, 1.0, 10.0, 1.0}, {1.0, 1.5, 14.0, 1.0},  {1.0, 1.0, 14.0, 1.0},
};

/* schedule.Limits (the per-field ranges are checked where the parameters are read). */
typedef struct {
    double safe_margin;      /* 1 */
    double board_half_width; /* m */
    double ball_edge;        /* m */
    double max_joint_speed;  /* rad/s */
    double max_board_speed;  /* m/s */
    double grid;             /* rad (internal) */
} Limits;

/* schedule.ball_edge_within_board, Limits' rule: 0, or ERR_VALUE with the Python's message. */
int schedule_ball_edge_within_board(const Limits *limits, ModelError *err);

/* schedule.Modes: expm(F s) x of a 4 x 4 F from its eigen-decomposition F = V diag(lam) V^-1. */
typedef struct {
    pycomplex lam[4];
    pycomplex v[16];    /* V, rows */
    pycomplex vinv[16]; /* V^-1, rows */
    double v_norm;      /* |V| (Frobenius) */
    double vinv_norm;   /* |V^-1| (Frobenius) */
    double gain;        /* |V| |V^-1| */
} Modes;

/* Modes(F): the errors of linalg.eig and linalg.inv. */
int Modes_init(Modes *m, const double *F, ModelError *err);

/* Whether |expm(F s) x| for the modal coordinates c is certainly above threshold, by a bound with no
 * complex exponential: it is at least max_k |c_k| exp(Re(lam_k) s) / |V^-1| (each c_k exp(lam_k s)
 * is a row of V^-1 times it). Claimed only with room for round-off (a factor 2, and modes with
 * |V| |V^-1| <= SCHEDULE_EXCEEDS_GAIN: Modes_modal's round-off relative to the bound is about 1e-15
 * times that) and where Modes_modal could not fail (exponents below SCHEDULE_EXCEEDS_EXP, where
 * cmath.exp cannot overflow); false where unsure. predict's turn test skips the landing where it
 * is claimed: the Python computes it there and finds it above (a shortcut that keeps the bits). */
#define SCHEDULE_EXCEEDS_GAIN 1e8
#define SCHEDULE_EXCEEDS_EXP 700.0
bool Modes_exceeds(const Modes *m, const pycomplex c[4], double s, double threshold);

/* Modes.coordinates(x): V^-1 x. */
void Modes_coordinates(const Modes *m, const double x[4], pycomplex c[4]);

/* Modes._modal(c, s): Re V diag(exp(lam s)) c; the errors of cmath.exp (OverflowError "math range
 * error", ValueError "math domain error"). */
int Modes_modal(const Modes *m, const pycomplex c[4], double s, double out[4], ModelError *err);

/* Modes.at(x, s): expm(F s) x. */
int Modes_at(const Modes *m, const double x[4], double s, double out[4], ModelError *err);

/* Modes.path(x0, s): expm(F s_i) x0 for each of the n s_i: out n rows of 4. */
int Modes_path(const Modes *m, const double x0[4], size_t n, const double *s, double *out, ModelError *err);

/* Modes.apply(x, s): expm(F s_i) x_i, row by row (x: n rows of 4). */
int Modes_apply(const Modes *m, size_t n, const double *x, const double *s, double *out, ModelError *err);

/* schedule.Design: one LQ design of the family, its gains (2 x 4 each) and their closed loops. */
typedef struct {
    LqWeights weights;
    double k_plus[8];
    double k_minus[8];
    Modes up;   /* d xi / d tau with tau increasing: A - B K+ */
    Modes down; /* d xi / d tau with tau decreasing: A - B K- */
} Design;

/* Design(weights): the errors of LqWeights.gains and of Modes. */
int Design_init(Design *d, const LqWeights *weights, ModelError *err);

/* Design.gains(direction): the outbound and return gains (pointers into d). */
void Design_gains(const Design *d, int direction, const double **k_out, const double **k_back);

/* Design.loops(direction): the outbound and return closed loops (pointers into d). */
void Design_loops(const Design *d, int direction, const Modes **out, const Modes **back);

/* schedule.Plan */
typedef struct {
    int design;
    int direction;
    double tau_turn;
    double duration;
    double min_margin;
    bool safe;
} Plan;

/* schedule.Path: the predicted rows xi (rows of 4) and their tau, outbound up to and with the turn,
 * then the return; `turn` the index of the last outbound row, `rows` the rows in all. About 5 MiB:
 * for tools and tests (plan makes none). */
typedef struct {
    size_t rows;
    size_t turn;
    double xi[PATH_ROWS][4];
    double tau[PATH_ROWS];
} Path;

/* Path.tau_turn */
double Path_tau_turn(const Path *path);

/* schedule.margins(geometry, xe, ye): the smallest singularity measure at each of n points. */
void schedule_margins(const Geometry *geometry, size_t n, const double *xe, const double *ye, double *out);

/* schedule.keeps_limits over n rows: e (n rows of 2, m), v (n rows of 2, m/s), bx, by (n each, m):
 * the smallest margin and whether every limit is kept (1.0 and true for n = 0). */
void schedule_keeps_limits(const Geometry *geometry, const Limits *limits, size_t n, const double *e,
                           const double *v, const double *bx, const double *by, double *smallest, bool *safe);

/* keeps_limits as it goes, for a path made row by row (attitude.check): the smallest margin so far
 * (inf before the first row) and whether every row so far kept the limits. Start with
 * schedule_kept_start, add each row (e, v, bx, by) in the path's order with schedule_keep_row, and
 * schedule_kept_result gives what keeps_limits returns for those rows. */
typedef struct {
    double smallest;
    bool safe;
} Kept;

Kept schedule_kept_start(void);
void schedule_keep_row(const Geometry *geometry, const Limits *limits, const double e[2], const double v[2], double x,
                       double y, Kept *kept);
void schedule_kept_result(const Limits *limits, Kept kept, double *smallest, bool *safe);

/* schedule.reach(out, back, direction, c, tau0, threshold): into *s; ZeroDivisionError (threshold
 * 0) and math.log's ValueError (ERR_ARITHMETIC, ERR_VALUE). */
int schedule_reach(const Modes *out, const Modes *back, int direction, const pycomplex c[4], double tau0,
                   double threshold, double *s, ModelError *err);

/* schedule.predict: *found false where the Python returns None; else *path. The errors of math.ceil
 * (a NaN or infinite grid count), cmath.exp, reach; ValueError of the C alone past SCHEDULE_MAX_ROWS. */
int schedule_predict(const Design *design, int direction, const double xi0[4], double tau0, double threshold,
                     double tau_max, double grid, Path *path, bool *found, ModelError *err);

/* schedule.plan over n_designs designs and n_directions directions (each +1 or -1): *found false
 * where the Python returns None; else *chosen. */
int schedule_plan(const Design *designs, int n_designs, const Geometry *geometry, const double goal[2],
                  const Limits *limits, const double xi0[4], double tau0, double threshold, double tau_max,
                  double mu3, const int *directions, int n_directions, Plan *chosen, bool *found,
                  ModelError *err);

#endif /* BALLPLATE_SCHEDULE_H */
