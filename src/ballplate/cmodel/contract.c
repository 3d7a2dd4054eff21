/* contract.c: model/contract.py in C (contract.h). */
#include "contract.h"

#include <math.h>
#include <string.h>

int contract_restart_not_below_stop(const ControllerParams *p, ModelError *err) {
    if (p->eps_restart == 0.0 || p->eps_restart >= p->eps_stop) return 0;
    return model_fail(err, ERR_VALUE, "eps_restart = {r}: must be >= eps_stop = {r} (or 0 for eps_stop)",
                      p->eps_restart, p->eps_stop);
}

int contract_goal_is_rotation(const ControllerParams *p, ModelError *err) {
    const double q[4] = {p->q_goal_w, p->q_goal_x, p->q_goal_y, p->q_goal_z};
    if (py_hypot_n(4, q) > 1e-6) return 0;
    return model_fail(err, ERR_VALUE, "q_goal_w .. q_goal_z = {t4}: must not all be 0 (|q| > 1e-6)", q);
}

int contract_goal_reachable(const ControllerParams *p, ModelError *err) {
    ModelError inner;
    double q1, q2;
    int kind = pantograph_inverse(&p->geometry, p->x_g, p->y_g, &q1, &q2, &inner);
    if (kind == ERR_NONE) return 0;
    if (!error_is_kinematics((ErrorKind)kind)) { /* not caught by the rule: raised as it is */
        if (err) *err = inner;
        return kind;
    }
    return model_fail(err, ERR_VALUE, "goal: {s}", inner.message);
}

int ControllerParams_q_goal(const ControllerParams *p, Quaternion *out, ModelError *err) {
    Quaternion q = {p->q_goal_w, p->q_goal_x, p->q_goal_y, p->q_goal_z};
    return orientation_normalised(q, out, err);
}

double ControllerParams_restart_threshold(const ControllerParams *p) {
    return p->eps_restart != 0.0 ? p->eps_restart : p->eps_stop; /* eps_restart or eps_stop */
}

double ControllerParams_budget(const ControllerParams *p) {
    return p->time_budget != 0.0 ? p->time_budget : INFINITY; /* time_budget or math.inf */
}

const char *Measurement_name(int i) {
    static const char *const names[MEASUREMENT_FIELDS] = {"xb", "yb", "xe", "ye", "theta_e", "q1",
                                                          "q2", "ball_qw", "ball_qx", "ball_qy", "ball_qz"};
    return i >= 0 && i < MEASUREMENT_FIELDS ? names[i] : "";
}

const char *Measurement_unit(int i) {
    static const char *const units[MEASUREMENT_FIELDS] = {"m", "m", "m", "m", "rad", "rad",
                                                          "rad", "1", "1", "1", "1"};
    return i >= 0 && i < MEASUREMENT_FIELDS ? units[i] : "";
}

Measurement Measurement_of(const PlantOutputs *y, const double *ball, size_t n_ball) {
    Measurement m = {y->xb, y->yb, y->xe, y->ye, y->theta_e, y->q1, y->q2,
                     y->ball_qw, y->ball_qx, y->ball_qy, y->ball_qz};
    if (ball && n_ball >= 2) m.xb = ball[0], m.yb = ball[1];
    if (ball && n_ball >= 6) m.ball_qw = ball[2], m.ball_qx = ball[3], m.ball_qy = ball[4], m.ball_qz = ball[5];
    return m;
}

double Measurement_at(const Measurement *y, int i) {
    const double v[MEASUREMENT_FIELDS] = {y->xb, y->yb, y->xe, y->ye, y->theta_e, y->q1,
                                          y->q2, y->ball_qw, y->ball_qx, y->ball_qy, y->ball_qz};
    return i >= 0 && i < MEASUREMENT_FIELDS ? v[i] : NAN;
}

Command Command_default(void) {
    Command c;
    memset(&c, 0, sizeof c);
    c.design = -1;
    c.orientation_error = NAN;
    c.tilt_error = NAN;
    return c;
}

bool Budget_exhausted(const Budget *b, const ControllerParams *p) {
    return 0 <= p->max_restarts && p->max_restarts < b->excursions;
}

int64_t Budget_restarts(const Budget *b) { return b->excursions - 1 > 0 ? b->excursions - 1 : 0; }

ControllerState ControllerState_default(void) {
    ControllerState st;
    memset(&st, 0, sizeof st);
    st.excursion.direction = 1;
    st.excursion.design = -1;
    return st;
}
