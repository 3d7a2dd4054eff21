/* attitude.c: model/attitude.py in C (attitude.h). Each expression in the Python's order (a * b * c
 * is (a * b) * c); a float times a Python int (turns, STEPS_PER_TURN, k) is the float times the int
 * made a double, as CPython converts it; int / int (k / n in sampled) is the division of the two
 * made doubles, which CPython's true division is for ints below 2**53. */
#include "attitude.h"

#include <math.h>
#include <string.h>

#define PI 3.141592653589793 /* math.pi */

static const double FRACTIONS[N_FRACTIONS] = {1.0, 0.5, 1.0 / 3.0};

/* ZeroDivisionError of a float division (float_div). */
static int zero_division(ModelError *err) {
    py_err e = {PY_ZERO_DIVISION_ERROR, "float division by zero"};
    return model_from_py(err, &e);
}

double Loop_duration(const Loop *loop) {
    double total = 0.0;
    for (int i = 0; i < 5; i++) total += loop->times[i];
    return total;
}

void attitude_approaches(double out[N_APPROACHES][2]) {
    static const double angles[5] = {-0.5 * PI, -0.75 * PI, -0.25 * PI, 0.0, PI};
    out[0][0] = 0.0, out[0][1] = 0.0;
    int i = 1;
    for (int k = 1; k <= 3; k++) {
        for (int j = 0; j < 5; j++, i++) {
            out[i][0] = (double)k * 0.015 * cos(angles[j]);
            out[i][1] = (double)k * 0.015 * sin(angles[j]);
        }
    }
}

void attitude_headings(double out[N_HEADINGS][2]) {
    for (int k = 0; k < N_HEADINGS; k++) {
        out[k][0] = cos((double)k * PI / 4.0);
        out[k][1] = sin((double)k * PI / 4.0);
    }
}

int attitude_leg_rotation(double dx, double dy, double r, double out[3], ModelError *err) {
    if (r == 0.0) return zero_division(err);
    out[0] = -dy / r;
    out[1] = dx / r;
    out[2] = 0.0;
    return 0;
}

int attitude_circle_rotation(double radius, double sense, double tx, double ty, double turns, double r,
                             double out[3], ModelError *err) {
    double k = 2.0 * PI * turns;
    if (r == 0.0) return zero_division(err);
    double rho = radius / r;
    out[0] = -k * rho * ty;
    out[1] = k * rho * tx;
    out[2] = -k * sense;
    return 0;
}

/* from_rotation_vector(*leg_rotation(dx, dy, r)) */
static int leg_quaternion(double dx, double dy, double r, Quaternion *out, ModelError *err) {
    double v[3];
    if (attitude_leg_rotation(dx, dy, r, v, err)) return (int)err->kind;
    return orientation_from_rotation_vector(v[0], v[1], v[2], out, err);
}

int attitude_loop_rotation(const Loop *loop, double r, Quaternion *out, ModelError *err) {
    Quaternion a, leg, c;
    double v[3];
    if (leg_quaternion(loop->ax, loop->ay, r, &a, err)) return (int)err->kind;
    if (leg_quaternion(loop->lx, loop->ly, r, &leg, err)) return (int)err->kind;
    if (attitude_circle_rotation(loop->radius, loop->sense, loop->tx, loop->ty, loop->turns, r, v, err))
        return (int)err->kind;
    if (orientation_from_rotation_vector(v[0], v[1], v[2], &c, err)) return (int)err->kind;
    Quaternion m = orientation_multiply(leg, a);
    *out = orientation_multiply(orientation_conjugate(m), orientation_multiply(c, m));
    return 0;
}

/* attitude._profile */
static double profile(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }

/* attitude._segments */
static void segments(const Loop *loop, Segment seg[5]) {
    double a0 = loop->ax, a1 = loop->ay, l0 = loop->lx, l1 = loop->ly;
    double c0 = a0 + l0, c1 = a1 + l1; /* corner */
    double nx = -loop->ty * loop->sense, ny = loop->tx * loop->sense;
    double centre0 = c0 + loop->radius * nx, centre1 = c1 + loop->radius * ny;
    double start_angle = py_atan2(-ny, -nx);
    double sweep = loop->sense * 2.0 * PI * loop->turns;
    const double *t = loop->times;
    seg[0] = (Segment){t[0], false, {0.0, 0.0, a0, a1}};
    seg[1] = (Segment){t[1], false, {a0, a1, l0, l1}};
    seg[2] = (Segment){t[2], true, {centre0, centre1, start_angle, sweep}};
    seg[3] = (Segment){t[3], false, {c0, c1, -l0, -l1}};
    seg[4] = (Segment){t[4], false, {a0, a1, -a0, -a1}};
}

/* A segment's point at the progress u: sx + u dx, or on the arc cx + radius cos(phi + u sweep)
 * (math.cos first, then math.sin: ValueError for an infinite angle). */
static int segment_point(const Segment *seg, double radius, double u, double out[2], ModelError *err) {
    const double *p = seg->p;
    if (!seg->arc) {
        out[0] = p[0] + u * p[2];
        out[1] = p[1] + u * p[3];
        return 0;
    }
    double ang = p[2] + u * p[3];
    py_err e = {PY_OK, NULL};
    double c, s;
    py_cos_sin(ang, &c, &s, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    out[0] = p[0] + radius * c;
    out[1] = p[1] + radius * s;
    return 0;
}

int attitude_position(const Loop *loop, double t, double out[2], ModelError *err) {
    Segment seg[5];
    segments(loop, seg);
    for (int i = 0; i < 5; i++) {
        if (t < seg[i].duration) {
            if (seg[i].duration == 0.0) return zero_division(err);
            return segment_point(&seg[i], loop->radius, profile(t / seg[i].duration), out, err);
        }
        t -= seg[i].duration;
    }
    out[0] = 0.0, out[1] = 0.0;
    return 0;
}

void Sampler_init(Sampler *s, const Loop *loop, double h) {
    s->loop = loop;
    s->h = h;
    segments(loop, s->segments);
    s->segment = -1;
    s->counted = false;
    s->k = 0;
    s->n = 0;
}

/* n = int(round(duration / h)) of the current piece. */
static int count_steps(Sampler *s, ModelError *err) {
    py_err e = {PY_OK, NULL};
    double q = py_div(s->segments[s->segment].duration, s->h, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    int64_t n = py_round(q, &e);
    if (e.type == PY_INT_RANGE)
        return model_fail(err, ERR_VALUE, "sampled: round({r}) steps of a piece: beyond the C's int64", q);
    if (e.type != PY_OK) return model_from_py(err, &e);
    s->n = n, s->k = 0, s->counted = true;
    return 0;
}

int Sampler_next(Sampler *s, double point[2], bool *more, ModelError *err) {
    *more = true;
    if (s->segment < 0) {
        point[0] = 0.0, point[1] = 0.0;
        s->segment = 0;
        return 0;
    }
    while (s->segment < 5) {
        if (!s->counted && count_steps(s, err)) return (int)err->kind;
        if (s->k < s->n) {
            s->k++;
            double u = profile((double)s->k / (double)s->n);
            return segment_point(&s->segments[s->segment], s->loop->radius, u, point, err);
        }
        s->segment++;
        s->counted = false;
    }
    *more = false;
    return 0;
}

int attitude_timed(const Loop *loop, double speed, double h, Loop *out, ModelError *err) {
    double arc = 2.0 * PI * loop->radius;
    double lengths[5] = {py_hypot(loop->ax, loop->ay), py_hypot(loop->lx, loop->ly), arc * loop->turns,
                         py_hypot(loop->lx, loop->ly), py_hypot(loop->ax, loop->ay)};
    py_err e = {PY_OK, NULL};
    double arc_speed = py_min(speed, py_div(arc, (double)STEPS_PER_TURN * h, &e));
    if (e.type != PY_OK) return model_from_py(err, &e);
    *out = *loop;
    for (int i = 0; i < 5; i++) {
        if (!(lengths[i] > 0)) {
            out->times[i] = 0.0;
            continue;
        }
        double x = py_div(py_div(PEAK * lengths[i], i == 2 ? arc_speed : speed, &e), h, &e);
        if (e.type != PY_OK) return model_from_py(err, &e);
        double c = ceil(x - 1e-9);
        (void)py_ceil(x - 1e-9, &e); /* its errors (an int beyond int64 is still the double c) */
        if (e.type != PY_OK && e.type != PY_INT_RANGE) return model_from_py(err, &e);
        if (c == 0.0) c = 0.0; /* math.ceil(-0.5) is the int 0, which is +0.0 as a float */
        out->times[i] = c * h;
    }
    return 0;
}

/* ---- check -------------------------------------------------------------------------------- */

/* What check does with the row of the ball centre c: its e (E moves by twice the ball), its v (to
 * the next row's e, or 0 for the last), its ball offset from z0 in board axes; kept. */
typedef struct {
    const Geometry *geometry;
    const Limits *limits;
    const double *e0;
    const double *z0;
    double cs, sn, h;
} Checked;

static void check_row(const Checked *ck, const double c[2], const double *next, Kept *kept) {
    double e[2] = {ck->e0[0] + 2.0 * c[0], ck->e0[1] + 2.0 * c[1]};
    double v[2] = {0.0, 0.0};
    if (next) {
        double e_next[2] = {ck->e0[0] + 2.0 * next[0], ck->e0[1] + 2.0 * next[1]};
        v[0] = (e_next[0] - e[0]) / ck->h;
        v[1] = (e_next[1] - e[1]) / ck->h;
    }
    double zx = ck->z0[0] - c[0], zy = ck->z0[1] - c[1];
    double bx = ck->cs * zx + ck->sn * zy, by = -ck->sn * zx + ck->cs * zy;
    schedule_keep_row(ck->geometry, ck->limits, e, v, bx, by, kept);
}

int attitude_check(const Loop *loop, const Geometry *geometry, const Limits *limits, const double e0[2],
                   const double z0[2], double theta_e, double h, Choice *out, ModelError *err) {
    py_err trig = {PY_OK, NULL}; /* raised after sampled, as the Python computes cos, sin after it */
    Checked ck = {geometry, limits, e0, z0, 0.0, 0.0, h};
    py_cos_sin(theta_e, &ck.cs, &ck.sn, &trig);
    Sampler s;
    Sampler_init(&s, loop, h);
    Kept kept = schedule_kept_start();
    double prev[2], point[2];
    bool more = true, have_prev = false;
    while (more) {
        if (Sampler_next(&s, point, &more, err)) return (int)err->kind;
        if (!more) break;
        if (have_prev) check_row(&ck, prev, point, &kept);
        prev[0] = point[0], prev[1] = point[1];
        have_prev = true;
    }
    if (have_prev) check_row(&ck, prev, NULL, &kept);
    if (trig.type != PY_OK) return model_from_py(err, &trig);
    out->loop = *loop;
    schedule_kept_result(limits, kept, &out->min_margin, &out->safe);
    return 0;
}

/* ---- candidates and plan ------------------------------------------------------------------ */

/* attitude._rho: sqrt((1 + angle / (2 pi turns)) ** 2 - 1). */
static int rho_of(double angle, int turns, double *rho, ModelError *err) {
    py_err e = {PY_OK, NULL};
    double p = py_pow(1.0 + angle / (2.0 * PI * (double)turns), 2.0, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    *rho = py_sqrt(p - 1.0, &e);
    return model_from_py(err, &e);
}

/* What the innermost loops of candidates share: the rotation's part being made. */
typedef struct {
    double r, speed, h;
    double fraction, rho;
    int turns;
    double ax, ay;
    double m[3]; /* the axis after the approach, A m (axis_sign applied) */
} Making;

/* The loops of one heading (ux, uy): sense, then side; each timed and stored with its key. */
static int add_heading(const Making *mk, double ux, double uy, AttitudeWork *w, ModelError *err) {
    double mx = mk->m[0], my = mk->m[1], mz = mk->m[2];
    double phi_m = py_atan2(mx * ux + my * uy, mz); /* from e_z towards u */
    static const double signs[2] = {1.0, -1.0};
    for (int i = 0; i < 2; i++) {
        double sense = signs[i];
        for (int j = 0; j < 2; j++) {
            double side = signs[j];
            double phi_c = py_atan2(side * mk->rho, -sense);
            py_err e = {PY_OK, NULL};
            double turn = py_remainder(phi_c - phi_m, 2.0 * PI, &e);
            if (e.type != PY_OK) return model_from_py(err, &e);
            Loop loop = {mk->ax,   mk->ay, mk->r * turn * ux, mk->r * turn * uy, mk->rho * mk->r,
                         sense,    side * uy, -side * ux,     (double)mk->turns, {0.0, 0.0, 0.0, 0.0, 0.0}};
            Loop *slot = &w->loops[w->count];
            if (attitude_timed(&loop, mk->speed, mk->h, slot, err)) return (int)err->kind;
            w->key[w->count] = Loop_duration(slot) / mk->fraction;
            w->count++;
        }
    }
    return 0;
}

/* The loops of one approach (ax, ay) for the axis m (axis_sign applied): its headings. */
static int add_approach(Making *mk, const double m[3], const double headings[N_HEADINGS][2], AttitudeWork *w,
                        ModelError *err) {
    Quaternion a;
    if (leg_quaternion(mk->ax, mk->ay, mk->r, &a, err)) return (int)err->kind;
    orientation_rotate(a, m, mk->m);
    double horizontal = py_hypot(mk->m[0], mk->m[1]);
    if (horizontal > 1e-9) return add_heading(mk, mk->m[0] / horizontal, mk->m[1] / horizontal, w, err);
    for (int k = 0; k < N_HEADINGS; k++)
        if (add_heading(mk, headings[k][0], headings[k][1], w, err)) return (int)err->kind;
    return 0;
}

/* The stable sort of the candidates by key (the Python's list.sort: a < b only), bottom-up merges. */
static void sort_candidates(AttitudeWork *w) {
    size_t n = w->count;
    uint16_t *a = w->order, *b = w->scratch;
    for (size_t i = 0; i < n; i++) a[i] = (uint16_t)i;
    for (size_t width = 1; width < n; width *= 2) {
        for (size_t lo = 0; lo < n; lo += 2 * width) {
            size_t mid = lo + width < n ? lo + width : n, hi = lo + 2 * width < n ? lo + 2 * width : n;
            size_t i = lo, j = mid, k = lo;
            while (i < mid && j < hi) b[k++] = w->key[a[j]] < w->key[a[i]] ? a[j++] : a[i++];
            while (i < mid) b[k++] = a[i++];
            while (j < hi) b[k++] = a[j++];
        }
        uint16_t *t = a;
        a = b, b = t;
    }
    if (a != w->order) memcpy(w->order, a, n * sizeof *a);
}

int attitude_candidates(const double rotation[3], double r, double speed, double h, AttitudeWork *w,
                        ModelError *err) {
    w->count = 0;
    double theta = sqrt(rotation[0] * rotation[0] + rotation[1] * rotation[1] + rotation[2] * rotation[2]);
    if (theta < 1e-12) return 0;
    double m[3] = {rotation[0] / theta, rotation[1] / theta, rotation[2] / theta};
    double approaches[N_APPROACHES][2], headings[N_HEADINGS][2];
    attitude_approaches(approaches);
    attitude_headings(headings);
    Making mk = {.r = r, .speed = speed, .h = h};
    for (int f = 0; f < N_FRACTIONS; f++) {
        mk.fraction = FRACTIONS[f];
        for (int which = 0; which < 2; which++) {
            double angle = which == 0 ? mk.fraction * theta : 2.0 * PI - mk.fraction * theta;
            double axis_sign = which == 0 ? 1.0 : -1.0;
            double signed_m[3] = {axis_sign * m[0], axis_sign * m[1], axis_sign * m[2]};
            for (mk.turns = 1; mk.turns <= 2; mk.turns++) {
                if (rho_of(angle, mk.turns, &mk.rho, err)) return (int)err->kind;
                for (int i = 0; i < N_APPROACHES; i++) {
                    mk.ax = approaches[i][0], mk.ay = approaches[i][1];
                    if (add_approach(&mk, signed_m, headings, w, err)) return (int)err->kind;
                }
            }
        }
    }
    sort_candidates(w);
    return 0;
}

int attitude_plan(const double rotation[3], double r, const Geometry *geometry, const Limits *limits,
                  const double e0[2], const double z0[2], double theta_e, double speed, double h, AttitudeWork *work,
                  Choice *chosen, bool *found, ModelError *err) {
    *found = false;
    if (attitude_candidates(rotation, r, speed, h, work, err)) return (int)err->kind;
    for (size_t i = 0; i < work->count; i++) {
        Choice choice;
        if (attitude_check(&work->loops[work->order[i]], geometry, limits, e0, z0, theta_e, h, &choice, err))
            return (int)err->kind;
        if (choice.safe) {
            *chosen = choice, *found = true;
            return 0;
        }
        if (!*found || choice.min_margin > chosen->min_margin) *chosen = choice, *found = true;
    }
    return 0;
}
