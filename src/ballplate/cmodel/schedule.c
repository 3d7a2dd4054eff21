/* schedule.c: model/schedule.py in C (schedule.h). Each expression in the Python's order; a float
 * times a Python int (direction) is the float times (double)direction, as CPython converts it. */
#include "schedule.h"

#include <math.h>
#include <string.h>

#include "linalg.h"

int schedule_ball_edge_within_board(const Limits *limits, ModelError *err) {
    if (limits->ball_edge < limits->board_half_width) return 0;
    return model_fail(err, ERR_VALUE, "ball_edge = {r} m: must be in [0, board_half_width)", limits->ball_edge);
}

/* schedule._frobenius of n complex entries. */
static double frobenius(int n, const pycomplex *m) {
    double total = 0.0;
    for (int k = 0; k < n; k++) total += m[k].re * m[k].re + m[k].im * m[k].im;
    return sqrt(total); /* a sum of squares: never negative, so math.sqrt cannot raise */
}

/* ---- Modes -------------------------------------------------------------------------------- */

int Modes_init(Modes *m, const double *F, ModelError *err) {
    pycomplex f[16];
    linalg_complex(4, 4, F, f);
    if (linalg_eig(4, f, m->lam, m->v, err)) return (int)err->kind;
    if (linalg_inv_complex(4, m->v, m->vinv, err)) return (int)err->kind;
    m->v_norm = frobenius(16, m->v), m->vinv_norm = frobenius(16, m->vinv);
    m->gain = m->v_norm * m->vinv_norm;
    return 0;
}

void Modes_coordinates(const Modes *m, const double x[4], pycomplex c[4]) {
    for (int i = 0; i < 4; i++) {
        const pycomplex *r = m->vinv + 4 * i;
        c[i] = c_sum(c_sum(c_sum(c_rprod(x[0], r[0]), c_rprod(x[1], r[1])), c_rprod(x[2], r[2])),
                     c_rprod(x[3], r[3]));
    }
}

int Modes_modal(const Modes *m, const pycomplex c[4], double s, double out[4], ModelError *err) {
    py_err e = {PY_OK, NULL};
    pycomplex w[4];
    for (int k = 0; k < 4; k++) {
        w[k] = c_prod(c[k], c_exp(c_rprod(s, m->lam[k]), &e));
        if (e.type != PY_OK) return model_from_py(err, &e); /* w0, w1, ... in turn: the first raises */
    }
    for (int i = 0; i < 4; i++) {
        const pycomplex *r = m->v + 4 * i;
        out[i] = c_sum(c_sum(c_sum(c_prod(r[0], w[0]), c_prod(r[1], w[1])), c_prod(r[2], w[2])), c_prod(r[3], w[3]))
                     .re;
    }
    return 0;
}

bool Modes_exceeds(const Modes *m, const pycomplex c[4], double s, double threshold) {
    if (!(m->gain <= SCHEDULE_EXCEEDS_GAIN)) return false;
    double bound = 0.0;
    for (int k = 0; k < 4; k++) {
        pycomplex z = c_rprod(s, m->lam[k]); /* as Modes_modal forms it */
        double size = sqrt(c[k].re * c[k].re + c[k].im * c[k].im);
        if (!(z.re <= SCHEDULE_EXCEEDS_EXP && fabs(z.im) < INFINITY && size < INFINITY))
            return false; /* (c_exp could overflow or refuse: let Modes_modal say) */
        bound = py_max(bound, size * exp(z.re));
    }
    return bound > 2.0 * threshold * m->vinv_norm;
}

int Modes_at(const Modes *m, const double x[4], double s, double out[4], ModelError *err) {
    pycomplex c[4];
    Modes_coordinates(m, x, c);
    return Modes_modal(m, c, s, out, err);
}

int Modes_path(const Modes *m, const double x0[4], size_t n, const double *s, double *out, ModelError *err) {
    pycomplex c[4];
    Modes_coordinates(m, x0, c);
    for (size_t i = 0; i < n; i++)
        if (Modes_modal(m, c, s[i], out + 4 * i, err)) return (int)err->kind;
    return 0;
}

int Modes_apply(const Modes *m, size_t n, const double *x, const double *s, double *out, ModelError *err) {
    for (size_t i = 0; i < n; i++)
        if (Modes_at(m, x + 4 * i, s[i], out + 4 * i, err)) return (int)err->kind;
    return 0;
}

/* ---- Design ------------------------------------------------------------------------------- */

int Design_init(Design *d, const LqWeights *weights, ModelError *err) {
    double f[16];
    d->weights = *weights;
    if (LqWeights_gains(weights, d->k_plus, d->k_minus, err)) return (int)err->kind;
    lq_closed_loop(d->k_plus, f);
    if (Modes_init(&d->up, f, err)) return (int)err->kind;
    lq_closed_loop(d->k_minus, f);
    return Modes_init(&d->down, f, err);
}

void Design_gains(const Design *d, int direction, const double **k_out, const double **k_back) {
    *k_out = direction > 0 ? d->k_plus : d->k_minus;
    *k_back = direction > 0 ? d->k_minus : d->k_plus;
}

void Design_loops(const Design *d, int direction, const Modes **out, const Modes **back) {
    *out = direction > 0 ? &d->up : &d->down;
    *back = direction > 0 ? &d->down : &d->up;
}

double Path_tau_turn(const Path *path) { return path->tau[path->turn]; }

/* ---- limits ------------------------------------------------------------------------------- */

#define POINT_NORMAL 1e-290 /* m^2: r^2 at least this is a normal number far from the subnormals */

/* _point's serial measure of one arm, r / l * sqrt(h^2) / l (0 where h^2 <= 0), with r = math.hypot(rx,
 * ry), or sqrt(r^2) where `rough` */
static double serial(double rx, double ry, double r_sq, double h_sq, double l, bool rough) {
    return h_sq > 0 ? (rough ? sqrt(r_sq) : py_hypot(rx, ry)) / l * sqrt(h_sq) / l : 0.0;
}

/* schedule._point: the smallest singularity measure at E = (xe, ye) (margin) and the largest joint
 * speed that moves E at (vx, vy) (q_dot). l > 0 (Geometry's range), so no division raises.
 * The margin is the Python's bits, or, where it is certainly above `above` (so that min(above,
 * margin) is `above` in any case), a value within 1e-12 of them with sqrt(r^2) in place of
 * math.hypot(r): the two differ by a few ulps, and CPython's hypot costs 150 instructions. */
static void point(double l, double d, double xe, double ye, double vx, double vy, double above, double *margin,
                  double *q_dot) {
    double rx1 = xe - 0.0, ry1 = ye, rx2 = xe - d, ry2 = ye;
    double r1_sq = rx1 * rx1 + ry1 * ry1, r2_sq = rx2 * rx2 + ry2 * ry2;
    if (r1_sq == 0.0 || r2_sq == 0.0) {
        *margin = 0.0, *q_dot = INFINITY;
        return;
    }
    double l_sq = l * l;
    double h1_sq = l_sq - 0.25 * r1_sq, h2_sq = l_sq - 0.25 * r2_sq;
    double k1 = 1.0 * sqrt(py_max(h1_sq, 0.0) / r1_sq), k2 = -1.0 * sqrt(py_max(h2_sq, 0.0) / r2_sq);
    double ax1 = 0.5 * rx1 - k1 * ry1, ay1 = 0.5 * ry1 + k1 * rx1;
    double ax2 = 0.5 * rx2 - k2 * ry2, ay2 = 0.5 * ry2 + k2 * rx2;
    double ux1 = rx1 - ax1, uy1 = ry1 - ay1, ux2 = rx2 - ax2, uy2 = ry2 - ay2;
    double parallel = fabs(ux1 / l * (uy2 / l) - uy1 / l * (ux2 / l));
    /* (r^2 normal: its sqrt is within 2 ulps of hypot's r; h^2 > 0 < r^2 < 4 l^2 where hypot is called) */
    bool rough = above < INFINITY && r1_sq >= POINT_NORMAL && r2_sq >= POINT_NORMAL;
    *margin = py_min(py_min(serial(rx1, ry1, r1_sq, h1_sq, l, rough), serial(rx2, ry2, r2_sq, h2_sq, l, rough)),
                     parallel);
    if (rough && !(*margin * (1.0 - 1e-12) > above)) /* it may be the smallest: the Python's bits */
        *margin = py_min(py_min(serial(rx1, ry1, r1_sq, h1_sq, l, false), serial(rx2, ry2, r2_sq, h2_sq, l, false)),
                         parallel);
    double den1 = ax1 * uy1 - ay1 * ux1, den2 = ax2 * uy2 - ay2 * ux2;
    if (den1 == 0.0 || den2 == 0.0) {
        *q_dot = INFINITY;
        return;
    }
    *q_dot = py_max(py_max(0.0, fabs((vx * ux1 + vy * uy1) / den1)), fabs((vx * ux2 + vy * uy2) / den2));
}

/* math.hypot(vx, vy) <= limit: decided by vx^2 + vy^2 where that is 1e-9 away from limit^2 (round-off
 * cannot cross it; limit^2 normal), by CPython's hypot where it is not. */
static bool within(double vx, double vy, double limit) {
    if (limit > 1e-100 && limit < 1e100) {
        double s = vx * vx + vy * vy, l2 = limit * limit;
        if (s < l2 * (1.0 - 1e-9)) return true;
        if (s > l2 * (1.0 + 1e-9)) return false;
    }
    return py_hypot(vx, vy) <= limit;
}

void schedule_margins(const Geometry *geometry, size_t n, const double *xe, const double *ye, double *out) {
    for (size_t i = 0; i < n; i++) {
        double q_dot;
        point(geometry->l, geometry->d, xe[i], ye[i], 0.0, 0.0, INFINITY, out + i, &q_dot);
    }
}

static const Kept KEPT_START = {INFINITY, true};

/* One row of keeps_limits' loop. */
static void keep_row(const Geometry *g, const Limits *limits, const double e[2], const double v[2], double x,
                     double y, Kept *kept) {
    double edge = limits->board_half_width - limits->ball_edge;
    double margin, q_dot;
    point(g->l, g->d, e[0], e[1], v[0], v[1], kept->smallest, &margin, &q_dot);
    kept->smallest = py_min(kept->smallest, margin);
    kept->safe = kept->safe && fabs(x) <= edge && fabs(y) <= edge && q_dot <= limits->max_joint_speed &&
                 within(v[0], v[1], limits->max_board_speed);
}

/* keeps_limits' result from the rows kept. */
static void kept_result(const Limits *limits, Kept kept, double *smallest, bool *safe) {
    if (kept.smallest == INFINITY) kept.smallest = 1.0;
    *smallest = kept.smallest;
    *safe = kept.safe && kept.smallest >= limits->safe_margin;
}

Kept schedule_kept_start(void) { return KEPT_START; }

void schedule_keep_row(const Geometry *geometry, const Limits *limits, const double e[2], const double v[2], double x,
                       double y, Kept *kept) {
    keep_row(geometry, limits, e, v, x, y, kept);
}

void schedule_kept_result(const Limits *limits, Kept kept, double *smallest, bool *safe) {
    kept_result(limits, kept, smallest, safe);
}

void schedule_keeps_limits(const Geometry *geometry, const Limits *limits, size_t n, const double *e,
                           const double *v, const double *bx, const double *by, double *smallest, bool *safe) {
    Kept kept = KEPT_START;
    for (size_t i = 0; i < n; i++) keep_row(geometry, limits, e + 2 * i, v + 2 * i, bx[i], by[i], &kept);
    kept_result(limits, kept, smallest, safe);
}

/* What schedule._check does with one row (xi at tau, flown with the gain at |mu3|): its e, v, bx,
 * by, kept. math.cos's ValueError for an infinite tau. */
typedef struct {
    const Geometry *geometry;
    const double *goal;
    const Limits *limits;
    double mu3;
} Checker;

static int check_row(const Checker *ck, const double *gain, const double x[4], double t, Kept *kept,
                     ModelError *err) {
    py_err pe = {PY_OK, NULL};
    const double *k = gain;
    double e[2] = {x[2] + ck->goal[0], x[3] + ck->goal[1]};
    double c, s;
    py_cos_sin(t, &c, &s, &pe);
    if (pe.type != PY_OK) return model_from_py(err, &pe);
    double bx = c * x[0] + s * x[1], by = -s * x[0] + c * x[1];
    double mu1 = -(k[0] * x[0] + k[1] * x[1] + k[2] * x[2] + k[3] * x[3]);
    double mu2 = -(k[4] * x[0] + k[5] * x[1] + k[6] * x[2] + k[7] * x[3]);
    double v[2] = {mu1 * ck->mu3, mu2 * ck->mu3};
    keep_row(ck->geometry, ck->limits, e, v, bx, by, kept);
    return 0;
}

/* ---- predict ------------------------------------------------------------------------------ */

int schedule_reach(const Modes *out, const Modes *back, int direction, const pycomplex c[4], double tau0,
                   double threshold, double *s, ModelError *err) {
    double dir = (double)direction;
    double a = out->lam[0].re * dir, b = back->lam[0].re * dir;
    for (int k = 1; k < 4; k++) a = py_max(a, out->lam[k].re * dir), b = py_min(b, back->lam[k].re * dir);
    a = -a;
    if (!(a > 0.0 && b > 0.0)) return *s = INFINITY, 0;
    double m = 2.0 * back->gain * out->v_norm * frobenius(4, c);
    double start = py_max(0.0, -dir * tau0);
    if (m == 0.0) return *s = start, 0;
    py_err pe = {PY_OK, NULL};
    double l = py_log(py_div(m, threshold, &pe), &pe);
    if (pe.type != PY_OK) return model_from_py(err, &pe);
    *s = py_max(start, (l - b * dir * tau0) / (a + b));
    return 0;
}

/* max(2, int(math.ceil(span / grid)) + 1) - 1 as a double (exact: a ceil of a double), with
 * math.ceil's errors. */
static int intervals(double span, double grid, double *count, ModelError *err) {
    py_err pe = {PY_OK, NULL};
    double q = py_div(span, grid, &pe);
    if (pe.type != PY_OK) return model_from_py(err, &pe);
    if (isnan(q)) return model_fail(err, ERR_VALUE, "cannot convert float NaN to integer");
    if (isinf(q)) return model_fail(err, ERR_ARITHMETIC, "cannot convert float infinity to integer");
    double c = ceil(q);
    *count = c > 1.0 ? c : 1.0; /* q >= 0 here, so c is a whole number >= 0 (n - 1 of n = max(2, c + 1)) */
    return 0;
}

/* Where the rows of a predicted path go: stored in a Path, checked (plan), or both. */
typedef struct {
    Path *path;
    const Checker *checker;
    const double *gain; /* the phase's gain, for the checker */
    Kept kept;
} Sink;

static int too_long(const char *phase, ModelError *err) {
    return model_fail(err, ERR_VALUE, "predict: the {s} phase needs more than {d} rows of the grid (SCHEDULE_MAX_ROWS)",
                      phase, (long long)SCHEDULE_MAX_ROWS);
}

static int take(Sink *sink, size_t row, const double x[4], double tau, ModelError *err) {
    if (sink->path) {
        memcpy(sink->path->xi[row], x, 4 * sizeof(double));
        sink->path->tau[row] = tau;
        sink->path->rows = row + 1;
    }
    if (sink->checker) return check_row(sink->checker, sink->gain, x, tau, &sink->kept, err);
    return 0;
}

/* The outbound rows of predict, up to and with the turn (*turn its index, x_turn and *tau_turn its
 * row), given to the sink. */
typedef struct {
    const Modes *out;
    const Modes *back;
    double dir;
    double tau0;
    double threshold;
} Flight;

static int outbound(const Flight *f, const pycomplex c[4], double span, double nm1, double limit, Sink *sink,
                    size_t *turn, double x_turn[4], double *tau_turn, ModelError *err) {
    double step = span / nm1;
    for (size_t i = 0;; i++) {
        if (i >= SCHEDULE_MAX_ROWS) return too_long("outbound", err);
        double si = (double)i == nm1 ? span : (double)i * step + 0.0;
        double tau = f->tau0 + f->dir * si;
        if (Modes_modal(f->out, c, f->dir * si, x_turn, err)) return (int)err->kind;
        if (take(sink, i, x_turn, tau, err)) return (int)err->kind;
        *turn = i, *tau_turn = tau;
        if (f->dir * tau > 0) {
            pycomplex c_back[4];
            Modes_coordinates(f->back, x_turn, c_back);
            if (!Modes_exceeds(f->back, c_back, -tau, f->threshold)) { /* (else certainly no turn here) */
                double y[4];
                if (Modes_modal(f->back, c_back, -tau, y, err)) return (int)err->kind;
                if (sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2] + y[3] * y[3]) <= f->threshold) break;
            }
        }
        if (si > limit || (double)i == nm1) break;
    }
    return 0;
}

/* The return rows of predict: _linspace(tau_turn, 0.0, m) and back.path from x_turn. */
static int inbound(const Modes *back, const double x_turn[4], double tau_turn, double grid, size_t first, Sink *sink,
                   ModelError *err) {
    double mm1;
    if (intervals(fabs(tau_turn), grid, &mm1, err)) return (int)err->kind;
    if (mm1 + 1.0 > SCHEDULE_MAX_ROWS) return too_long("return", err);
    pycomplex c[4];
    Modes_coordinates(back, x_turn, c);
    double step = (0.0 - tau_turn) / mm1;
    for (size_t i = 0; (double)i <= mm1; i++) {
        double t;
        if ((double)i == mm1)
            t = 0.0;
        else if (step == 0.0)
            t = (double)i / mm1 * (0.0 - tau_turn) + tau_turn;
        else
            t = (double)i * step + tau_turn;
        double x[4];
        if (Modes_modal(back, c, t - tau_turn, x, err)) return (int)err->kind;
        if (take(sink, first + i, x, t, err)) return (int)err->kind;
    }
    return 0;
}

/* predict into sinks for the outbound and the return rows (which may be the same). */
static int predict_into(const Design *design, int direction, const double xi0[4], double tau0, double threshold,
                        double tau_max, double grid, Sink *out_sink, Sink *back_sink, double *tau_turn, bool *found,
                        ModelError *err) {
    Flight f = {NULL, NULL, (double)direction, tau0, threshold};
    Design_loops(design, direction, &f.out, &f.back);
    double span = isfinite(tau_max) ? tau_max - f.dir * tau0 : HORIZON;
    *found = false;
    if (span <= 0) return 0;
    double nm1, limit;
    if (intervals(span, grid, &nm1, err)) return (int)err->kind;
    pycomplex c[4];
    Modes_coordinates(f.out, xi0, c);
    if (schedule_reach(f.out, f.back, direction, c, tau0, threshold, &limit, err)) return (int)err->kind;
    limit = limit + grid;
    size_t turn;
    double x_turn[4];
    if (outbound(&f, c, span, nm1, limit, out_sink, &turn, x_turn, tau_turn, err)) return (int)err->kind;
    if (out_sink->path) out_sink->path->turn = turn;
    if (inbound(f.back, x_turn, *tau_turn, grid, turn + 1, back_sink, err)) return (int)err->kind;
    *found = true;
    return 0;
}

int schedule_predict(const Design *design, int direction, const double xi0[4], double tau0, double threshold,
                     double tau_max, double grid, Path *path, bool *found, ModelError *err) {
    Sink sink = {path, NULL, NULL, KEPT_START};
    double tau_turn;
    path->rows = 0, path->turn = 0;
    return predict_into(design, direction, xi0, tau0, threshold, tau_max, grid, &sink, &sink, &tau_turn, found, err);
}

/* ---- plan --------------------------------------------------------------------------------- */

/* One candidate of plan: design i in a direction; *found false where predict gives None. */
static int candidate(const Design *design, int i, int direction, const Checker *ck, const double xi0[4],
                     double tau0, double threshold, double tau_max, Plan *plan, bool *found, ModelError *err) {
    const double *k_out, *k_back;
    Design_gains(design, direction, &k_out, &k_back);
    Sink out = {NULL, ck, k_out, KEPT_START}, back = {NULL, ck, k_back, KEPT_START};
    double tau_turn;
    if (predict_into(design, direction, xi0, tau0, threshold, tau_max, ck->limits->grid, &out, &back, &tau_turn,
                     found, err))
        return (int)err->kind;
    if (!*found) return 0;
    double m_out, m_back;
    bool ok_out, ok_back;
    kept_result(ck->limits, out.kept, &m_out, &ok_out);
    kept_result(ck->limits, back.kept, &m_back, &ok_back);
    py_err pe = {PY_OK, NULL};
    double duration = py_div(fabs(tau_turn - tau0) + fabs(tau_turn), ck->mu3, &pe);
    if (pe.type != PY_OK) return model_from_py(err, &pe);
    *plan = (Plan){i, direction, tau_turn, duration, py_min(m_out, m_back), ok_out && ok_back};
    return 0;
}

/* (a.duration, -a.min_margin) < (b.duration, -b.min_margin), as Python compares the tuples. */
static bool sooner(const Plan *a, const Plan *b) {
    if (!(a->duration == b->duration)) return a->duration < b->duration;
    if (!(-a->min_margin == -b->min_margin)) return -a->min_margin < -b->min_margin;
    return false;
}

int schedule_plan(const Design *designs, int n_designs, const Geometry *geometry, const double goal[2],
                  const Limits *limits, const double xi0[4], double tau0, double threshold, double tau_max,
                  double mu3, const int *directions, int n_directions, Plan *chosen, bool *found,
                  ModelError *err) {
    Checker ck = {geometry, goal, limits, mu3};
    bool any = false, any_safe = false;
    Plan best_safe = {0}, gentlest = {0};
    for (int i = 0; i < n_designs; i++) {
        for (int j = 0; j < n_directions; j++) {
            Plan c;
            bool made;
            if (candidate(designs + i, i, directions[j], &ck, xi0, tau0, threshold, tau_max, &c, &made, err))
                return (int)err->kind;
            if (!made) continue;
            if (c.safe && (!any_safe || sooner(&c, &best_safe))) best_safe = c, any_safe = true;
            if (!any || c.min_margin > gentlest.min_margin) gentlest = c; /* max() keeps the first of equals */
            any = true;
        }
    }
    *found = any;
    if (any) *chosen = any_safe ? best_safe : gentlest;
    return 0;
}
