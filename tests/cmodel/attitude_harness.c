/* The tests' entry points to attitude.c (tests/cmodel/test_c_attitude.py binds them through
 * tests/helpers/attitude_cases.py): flat arrays of doubles in and out, a Loop as 14 doubles (its
 * fields in order, then times), an AttitudeWork in memory the caller owns (size from h_work_size),
 * each case's error as its kind and message at a stride of `stride` bytes. attitude.c is included,
 * to reach its static functions (_profile, _rho). Test code, not the model. */
#include <string.h>

#include "attitude.c"

#define LOOP_DOUBLES 14

#include "harness_report.h"

static Loop loop_in(const double *v) {
    Loop loop = {v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], {v[9], v[10], v[11], v[12], v[13]}};
    return loop;
}

static void loop_out(const Loop *loop, double *out) {
    const double v[LOOP_DOUBLES] = {loop->ax, loop->ay, loop->lx, loop->ly, loop->radius, loop->sense, loop->tx,
                                    loop->ty, loop->turns, loop->times[0], loop->times[1], loop->times[2],
                                    loop->times[3], loop->times[4]};
    memcpy(out, v, sizeof v);
}

size_t h_work_size(void) { return sizeof(AttitudeWork); }

/* APPROACHES (32 doubles), HEADINGS (16), STEPS_PER_TURN, PEAK, ATTITUDE_MAX_CANDIDATES */
void h_constants(double *out) {
    double a[N_APPROACHES][2], h[N_HEADINGS][2];
    attitude_approaches(a);
    attitude_headings(h);
    memcpy(out, a, sizeof a);
    memcpy(out + 2 * N_APPROACHES, h, sizeof h);
    out[48] = STEPS_PER_TURN, out[49] = PEAK, out[50] = ATTITUDE_MAX_CANDIDATES;
}

/* A Limits from 6 doubles, a Geometry from 2. */
static Limits limits_in(const double *v) { return (Limits){v[0], v[1], v[2], v[3], v[4], v[5]}; }

/* Choice as 16 doubles: the loop, min_margin, safe */
static void choice_out(const Choice *c, double *out) {
    loop_out(&c->loop, out);
    out[14] = c->min_margin, out[15] = c->safe;
}

/* One case of operation op on the doubles v into o. */
static int one(int op, const double *v, double *o, ModelError *e) {
    Loop loop, timed;
    Quaternion q;
    Choice choice;
    switch (op) {
    case 0: return attitude_leg_rotation(v[0], v[1], v[2], o, e);
    case 1: return attitude_circle_rotation(v[0], v[1], v[2], v[3], v[4], v[5], o, e);
    case 2:
        loop = loop_in(v);
        if (attitude_loop_rotation(&loop, v[14], &q, e)) return (int)e->kind;
        o[0] = q.w, o[1] = q.x, o[2] = q.y, o[3] = q.z;
        return 0;
    case 3: loop = loop_in(v), o[0] = Loop_duration(&loop); return 0;
    case 4: o[0] = profile(v[0]); return 0;
    case 5: loop = loop_in(v); return attitude_position(&loop, v[14], o, e);
    case 6:
        loop = loop_in(v);
        if (attitude_timed(&loop, v[14], v[15], &timed, e)) return (int)e->kind;
        loop_out(&timed, o);
        return 0;
    case 7: return rho_of(v[0], (int)v[1], o, e);
    case 8: {
        /* check: loop 14, geometry 2, limits 6, e0 2, z0 2, theta_e, h */
        Geometry g = {v[14], v[15]};
        Limits lim = limits_in(v + 16);
        loop = loop_in(v);
        if (attitude_check(&loop, &g, &lim, v + 22, v + 24, v[26], v[27], &choice, e)) return (int)e->kind;
        choice_out(&choice, o);
        return 0;
    }
    default: return model_fail(e, ERR_VALUE, "no operation {d}", (long long)op);
    }
}

/* n cases of op: in `width_in` doubles per case, out `width_out`. */
void h_bulk(int op, size_t n, const double *in, size_t width_in, double *out, size_t width_out, int *kind, char *msg,
            size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        report(one(op, in + width_in * i, out + width_out * i, &e), &e, i, kind, msg, stride);
    }
}

/* sampled(loop, h): in (loop 14, h); up to capacity points (2 doubles each) into out. Returns the
 * points made (all of them, also beyond capacity). */
size_t h_sampled(const double *in, size_t capacity, double *out, int *kind, char *msg, size_t size) {
    Loop loop = loop_in(in);
    Sampler s;
    Sampler_init(&s, &loop, in[14]);
    ModelError e;
    size_t rows = 0;
    bool more = true;
    int r = 0;
    while (more) {
        double p[2];
        r = Sampler_next(&s, p, &more, &e);
        if (r || !more) break;
        if (rows < capacity) out[2 * rows] = p[0], out[2 * rows + 1] = p[1];
        rows++;
    }
    report(r, &e, 0, kind, msg, size);
    return rows;
}

/* candidates(rotation, r, speed, h): in (rotation 3, r, speed, h); up to capacity loops (14 each)
 * into out, in the sorted order. Returns their count. */
size_t h_candidates(void *work, const double *in, size_t capacity, double *out, int *kind, char *msg, size_t size) {
    AttitudeWork *w = work;
    ModelError e;
    int r = attitude_candidates(in, in[3], in[4], in[5], w, &e);
    report(r, &e, 0, kind, msg, size);
    if (r) return 0;
    for (size_t i = 0; i < w->count && i < capacity; i++) loop_out(&w->loops[w->order[i]], out + LOOP_DOUBLES * i);
    return w->count;
}

/* plan: in (rotation 3, r, geometry 2, limits 6, e0 2, z0 2, theta_e, speed, h); out the Choice
 * (16). Returns found. */
int h_plan(void *work, const double *in, double *out, int *kind, char *msg, size_t size) {
    Geometry g = {in[4], in[5]};
    Limits lim = limits_in(in + 6);
    Choice choice;
    bool found = false;
    ModelError e;
    int r = attitude_plan(in, in[3], &g, &lim, in + 12, in + 14, in[16], in[17], in[18], work, &choice, &found, &e);
    report(r, &e, 0, kind, msg, size);
    if (!r && found) choice_out(&choice, out);
    return found;
}
