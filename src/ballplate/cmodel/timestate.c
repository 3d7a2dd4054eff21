/* timestate.c: model/timestate.py in C (timestate.h). A Python int times a float (sigma * tau,
 * -sigma * ...) is the int made a double times the float, as CPython converts it; x ** 2 is
 * py_pow(x, 2.0) (float_pow). */
#include "timestate.h"

#include <float.h>
#include <math.h>
#include <string.h>

#include "loops.h"

/* ---- module functions --------------------------------------------------------------------- */

int timestate_check_measurement(const Geometry *g, const Measurement *y, double h, ModelError *err) {
    double reach = 2.0 * g->l + g->d; /* m: no point of the plant (or a ball on its board) is this far out */
    const double limits[MEASUREMENT_FIELDS] = {reach,       reach,       reach, reach, ANGLE_LIMIT, ANGLE_LIMIT,
                                               ANGLE_LIMIT, 2.0,         2.0,   2.0,   2.0};
    for (int i = 0; i < MEASUREMENT_FIELDS; i++) {
        double value = Measurement_at(y, i), limit = limits[i];
        if (!(-limit <= value && value <= limit)) {
            const char *unit = Measurement_unit(i);
            return model_fail(err, ERR_VALUE, "input {s} = {r} {s}: must be finite and within +/-{g} {s}",
                              Measurement_name(i), value, unit, limit, unit);
        }
    }
    if (!(0.0 < h && h < INFINITY)) return model_fail(err, ERR_VALUE, "h = {r} s: must be finite and > 0", h);
    return 0;
}

int timestate_chi_norm(const double xi[4], double tau, double *out, ModelError *err) {
    py_err e = {PY_OK, NULL};
    double s = py_pow(xi[0], 2.0, &e) + py_pow(xi[1], 2.0, &e) + py_pow(xi[2], 2.0, &e) + py_pow(xi[3], 2.0, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    *out = py_sqrt(s + tau * tau, &e);
    return model_from_py(err, &e);
}

/* timestate._landing: |xi| on arrival at tau = 0 under the return closed loop `back`. */
static int landing(const Modes *back, const double xi[4], double tau, double *out, ModelError *err) {
    double y[4];
    if (Modes_at(back, xi, -tau, y, err)) return (int)err->kind;
    *out = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2] + y[3] * y[3]); /* >= 0 or NaN: math.sqrt never raises */
    return 0;
}

/* ---- the controller ----------------------------------------------------------------------- */

int TimeStateController_init(TimeStateController *c, const ControllerParams *params, const LqWeights *family,
                             size_t n_family, ModelError *err) {
    c->params = *params;
    if (Design_init(&c->fixed, &params->weights, err)) return (int)err->kind;
    if (!family) family = FAMILY, n_family = FAMILY_SIZE;
    size_t n = params->family_size < 0 ? 0 : (size_t)params->family_size; /* family[:family_size] */
    n = n < n_family ? n : n_family;
    c->n_designs = 0;
    if (params->turn_rule == TURN_RULE_SCHEDULED) {
        if (n > FAMILY_SIZE)
            return model_fail(err, ERR_VALUE, "family_size = {d}: more designs than the C holds ({d})",
                              (long long)n, (long long)FAMILY_SIZE);
        for (size_t i = 0; i < n; i++, c->n_designs++)
            if (Design_init(&c->designs[i], &family[i], err)) return (int)err->kind;
    }
    /* plant.PlantParams(p.geometry, board_half_width=sys.float_info.max, margin_limit=0.0), the
     * other fields at PlantParams' defaults */
    c->plant_model = (PlantParams){params->geometry, DBL_MAX, 0.0, 50.0, SPEED_LIMIT_MODE_REFUSE, 0.02, 0.5, 0.0};
    plant_constants(&c->plant_constants);
    c->state = ControllerState_default();
    return 0;
}

void TimeStateController_reset(TimeStateController *c) { c->state = ControllerState_default(); }

int TimeStateController_predicted_landing(const TimeStateController *c, const double xi[4], double tau, double *out,
                                          ModelError *err) {
    return landing(&c->fixed.down, xi, tau, out, err); /* _modes: the fixed design's landing for +1 */
}

/* _excursion(): the outbound and return gains and the landing modes of the excursion flown. */
static void excursion(const TimeStateController *c, const double **k_out, const double **k_back,
                      const Modes **landing_modes) {
    const Excursion *x = &c->state.excursion;
    const Design *d = x->design >= 0 ? &c->designs[x->design] : &c->fixed;
    const Modes *out;
    Design_gains(d, (int)x->direction, k_out, k_back);
    Design_loops(d, (int)x->direction, &out, landing_modes);
}

/* The fields of a Command that report the controller's state (_diagnostics), on Command(). */
static Command diagnostics(const TimeStateController *c, int64_t delay, double chi_norm, const double errors[2]) {
    const ControllerState *st = &c->state;
    Command cmd = Command_default();
    cmd.switches = st->switches, cmd.design = st->excursion.design, cmd.delay = delay;
    cmd.restarts = Budget_restarts(&st->budget), cmd.holding = st->budget.holding;
    cmd.chi_norm = chi_norm, cmd.orientation_error = errors[0], cmd.tilt_error = errors[1];
    return cmd;
}

/* _done(): stopped at the goal, the position and the orientation as orientation_mode asks. */
static bool done(const TimeStateController *c) {
    const ControllerState *st = &c->state;
    return st->converged && st->phase == 0 &&
           (c->params.orientation_mode == ORIENTATION_MODE_POSITION || st->loop.oriented);
}

/* _detect_delay(theta_e) */
static void detect_delay(TimeStateController *c, double theta_e) {
    DelayWatch *d = &c->state.delay;
    double advance = theta_e - d->theta_prev;
    d->stalled = advance == 0.0 && d->mu3_sent[0] != 0.0 && d->mu3_sent[1] != 0.0;
    double off_0 = fabs(advance - d->mu3_sent[0] * d->h_prev);
    double off_1 = fabs(advance - d->mu3_sent[1] * d->h_prev);
    if (off_0 <= DELAY_TOL && DELAY_TOL < off_1)
        d->detected = 0;
    else if (off_1 <= DELAY_TOL && DELAY_TOL < off_0)
        d->detected = 1;
}

/* _consistent(pose, y): pose NULL for None. */
static bool consistent(const TimeStateController *c, const Pose *pose, const Measurement *y) {
    return pose != NULL && fabs(pose->xe - y->xe) + fabs(pose->ye - y->ye) <= c->params.mismatch_tol;
}

/* _check_consistent(pose, y) */
static int check_consistent(const TimeStateController *c, const Pose *pose, const Measurement *y, ModelError *err) {
    if (consistent(c, pose, y)) return 0;
    const Geometry *g = &c->params.geometry;
    return model_fail(err, ERR_KINEMATICS,
                      "inputs inconsistent with l = {r} m, d = {r} m: q1, q2 put E at ({.9g}, {.9g}) m but the "
                      "inputs say ({.9g}, {.9g}) m; plant and controller must have the same l and d",
                      g->l, g->d, pose->xe, pose->ye, y->xe, y->ye);
}

/* _predict(y, h): the plant measured at t + h under the command acting over [t, t + h]. */
static int predict(const TimeStateController *c, const Measurement *y, double h, Measurement *out, ModelError *err) {
    const PlantParams *pp = &c->plant_model;
    Pose pose;
    if (pantograph_forward(&pp->geometry, y->q1, y->q2, &pose, err)) return (int)err->kind;
    if (check_consistent(c, &pose, y, err)) return (int)err->kind;
    double q3 = y->theta_e - pose.phi1; /* theta_e = phi1 + q3 */
    double q[4];
    double norm = loops_measured(y, q);
    PlantState s = {y->q1, y->q2, q3, y->xb, y->yb, q[0], q[1], q[2], q[3], 0.0, 0.0, 0.0, 0.0};
    const double *u = c->state.last_q_dot;
    if (plant_step(pp, &c->plant_constants, &s, u[0], u[1], u[2], h, loops_is_rotation(norm), NULL, &s, err))
        return (int)err->kind;
    PlantOutputs o;
    if (plant_outputs(pp, &s, NULL, &o, err)) return (int)err->kind;
    *out = Measurement_of(&o, NULL, 0);
    return 0;
}

/* _lagged(u, h): the modelled motor speeds after h s of the command u, from motor_speeds. */
static int lagged(const TimeStateController *c, const double u[3], double h, double out[3], ModelError *err) {
    py_err e = {PY_OK, NULL};
    double decay = py_exp(py_div(-h, c->params.motor_lag, &e), &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    const double *w = c->state.motor_speeds;
    double v[3];
    for (int i = 0; i < 3; i++) v[i] = u[i] + (w[i] - u[i]) * decay;
    memcpy(out, v, sizeof v);
    return 0;
}

/* _at_rest(y, w): where the plant measured as y would come to rest if the command stopped now. */
static int at_rest(const TimeStateController *c, const Measurement *y, const double w[3], Measurement *out,
                   ModelError *err) {
    const Geometry *g = &c->params.geometry;
    double lag = c->params.motor_lag;
    Pose pose, rest;
    bool found;
    if (pantograph_forward(g, y->q1, y->q2, &pose, err)) return (int)err->kind;
    double q1 = y->q1 + lag * w[0], q2 = y->q2 + lag * w[1];
    if (pantograph_forward_or_none(g, q1, q2, &rest, &found, err)) return (int)err->kind;
    if (!found) {
        *out = *y;
        return 0;
    }
    double theta = rest.phi1 + (y->theta_e - pose.phi1) + lag * w[2]; /* theta_e = phi1 + q3 */
    py_err e = {PY_OK, NULL};
    pycomplex turn = c_exp(c_prod(c_make(0.0, 0.5), c_real(theta - y->theta_e)), &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    pycomplex z = c_diff(c_prod(turn, c_make(y->xb, y->yb)),
                         c_rprod(0.5, c_make(rest.xe - pose.xe, rest.ye - pose.ye)));
    *out = *y;
    out->xb = z.re, out->yb = z.im, out->xe = rest.xe, out->ye = rest.ye;
    out->theta_e = theta, out->q1 = q1, out->q2 = q2;
    return 0;
}

/* ---- the phase machine -------------------------------------------------------------------- */

/* _small(xi, tau): what the turn test compares with turn_margin eps_stop. */
static int small(const TimeStateController *c, const double xi[4], double tau, double *out, ModelError *err) {
    if (c->params.turn_rule == TURN_RULE_PAPER) {
        py_err e = {PY_OK, NULL};
        double s = py_pow(xi[0], 2.0, &e) + py_pow(xi[1], 2.0, &e) + py_pow(xi[2], 2.0, &e) + py_pow(xi[3], 2.0, &e);
        *out = py_sqrt(s, &e) * c->params.turn_margin;
        return model_from_py(err, &e);
    }
    const double *k_out, *k_back;
    const Modes *back;
    excursion(c, &k_out, &k_back, &back);
    return landing(back, xi, tau, out, err);
}

/* _plan(xi, tau, directions, designs): the scheduler's choice among n designs. */
static int plan(const TimeStateController *c, const double xi[4], double tau, const int *directions, int n_directions,
                const Design *designs, int n, Plan *chosen, bool *found, ModelError *err) {
    const ControllerParams *p = &c->params;
    const double goal[2] = {p->x_g, p->y_g};
    return schedule_plan(designs, n, &p->geometry, goal, &p->limits, xi, tau, p->turn_margin * p->eps_stop,
                         p->tau_max, p->mu3_max, directions, n_directions, chosen, found, err);
}

/* Where the Python reads .design of the None that schedule.plan returned (no candidate: never,
 * for tau_max > 0), its AttributeError. */
static int no_plan(ModelError *err) {
    return model_fail(err, ERR_VALUE, "'NoneType' object has no attribute 'design'");
}

/* _start_excursion(xi, tau) */
static int start_excursion(TimeStateController *c, const double xi[4], double tau, ModelError *err) {
    ControllerState *st = &c->state;
    if (Budget_exhausted(&st->budget, &c->params)) {
        st->budget.holding = true, st->phase = 0;
        return 0;
    }
    st->budget.excursions = st->budget.excursions + 1;
    if (c->n_designs) {
        static const int both[2] = {1, -1};
        Plan chosen;
        bool found;
        if (plan(c, xi, tau, both, 2, c->designs, c->n_designs, &chosen, &found, err)) return (int)err->kind;
        if (!found) return no_plan(err);
        st->excursion.design = chosen.design, st->excursion.direction = chosen.direction;
        st->excursion.recheck_at = (double)st->excursion.direction * tau + c->params.recheck;
    } else {
        st->excursion.design = -1, st->excursion.direction = 1;
    }
    st->phase = st->excursion.direction;
    return 0;
}

/* _recheck(xi, tau): re-plan the rest of the excursion where it no longer keeps the limits. */
static int recheck(TimeStateController *c, const double xi[4], double tau, ModelError *err) {
    Excursion *x = &c->state.excursion;
    const int direction[1] = {(int)x->direction};
    Plan flown, replanned;
    bool found;
    if (plan(c, xi, tau, direction, 1, &c->designs[x->design], 1, &flown, &found, err)) return (int)err->kind;
    if (found && !flown.safe) { /* (None: tau at tau_max, the turn is now) */
        if (plan(c, xi, tau, direction, 1, c->designs, c->n_designs, &replanned, &found, err)) return (int)err->kind;
        if (!found) return no_plan(err);
        x->design = replanned.design;
    }
    x->recheck_at = (double)x->direction * tau + c->params.recheck;
    return 0;
}

/* The outbound phase at a sample: re-check, then turn if bounded or the landing is small. */
static int outbound(TimeStateController *c, const double xi[4], double tau, double sigma, ModelError *err) {
    const ControllerParams *p = &c->params;
    ControllerState *st = &c->state;
    bool bounded = sigma * tau >= p->tau_max && p->turn_rule != TURN_RULE_PAPER;
    if (!bounded && c->n_designs && sigma * tau >= st->excursion.recheck_at) /* (at tau_max it turns: no plan) */
        if (recheck(c, xi, tau, err)) return (int)err->kind;
    bool turn = bounded;
    if (!turn) {
        double s;
        if (small(c, xi, tau, &s, err)) return (int)err->kind;
        turn = s <= p->turn_margin * p->eps_stop;
    }
    if (turn) st->phase = (int64_t)-sigma, st->switches = st->switches + 1;
    return 0;
}

/* _turn_or_land(xi, tau, chi_norm): start, turn, land, stop or start over. */
static int turn_or_land(TimeStateController *c, const double xi[4], double tau, double chi_norm, ModelError *err) {
    const ControllerParams *p = &c->params;
    ControllerState *st = &c->state;
    if (st->budget.holding) return 0;
    if (st->converged && chi_norm > ControllerParams_restart_threshold(p)) /* moved off the goal: start over */
        st->started = st->converged = false;
    if (!st->started) {
        st->started = true;
        if (chi_norm <= p->eps_stop)
            st->converged = true;
        else if (start_excursion(c, xi, tau, err))
            return (int)err->kind;
    }
    int64_t sigma = st->excursion.direction;
    double s = (double)sigma;
    if (st->phase == sigma && s * tau > 0.0) return outbound(c, xi, tau, s, err);
    if (st->phase == -sigma && s * tau <= LAND_TOL) {
        if (chi_norm <= p->eps_stop) {
            st->phase = 0, st->converged = true;
        } else {
            if (start_excursion(c, xi, tau, err)) return (int)err->kind;
            if (st->phase == sigma) st->switches = st->switches + 1; /* tau turns back */
        }
    }
    return 0;
}

/* ---- the command -------------------------------------------------------------------------- */

/* _fly(y, h, delay, chi_norm, errors): the step of an orientation loop, theta_e held still. */
static int fly(TimeStateController *c, const Measurement *y, double h, int64_t delay, double chi_norm,
               const double errors[2], Command *cmd, ModelError *err) {
    Pose pose;
    double q_dot[3];
    if (pantograph_forward(&c->params.geometry, y->q1, y->q2, &pose, err)) return (int)err->kind;
    if (!delay && check_consistent(c, &pose, y, err)) return (int)err->kind;
    if (loops_fly(&c->params, &c->state, y, h, &pose, q_dot, err)) return (int)err->kind;
    *cmd = diagnostics(c, delay, chi_norm, errors);
    cmd->q1_dot = q_dot[0], cmd->q2_dot = q_dot[1], cmd->q3_dot = q_dot[2], cmd->phase = LOOP;
    return 0;
}

/* The orientation block of _command, stopped at the goal: measure, and start a loop where the
 * orientation is off (*flying: the command is the loop's, in cmd). */
static int orient(TimeStateController *c, const Measurement *y, double h, int64_t delay, double chi_norm,
                  const double errors[2], bool *flying, Command *cmd, ModelError *err) {
    const ControllerParams *p = &c->params;
    ControllerState *st = &c->state;
    double seen[4], off;
    bool found, started;
    *flying = false;
    if (loops_check_live(p, &st->watch, err)) return (int)err->kind;
    if (loops_averaged(p, &st->loop, y, seen, &found, err)) return (int)err->kind;
    if (!found) return 0;
    if (loops_error(p, seen, &off, err)) return (int)err->kind;
    st->loop.oriented = off <= p->orientation_tol;
    if (st->loop.oriented) return 0;
    if (loops_start(p, st, y, seen, h, &c->work, &started, err)) return (int)err->kind;
    if (!started) return 0;
    *flying = true;
    return fly(c, y, h, delay, chi_norm, errors, cmd, err);
}

/* The joint speeds of phase +-1 (eq. 22-27) from xi at tau, into cmd. */
static int move(TimeStateController *c, const Measurement *y, const double xi[4], double tau, double h, int64_t delay,
                Command *cmd, ModelError *err) {
    const ControllerParams *p = &c->params;
    const ControllerState *st = &c->state;
    const double *k_out, *k_back, *k;
    const Modes *unused;
    excursion(c, &k_out, &k_back, &unused);
    double sigma = (double)st->excursion.direction, mu3;
    if (st->phase == st->excursion.direction)
        k = k_out, mu3 = sigma * p->mu3_max;
    else /* land on tau = 0 exactly */
        k = k_back, mu3 = -sigma * py_min(p->mu3_max, sigma * tau / h);
    double mu1 = -(k[0] * xi[0] + k[1] * xi[1] + k[2] * xi[2] + k[3] * xi[3]);
    double mu2 = -(k[4] * xi[0] + k[5] * xi[1] + k[6] * xi[2] + k[7] * xi[3]);
    Pose pose, next;
    double q1_dot, q2_dot;
    if (pantograph_forward(&p->geometry, y->q1, y->q2, &pose, err)) return (int)err->kind;
    if (!delay && check_consistent(c, &pose, y, err)) return (int)err->kind; /* (predicted inputs are consistent) */
    if (pantograph_joint_speeds(&pose, mu1 * mu3, mu2 * mu3, p->margin_limit, &q1_dot, &q2_dot, err))
        return (int)err->kind;
    if (pantograph_forward(&p->geometry, y->q1 + q1_dot * h, y->q2 + q2_dot * h, &next, err)) return (int)err->kind;
    double q3_dot = mu3 - (next.phi1 - pose.phi1) / h; /* eq. 26-27 with theta_e = phi1 + q3 */
    cmd->q1_dot = q1_dot, cmd->q2_dot = q2_dot, cmd->q3_dot = q3_dot;
    cmd->mu1 = mu1, cmd->mu2 = mu2, cmd->mu3 = mu3, cmd->phase = st->phase;
    return 0;
}

/* _command(y, h, delay) */
static int command(TimeStateController *c, const Measurement *y, double h, int64_t delay, Command *cmd,
                   ModelError *err) {
    const ControllerParams *p = &c->params;
    ControllerState *st = &c->state;
    const double xi[4] = {y->xb, y->yb, y->xe - p->x_g, y->ye - p->y_g}; /* eq. 15 */
    double tau = y->theta_e, chi_norm, errors[2];                       /* eq. 16 */
    if (timestate_chi_norm(xi, tau, &chi_norm, err)) return (int)err->kind;
    if (loops_errors(p, y, errors, err)) return (int)err->kind;
    if (st->phase == LOOP) return fly(c, y, h, delay, chi_norm, errors, cmd, err);
    if (turn_or_land(c, xi, tau, chi_norm, err)) return (int)err->kind;
    if (p->orientation_mode != ORIENTATION_MODE_POSITION && st->phase == 0 && st->converged && !st->budget.holding) {
        bool flying;
        if (orient(c, y, h, delay, chi_norm, errors, &flying, cmd, err)) return (int)err->kind;
        if (flying) return 0;
    } else if (st->loop.q_count) { /* readings at rest are averaged only while at rest */
        memset(st->loop.q_sum, 0, sizeof st->loop.q_sum);
        st->loop.q_count = 0;
    }
    if (st->phase == 0) {
        *cmd = diagnostics(c, delay, chi_norm, errors);
        cmd->converged = done(c);
        return 0;
    }
    Command moved = Command_default();
    if (move(c, y, xi, tau, h, delay, &moved, err)) return (int)err->kind;
    *cmd = diagnostics(c, delay, chi_norm, errors);
    cmd->q1_dot = moved.q1_dot, cmd->q2_dot = moved.q2_dot, cmd->q3_dot = moved.q3_dot;
    cmd->mu1 = moved.mu1, cmd->mu2 = moved.mu2, cmd->mu3 = moved.mu3, cmd->phase = moved.phase;
    return 0;
}

/* The first sample where it is no plant state (an importer's zeros): hold still once. */
static int hold_start(TimeStateController *c, const Measurement *y, int64_t delay, Command *cmd, ModelError *err) {
    const ControllerParams *p = &c->params;
    const double xi[4] = {y->xb, y->yb, y->xe - p->x_g, y->ye - p->y_g};
    double chi_norm, errors[2];
    c->state.held_start = true;
    if (timestate_chi_norm(xi, y->theta_e, &chi_norm, err)) return (int)err->kind;
    if (loops_errors(p, y, errors, err)) return (int)err->kind;
    *cmd = diagnostics(c, delay, chi_norm, errors);
    cmd->restarts = 0, cmd->holding = false;
    return 0;
}

/* The command of step from y, after the watches and budgets. */
static int commanded(TimeStateController *c, const Measurement *y, double h, int64_t delay, Command *cmd,
                     ModelError *err) {
    const ControllerParams *p = &c->params;
    ControllerState *st = &c->state;
    if (!st->started && !st->held_start) {
        Pose pose;
        bool found;
        if (pantograph_forward_or_none(&p->geometry, y->q1, y->q2, &pose, &found, err)) return (int)err->kind;
        if (!consistent(c, found ? &pose : NULL, y)) return hold_start(c, y, delay, cmd, err);
    }
    /* with a motor lag, control the rest state q + T w; with delay 1, the plant predicted at t + h */
    Measurement seen = *y, predicted;
    if (p->motor_lag > 0.0 && at_rest(c, y, st->motor_speeds, &seen, err)) return (int)err->kind;
    if (delay) {
        if (predict(c, &seen, h, &predicted, err)) return (int)err->kind;
        seen = predicted;
    }
    return command(c, &seen, h, delay, cmd, err);
}

int TimeStateController_step(TimeStateController *c, const Measurement *y, double h, Command *cmd, ModelError *err) {
    const ControllerParams *p = &c->params;
    ControllerState *st = &c->state;
    if (timestate_check_measurement(&p->geometry, y, h, err)) return (int)err->kind;
    if (p->orientation_mode != ORIENTATION_MODE_POSITION && !st->watch.q_moved) loops_watch(p, &st->watch, y);
    if (p->command_delay == AUTO_DELAY && st->delay.has_theta_prev) detect_delay(c, y->theta_e);
    if (st->budget.elapsed >= ControllerParams_budget(p) && !done(c)) /* out of time: hold still */
        st->budget.holding = true, st->phase = 0;
    st->budget.elapsed += h;
    int64_t delay = p->command_delay == AUTO_DELAY ? st->delay.detected : p->command_delay;
    if (commanded(c, y, h, delay, cmd, err)) return (int)err->kind;
    const double sent[3] = {cmd->q1_dot, cmd->q2_dot, cmd->q3_dot};
    if (p->motor_lag > 0.0 && lagged(c, delay ? st->last_q_dot : sent, h, st->motor_speeds, err))
        return (int)err->kind;
    memcpy(st->last_q_dot, sent, sizeof sent);
    st->delay.has_theta_prev = true, st->delay.theta_prev = y->theta_e, st->delay.h_prev = h;
    st->delay.mu3_sent[1] = st->delay.mu3_sent[0], st->delay.mu3_sent[0] = cmd->mu3;
    return 0;
}
