/* The tests' entry points to schedule.c (tests/cmodel/test_c_schedule.py binds them): flat arrays of
 * doubles in and out, a Design or Modes in memory the caller owns (sizes from h_sizes), each case's
 * error as its kind and message at a stride of `stride` bytes. schedule.c is included, to reach its
 * static functions (_point). Test code, not the model. */
#include <stdlib.h>
#include <string.h>

#include "schedule.c"

#include "harness_report.h"

/* sizeof(Modes), sizeof(Design) */
size_t h_sizes(int which) { return which == 0 ? sizeof(Modes) : sizeof(Design); }

static void complexes_out(int n, const pycomplex *z, double *out) {
    for (int k = 0; k < n; k++) out[2 * k] = z[k].re, out[2 * k + 1] = z[k].im;
}

/* Modes as 8 + 32 + 32 + 3 = 75 doubles: lam, v, vinv (re, im each), v_norm, vinv_norm, gain. */
#define MODES_OUT 75

static void modes_out(const Modes *m, double *out) {
    complexes_out(4, m->lam, out);
    complexes_out(16, m->v, out + 8);
    complexes_out(16, m->vinv, out + 40);
    out[72] = m->v_norm, out[73] = m->vinv_norm, out[74] = m->gain;
}

/* n cases of Modes(F): F 16 per case, out MODES_OUT per case. */
void h_modes_init(size_t n, const double *F, double *out, int *kind, char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        Modes m;
        int r = Modes_init(&m, F + 16 * i, &e);
        if (!r) modes_out(&m, out + MODES_OUT * i);
        report(r, &e, i, kind, msg, stride);
    }
}

/* Design(weights) into mem; its gains and modes into out (8 + 8 + 2 MODES_OUT doubles). */
int h_design_init(void *mem, const double *w, double *out, char *msg, size_t size) {
    LqWeights weights = {w[0], w[1], w[2], w[3]};
    Design *d = mem;
    ModelError e;
    int k = 0, r = Design_init(d, &weights, &e);
    report(r, &e, 0, &k, msg, size);
    if (r) return r;
    memcpy(out, d->k_plus, sizeof d->k_plus);
    memcpy(out + 8, d->k_minus, sizeof d->k_minus);
    modes_out(&d->up, out + 16);
    modes_out(&d->down, out + 16 + MODES_OUT);
    return 0;
}

/* A Design's up (which 0) or down (1) Modes. */
const void *h_design_modes(const void *design, int which) {
    const Design *d = design;
    return which == 0 ? (const void *)&d->up : (const void *)&d->down;
}

/* Modes operations on mem (a Modes), n cases of in (x0..x3, s): op 0 coordinates (8 out: re, im),
 * 1 at (4 out), 2 _modal of the coordinates given as in (c0.re, c0.im, ..., c3.im, s) (4 out),
 * 3 exceeds of (c0.re, ..., c3.im, s, threshold) (1 out: 1 or 0). */
void h_modes_op(const void *mem, int op, size_t n, const double *in, double *out, int *kind, char *msg,
                size_t stride) {
    const Modes *m = mem;
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        int r = 0;
        if (op == 0) {
            pycomplex c[4];
            Modes_coordinates(m, in + 5 * i, c);
            complexes_out(4, c, out + 8 * i);
        } else if (op == 1) {
            r = Modes_at(m, in + 5 * i, in[5 * i + 4], out + 8 * i, &e);
        } else if (op == 3) {
            const double *v = in + 10 * i;
            pycomplex c[4] = {{v[0], v[1]}, {v[2], v[3]}, {v[4], v[5]}, {v[6], v[7]}};
            out[8 * i] = Modes_exceeds(m, c, v[8], v[9]) ? 1.0 : 0.0;
        } else {
            const double *v = in + 9 * i;
            pycomplex c[4] = {{v[0], v[1]}, {v[2], v[3]}, {v[4], v[5]}, {v[6], v[7]}};
            r = Modes_modal(m, c, v[8], out + 8 * i, &e);
        }
        report(r, &e, i, kind, msg, stride);
    }
}

/* Modes.path(x0, s) (apply 0) or Modes.apply(x, s) (apply 1, x n rows of 4) on mem: out n rows of 4. */
int h_modes_path(const void *mem, int apply, const double *x, size_t n, const double *s, double *out, char *msg,
                 size_t size) {
    ModelError e;
    int k = 0, r = apply ? Modes_apply(mem, n, x, s, out, &e) : Modes_path(mem, x, n, s, out, &e);
    report(r, &e, 0, &k, msg, size);
    return r;
}

/* reach(out, back, direction, c, tau0, threshold): in per case (direction, c as 8, tau0, threshold). */
void h_reach(const void *out_modes, const void *back_modes, size_t n, const double *in, double *out, int *kind,
             char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        const double *v = in + 11 * i;
        pycomplex c[4] = {{v[1], v[2]}, {v[3], v[4]}, {v[5], v[6]}, {v[7], v[8]}};
        report(schedule_reach(out_modes, back_modes, (int)v[0], c, v[9], v[10], out + i, &e), &e, i, kind, msg,
               stride);
    }
}

/* _point(l, d, xe, ye, vx, vy) per case (6 in, 2 out). */
void h_point(size_t n, const double *in, double *out) {
    for (size_t i = 0; i < n; i++) {
        const double *v = in + 6 * i;
        point(v[0], v[1], v[2], v[3], v[4], v[5], INFINITY, out + 2 * i, out + 2 * i + 1);
    }
}

/* margins(geometry, xe, ye) */
void h_margins(const double *geometry, size_t n, const double *xe, const double *ye, double *out) {
    Geometry g = {geometry[0], geometry[1]};
    schedule_margins(&g, n, xe, ye, out);
}

static Limits limits_in(const double *v) { return (Limits){v[0], v[1], v[2], v[3], v[4], v[5]}; }

/* keeps_limits: out (smallest, safe) */
void h_keeps_limits(const double *geometry, const double *limits, size_t n, const double *e, const double *v,
                    const double *bx, const double *by, double *out) {
    Geometry g = {geometry[0], geometry[1]};
    Limits lim = limits_in(limits);
    bool safe;
    schedule_keeps_limits(&g, &lim, n, e, v, bx, by, out, &safe);
    out[1] = safe;
}

/* _check(geometry, goal, limits, xi, tau, gain, mu3): rows of xi (4) and tau; out (smallest, safe). */
int h_check(const double *geometry, const double *goal, const double *limits, size_t n, const double *xi,
            const double *tau, const double *gain, double mu3, double *out, char *msg, size_t size) {
    Geometry g = {geometry[0], geometry[1]};
    Limits lim = limits_in(limits);
    Checker ck = {&g, goal, &lim, mu3};
    Kept kept = KEPT_START;
    ModelError e;
    int k = 0, r = 0;
    for (size_t i = 0; i < n && !r; i++) r = check_row(&ck, gain, xi + 4 * i, tau[i], &kept, &e);
    report(r, &e, 0, &k, msg, size);
    bool safe;
    kept_result(&lim, kept, out, &safe);
    out[1] = safe;
    return r;
}

/* predict(design, direction, xi0, tau0, threshold, tau_max, grid): in (direction, xi0 4, tau0,
 * threshold, tau_max, grid); out: rows (5 a row: xi, tau), up to `capacity` rows. Returns the rows
 * (-1: None), *turn the turn's index. */
long h_predict(const void *design, const double *in, double *out, size_t capacity, long *turn, int *kind, char *msg,
               size_t size) {
    Path *path = malloc(sizeof(Path));
    ModelError e;
    bool found = false;
    int r = schedule_predict(design, (int)in[0], in + 1, in[5], in[6], in[7], in[8], path, &found, &e);
    report(r, &e, 0, kind, msg, size);
    long rows = -1;
    if (!r && found) {
        rows = (long)path->rows, *turn = (long)path->turn;
        for (size_t i = 0; i < path->rows && i < capacity; i++) {
            memcpy(out + 5 * i, path->xi[i], 4 * sizeof(double));
            out[5 * i + 4] = path->tau[i];
        }
    }
    free(path);
    return rows;
}

/* plan over the designs (an array of n_designs Designs in memory): in (goal 2, xi0 4, tau0,
 * threshold, tau_max, mu3), geometry (l, d), limits 6, directions; out (design, direction,
 * tau_turn, duration, min_margin, safe). Returns found (1), 0 for None. */
int h_plan(const void *designs, int n_designs, const double *geometry, const double *limits, const double *in,
           const int *directions, int n_directions, double *out, int *kind, char *msg, size_t size) {
    Geometry g = {geometry[0], geometry[1]};
    Limits lim = limits_in(limits);
    Plan p;
    bool found = false;
    ModelError e;
    int r = schedule_plan(designs, n_designs, &g, in, &lim, in + 2, in[6], in[7], in[8], in[9], directions,
                          n_directions, &p, &found, &e);
    report(r, &e, 0, kind, msg, size);
    if (!r && found) {
        const double v[6] = {p.design, p.direction, p.tau_turn, p.duration, p.min_margin, p.safe};
        memcpy(out, v, sizeof v);
    }
    return found;
}

/* ball_edge_within_board per case (limits 6 per case) */
void h_ball_edge_within_board(size_t n, const double *limits, double *out, int *kind, char *msg, size_t stride) {
    (void)out; /* no values */
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        Limits lim = limits_in(limits + 6 * i);
        report(schedule_ball_edge_within_board(&lim, &e), &e, i, kind, msg, stride);
    }
}
