/* loops.c: model/loops.py in C (loops.h). */
#include "loops.h"

#include <math.h>
#include <string.h>

#include "linalg.h"

#define PI 3.141592653589793 /* math.pi */

double loops_measured(const Measurement *y, double q[4]) {
    q[0] = y->ball_qw, q[1] = y->ball_qx, q[2] = y->ball_qy, q[3] = y->ball_qz;
    return sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]); /* >= 0 or NaN: math.sqrt never raises */
}

bool loops_is_rotation(double norm) { return 0.5 <= norm && norm <= 1.5; }

static Quaternion quaternion(const double q[4]) { return (Quaternion){q[0], q[1], q[2], q[3]}; }

int loops_errors(const ControllerParams *p, const Measurement *y, double out[2], ModelError *err) {
    double q[4];
    double n = loops_measured(y, q);
    if (!loops_is_rotation(n)) {
        out[0] = NAN, out[1] = NAN;
        return 0;
    }
    Quaternion unit = {q[0] / n, q[1] / n, q[2] / n, q[3] / n}, goal;
    if (ControllerParams_q_goal(p, &goal, err)) return (int)err->kind;
    out[0] = py_degrees(orientation_angle_between(unit, goal));
    out[1] = py_degrees(orientation_tilt_between(unit, goal));
    return 0;
}

void loops_watch(const ControllerParams *p, InputWatch *w, const Measurement *y) {
    const double q[4] = {y->ball_qw, y->ball_qx, y->ball_qy, y->ball_qz};
    const double centre[2] = {y->xe + y->xb, y->ye + y->yb};
    if (!w->has_q_first) {
        memcpy(w->q_first, q, sizeof q);
        w->has_q_first = true;
        memcpy(w->centre_prev, centre, sizeof centre);
        return;
    }
    /* q != q_first: the tuples' elements by == (the inputs are finite: no NaN, whose identity
     * Python's tuple comparison would look at first) */
    w->q_moved = !(q[0] == w->q_first[0] && q[1] == w->q_first[1] && q[2] == w->q_first[2] && q[3] == w->q_first[3]);
    w->rolled += py_hypot(centre[0] - w->centre_prev[0], centre[1] - w->centre_prev[1]) / p->ball_radius;
    memcpy(w->centre_prev, centre, sizeof centre);
}

int loops_check_live(const ControllerParams *p, const InputWatch *w, ModelError *err) {
    if (w->q_moved || !(w->rolled > STALE_ROLL)) return 0;
    return model_fail(err, ERR_VALUE,
                      "inputs ball_qw..ball_qz = {t4} have not changed since the first step, though the ball has "
                      "rolled {.3g} rad since (its centre {.3g} m): not a measurement of this ball (not connected, "
                      "or delayed longer than the run so far); connect them to the plant's ball_q*_sensed (or "
                      "ball_q*), or use orientation_mode 0",
                      w->q_first, w->rolled, w->rolled * p->ball_radius);
}

int loops_averaged(const ControllerParams *p, LoopFlight *st, const Measurement *y, double q[4], bool *found,
                   ModelError *err) {
    double reading[4];
    double norm = loops_measured(y, reading);
    *found = false;
    if (!loops_is_rotation(norm))
        return model_fail(err, ERR_VALUE,
                          "inputs ball_qw..ball_qz = {t4}: not a rotation (|q| = {.3g}, must be within 0.5 to 1.5); "
                          "connect them to the plant's ball_q*_sensed (or ball_q*)",
                          reading, norm);
    if (p->orientation_samples == 1) {
        memcpy(q, reading, sizeof reading);
        *found = true;
        return 0;
    }
    double sign = st->q_count == 0 || linalg_dot(4, st->q_sum, reading) >= 0.0 ? 1.0 : -1.0;
    for (int i = 0; i < 4; i++) st->q_sum[i] = st->q_sum[i] + sign * reading[i];
    st->q_count = st->q_count + 1;
    if (st->q_count < p->orientation_samples) return 0;
    Quaternion mean;
    if (orientation_normalised(quaternion(st->q_sum), &mean, err)) return (int)err->kind;
    memset(st->q_sum, 0, sizeof st->q_sum);
    st->q_count = 0;
    q[0] = mean.w, q[1] = mean.x, q[2] = mean.y, q[3] = mean.z;
    *found = true;
    return 0;
}

int loops_error(const ControllerParams *p, const double q[4], double *out, ModelError *err) {
    Quaternion unit, goal;
    if (orientation_normalised(quaternion(q), &unit, err)) return (int)err->kind;
    if (ControllerParams_q_goal(p, &goal, err)) return (int)err->kind;
    if (p->orientation_mode == ORIENTATION_MODE_TILT)
        *out = py_degrees(orientation_tilt_between(unit, goal));
    else
        *out = py_degrees(orientation_angle_between(unit, goal));
    return 0;
}

int loops_start(const ControllerParams *p, ControllerState *st, const Measurement *y, const double q[4], double h,
                AttitudeWork *work, bool *started, ModelError *err) {
    *started = false;
    if (Budget_exhausted(&st->budget, p)) {
        st->budget.holding = true;
        return 0;
    }
    Quaternion goal;
    double rotation[3];
    if (ControllerParams_q_goal(p, &goal, err)) return (int)err->kind;
    bool tilt_only = p->orientation_mode != ORIENTATION_MODE_ATTITUDE;
    if (orientation_rotation_to(quaternion(q), goal, tilt_only, rotation, err)) return (int)err->kind;
    const double e0[2] = {y->xe, y->ye}, z0[2] = {y->xb, y->yb};
    Choice choice;
    bool found;
    if (attitude_plan(rotation, p->ball_radius, &p->geometry, &p->limits, e0, z0, y->theta_e, p->loop_speed, h,
                      work, &choice, &found, err))
        return (int)err->kind;
    if (!found) return 0;
    st->budget.excursions = st->budget.excursions + 1, st->phase = LOOP;
    LoopFlight *flight = &st->loop;
    flight->loops = flight->loops + 1, flight->time = 0.0;
    flight->loop = choice.loop, flight->has_loop = true;
    flight->start = (LoopStart){y->q1, y->q2, y->theta_e, y->xe + y->xb, y->ye + y->yb, y->xe, y->ye};
    flight->has_start = true;
    *started = true;
    return 0;
}

/* fly's target motor angles (not the last step): the board centre to where the planned path puts
 * the ball at t_next, corrected by TRACK_GAIN of its distance from the path now; each angle the
 * measured one's nearest turn. */
static int tracked(const ControllerParams *p, const LoopFlight *flight, const Measurement *y, double t_next,
                   double *q1, double *q2, ModelError *err) {
    const LoopStart *s = &flight->start;
    double n[2], c[2];
    if (attitude_position(&flight->loop, flight->time, n, err)) return (int)err->kind;
    if (attitude_position(&flight->loop, t_next, c, err)) return (int)err->kind;
    double off_x = s->cx + n[0] - (y->xe + y->xb), off_y = s->cy + n[1] - (y->ye + y->yb);
    if (pantograph_inverse(&p->geometry, s->ex + 2.0 * (c[0] + TRACK_GAIN * off_x),
                           s->ey + 2.0 * (c[1] + TRACK_GAIN * off_y), q1, q2, err))
        return (int)err->kind;
    py_err e = {PY_OK, NULL};
    *q1 = y->q1 + py_remainder(*q1 - y->q1, 2.0 * PI, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    *q2 = y->q2 + py_remainder(*q2 - y->q2, 2.0 * PI, &e);
    return model_from_py(err, &e);
}

int loops_fly(const ControllerParams *p, ControllerState *st, const Measurement *y, double h, const Pose *pose,
              double q_dot[3], ModelError *err) {
    LoopFlight *flight = &st->loop;
    double t_next = flight->time + h;
    bool last = t_next >= Loop_duration(&flight->loop) - 0.5 * h;
    double q1, q2;
    if (last)
        q1 = flight->start.q1, q2 = flight->start.q2;
    else if (tracked(p, flight, y, t_next, &q1, &q2, err))
        return (int)err->kind;
    Pose target;
    if (pantograph_forward(&p->geometry, q1, q2, &target, err)) return (int)err->kind;
    const Pose *at[2] = {pose, &target};
    for (int i = 0; i < 2; i++) {
        double unused1, unused2; /* joint_speeds raises SingularityError, naming the pose */
        if (at[i]->margin <= p->margin_limit &&
            pantograph_joint_speeds(at[i], 0.0, 0.0, p->margin_limit, &unused1, &unused2, err))
            return (int)err->kind;
    }
    py_err e = {PY_OK, NULL};
    double q3_dot = py_div(flight->start.theta_e - y->theta_e - (target.phi1 - pose->phi1), h, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    flight->time = t_next;
    if (last) {
        st->phase = 0;
        flight->has_loop = false, flight->has_start = false;
        memset(&flight->loop, 0, sizeof flight->loop);
        memset(&flight->start, 0, sizeof flight->start);
    }
    q_dot[0] = (q1 - y->q1) / h, q_dot[1] = (q2 - y->q2) / h, q_dot[2] = q3_dot;
    return 0;
}
