/* The controller's structs (contract.h) as flat rows of doubles, in the Python's field order, for
 * the harnesses of contract, loops and timestate (tests/helpers/controller_cases.py writes and
 * reads the same rows): a None field is its has_ flag (0 or 1) and then its value's doubles, an int
 * or a bool a double, an attitude.Loop its 14 doubles (fields, then times). Test code, not the
 * model. */
#ifndef BALLPLATE_TESTS_CONTROLLER_ROWS_H
#define BALLPLATE_TESTS_CONTROLLER_ROWS_H

#include <string.h>

#include "contract.h"

#define PARAMS_ROW 37
#define STATE_ROW 64
#define MEASUREMENT_ROW 11
#define COMMAND_ROW 16
#define LOOP_ROW 14

static inline Loop row_loop(const double *v) {
    Loop loop = {v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], {v[9], v[10], v[11], v[12], v[13]}};
    return loop;
}

static inline void loop_row(const Loop *loop, double *out) {
    const double v[LOOP_ROW] = {loop->ax, loop->ay, loop->lx, loop->ly, loop->radius, loop->sense, loop->tx,
                                loop->ty, loop->turns, loop->times[0], loop->times[1], loop->times[2],
                                loop->times[3], loop->times[4]};
    memcpy(out, v, sizeof v);
}

static inline ControllerParams row_params(const double *v) {
    ControllerParams p;
    p.geometry = (Geometry){v[0], v[1]};
    p.x_g = v[2], p.y_g = v[3], p.mu3_max = v[4];
    p.weights = (LqWeights){v[5], v[6], v[7], v[8]};
    p.eps_stop = v[9], p.tau_max = v[10], p.turn_margin = v[11], p.margin_limit = v[12];
    p.turn_rule = (TurnRule)(int)v[13], p.family_size = (int64_t)v[14];
    p.limits = (Limits){v[15], v[16], v[17], v[18], v[19], v[20]};
    p.recheck = v[21], p.eps_restart = v[22], p.max_restarts = (int64_t)v[23], p.time_budget = v[24];
    p.mismatch_tol = v[25], p.motor_lag = v[26], p.command_delay = (int64_t)v[27];
    p.orientation_mode = (OrientationMode)(int)v[28];
    p.q_goal_w = v[29], p.q_goal_x = v[30], p.q_goal_y = v[31], p.q_goal_z = v[32];
    p.orientation_tol = v[33], p.ball_radius = v[34], p.loop_speed = v[35];
    p.orientation_samples = (int64_t)v[36];
    return p;
}

static inline Measurement row_measurement(const double *v) {
    Measurement y = {v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10]};
    return y;
}

static inline void command_row(const Command *c, double *out) {
    const double v[COMMAND_ROW] = {c->q1_dot,   c->q2_dot,   c->q3_dot,          c->mu1,
                                   c->mu2,      c->mu3,      (double)c->phase,   (double)c->switches,
                                   (double)c->design, (double)c->delay, (double)c->restarts, c->holding,
                                   c->chi_norm, c->converged, c->orientation_error, c->tilt_error};
    memcpy(out, v, sizeof v);
}

/* The rows of the sub-states, in place: *v advances past each. */
static inline void state_from(const double **v, ControllerState *st) {
    const double *p = *v;
    st->phase = (int64_t)p[0], st->switches = (int64_t)p[1];
    st->started = p[2] != 0.0, st->converged = p[3] != 0.0, st->held_start = p[4] != 0.0;
    memcpy(st->last_q_dot, p + 5, 3 * sizeof(double));
    memcpy(st->motor_speeds, p + 8, 3 * sizeof(double));
    p += 11;
    DelayWatch *d = &st->delay;
    d->detected = (int64_t)p[0], d->has_theta_prev = p[1] != 0.0, d->theta_prev = p[2], d->h_prev = p[3];
    d->mu3_sent[0] = p[4], d->mu3_sent[1] = p[5], d->stalled = p[6] != 0.0;
    p += 7;
    st->excursion = (Excursion){(int64_t)p[0], (int64_t)p[1], p[2]};
    st->budget = (Budget){(int64_t)p[3], p[4], p[5] != 0.0};
    p += 6;
    LoopFlight *f = &st->loop;
    f->has_loop = p[0] != 0.0, f->loop = row_loop(p + 1);
    f->has_start = p[15] != 0.0;
    f->start = (LoopStart){p[16], p[17], p[18], p[19], p[20], p[21], p[22]};
    f->time = p[23], f->loops = (int64_t)p[24], f->oriented = p[25] != 0.0;
    memcpy(f->q_sum, p + 26, 4 * sizeof(double));
    f->q_count = (int64_t)p[30];
    p += 31;
    InputWatch *w = &st->watch;
    w->has_q_first = p[0] != 0.0;
    memcpy(w->q_first, p + 1, 4 * sizeof(double));
    w->q_moved = p[5] != 0.0, w->rolled = p[6], w->centre_prev[0] = p[7], w->centre_prev[1] = p[8];
    *v = p + 9;
}

static inline ControllerState row_state(const double *v) {
    ControllerState st;
    state_from(&v, &st);
    return st;
}

static inline void state_row(const ControllerState *st, double *out) {
    double *p = out;
    const double head[11] = {(double)st->phase, (double)st->switches, st->started, st->converged, st->held_start,
                             st->last_q_dot[0], st->last_q_dot[1], st->last_q_dot[2], st->motor_speeds[0],
                             st->motor_speeds[1], st->motor_speeds[2]};
    memcpy(p, head, sizeof head), p += 11;
    const DelayWatch *d = &st->delay;
    const double delay[7] = {(double)d->detected, d->has_theta_prev, d->theta_prev, d->h_prev,
                             d->mu3_sent[0], d->mu3_sent[1], d->stalled};
    memcpy(p, delay, sizeof delay), p += 7;
    const double eb[6] = {(double)st->excursion.direction, (double)st->excursion.design, st->excursion.recheck_at,
                          (double)st->budget.excursions, st->budget.elapsed, st->budget.holding};
    memcpy(p, eb, sizeof eb), p += 6;
    const LoopFlight *f = &st->loop;
    p[0] = f->has_loop, loop_row(&f->loop, p + 1), p[15] = f->has_start;
    const LoopStart *s = &f->start;
    const double rest[15] = {s->q1, s->q2, s->theta_e, s->cx, s->cy, s->ex, s->ey, f->time, (double)f->loops,
                             f->oriented, f->q_sum[0], f->q_sum[1], f->q_sum[2], f->q_sum[3], (double)f->q_count};
    memcpy(p + 16, rest, sizeof rest), p += 31;
    const InputWatch *w = &st->watch;
    const double watch[9] = {w->has_q_first, w->q_first[0], w->q_first[1], w->q_first[2], w->q_first[3],
                             w->q_moved, w->rolled, w->centre_prev[0], w->centre_prev[1]};
    memcpy(p, watch, sizeof watch);
}

#endif /* BALLPLATE_TESTS_CONTROLLER_ROWS_H */
