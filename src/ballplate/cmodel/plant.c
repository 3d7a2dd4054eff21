/* plant.c: model/plant.py in C (plant.h).
 *
 * Python's types, traced: the ball offset z is a complex; a float times a complex (weight * exp,
 * slip * complex(...), dt * (...), c[0] * z0, rho * (...)) is c_rprod, the float made complex
 * first (3.11-3.13); a complex times a float (spin * rate, 1j * t) is c_prod(z, c_real(x)), the
 * float the second operand, as complex_mul takes them; complex(a, b) of two floats is c_make. Each
 * expression is evaluated in the Python's order: `a * b * c` is (a * b) * c, `a + b + c - d` is
 * ((a + b) + c) - d. */
#include "plant.h"

#include <math.h>

void plant_constants(PlantConstants *out) {
    /* _GL_X, _GL_W = (-math.sqrt(0.6), 0.0, math.sqrt(0.6)), (5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0) */
    const double gl_x[3] = {-sqrt(0.6), 0.0, sqrt(0.6)}, gl_w[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
    for (int i = 0; i < 3; i++) {
        out->GL_NODES[i] = 0.5 * (gl_x[i] + 1.0);
        out->GL_WEIGHTS[i] = 0.5 * gl_w[i];
    }
    /* HERMITE_AT_NODES: (2 * c**3 - 3 * c**2 + 1, c**3 - 2 * c**2 + c, -2 * c**3 + 3 * c**2, c**3 - c**2),
     * c**3 a float ** int (float_pow: pow(c, 3.0)), 2 * x the int made a float */
    for (int i = 0; i < 3; i++) {
        double c = out->GL_NODES[i], c3 = py_pow(c, 3.0, NULL), c2 = py_pow(c, 2.0, NULL);
        out->HERMITE_AT_NODES[i][0] = 2.0 * c3 - 3.0 * c2 + 1.0;
        out->HERMITE_AT_NODES[i][1] = c3 - 2.0 * c2 + c;
        out->HERMITE_AT_NODES[i][2] = -2.0 * c3 + 3.0 * c2;
        out->HERMITE_AT_NODES[i][3] = c3 - c2;
    }
    out->COMMUTATOR_WEIGHT = orientation_commutator_weight();
}

/* The message of _where, with its three values (the ball's offset, the board's half-width). */
#define WHERE "ball at ({.4g}, {.4g}) m from E, board half-width {r} m"

/* plant._on_board: the ball centre within the square board (into *on); math.cos and math.sin of
 * an infinite board angle raise ValueError. */
static int on_board(const PlantParams *p, double theta_e, double xb, double yb, bool *on, ModelError *err) {
    py_err e = {PY_OK, NULL};
    double c, s;
    py_cos_sin(theta_e, &c, &s, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    double w = p->board_half_width;
    *on = fabs(c * xb + s * yb) <= w && fabs(-s * xb + c * yb) <= w;
    return 0;
}

/* plant._check_margin */
static int check_margin(const PlantParams *p, const Pose *pose, ModelError *err) {
    if (!(pose->margin <= p->margin_limit)) return 0;
    return model_fail(err, ERR_SINGULARITY,
                      "pantograph singularity at E = ({.6g}, {.6g}) m: serial_1 = {.3g}, serial_2 = {.3g}, "
                      "parallel = {.3g}, allowed > {g}",
                      pose->xe, pose->ye, pose->serial_1, pose->serial_2, pose->parallel, p->margin_limit);
}

int plant_initial_state(const PlantParams *params, double xe0, double ye0, double theta_e0, double xb0, double yb0,
                        PlantState *out, ModelError *err) {
    static const char *const names[5] = {"xe0", "ye0", "theta_e0", "xb0", "yb0"};
    const double values[5] = {xe0, ye0, theta_e0, xb0, yb0};
    for (int i = 0; i < 5; i++)
        if (!isfinite(values[i])) return model_fail(err, ERR_VALUE, "{s} = {r}: must be finite", names[i], values[i]);
    double q1, q2;
    Pose pose;
    int kind = pantograph_inverse(&params->geometry, xe0, ye0, &q1, &q2, err);
    if (!kind) kind = pantograph_forward(&params->geometry, q1, q2, &pose, err);
    if (!kind) kind = check_margin(params, &pose, err);
    if (kind) return kind;
    *out = (PlantState){q1, q2, theta_e0 - pose.phi1, xb0, yb0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    return 0;
}

/* SpeedLimitMode's name in lower case, as speed_limit_mode.name.lower() */
static const char *mode_name(SpeedLimitMode mode) {
    return mode == SPEED_LIMIT_MODE_REFUSE ? "refuse" : mode == SPEED_LIMIT_MODE_SATURATE ? "saturate" : "?";
}

/* plant._applied: the joint speeds the motors are asked for (into u), refused beyond
 * max_joint_speed or clamped to it; a speed that is not a number is always refused. */
static int applied(const PlantParams *p, const double commanded[3], double u[3], ModelError *err) {
    static const char *const names[3] = {"q1_dot", "q2_dot", "q3_dot"};
    double v_max = p->max_joint_speed;
    int first = -1; /* the first speed outside [-v_max, v_max] */
    bool nan = false;
    for (int i = 0; i < 3; i++) {
        if (first < 0 && !(-v_max <= commanded[i] && commanded[i] <= v_max)) first = i;
        nan = nan || isnan(commanded[i]);
    }
    if (first < 0 || (p->speed_limit_mode != SPEED_LIMIT_MODE_REFUSE && !nan)) {
        for (int i = 0; i < 3; i++) u[i] = first < 0 ? commanded[i] : py_min(py_max(commanded[i], -v_max), v_max);
        return 0;
    }
    return model_fail(err, ERR_VALUE,
                      "{s} = {r} rad/s: must be within +/-{g} rad/s (max_joint_speed, speed_limit_mode {q})",
                      names[first], commanded[first], v_max, mode_name(p->speed_limit_mode));
}

/* plant._joint: how far a joint turns (rad) in s seconds from speed w under the command u, and its
 * speed then; math.expm1's OverflowError into e. */
static void joint(double w, double u, double lag, double s, double *turned, double *speed, py_err *e) {
    if (lag == 0.0) {
        *turned = u * s;
        *speed = u;
        return;
    }
    double decay = py_expm1(-s / lag, e); /* e^(-s/lag) - 1 */
    *turned = u * s - (w - u) * lag * decay;
    *speed = u + (w - u) * (1.0 + decay);
}

/* One Gauss node of _motion: (weight, turned by a1, a2, a3 rad, speeds r1, r2, r3 rad/s). */
typedef struct {
    double weight, a1, a2, a3, r1, r2, r3;
} Node;

/* What _motion returns: the nodes, and (turned, speeds) at the sub-step's end. */
typedef struct {
    Node nodes[3];
    double a1, a2, a3, r1, r2, r3;
} Motion;

/* plant._motion: the joints over a sub-step of dt s from speeds w under the command u. */
static int motion(const PlantConstants *k, const double w[3], const double u[3], double lag, double dt, Motion *m,
                  ModelError *err) {
    if (lag == 0.0) {
        for (int i = 0; i < 3; i++) {
            double s = k->GL_NODES[i] * dt;
            m->nodes[i] = (Node){k->GL_WEIGHTS[i], u[0] * s, u[1] * s, u[2] * s, u[0], u[1], u[2]};
        }
        m->a1 = u[0] * dt, m->a2 = u[1] * dt, m->a3 = u[2] * dt;
        m->r1 = u[0], m->r2 = u[1], m->r3 = u[2];
        return 0;
    }
    py_err e = {PY_OK, NULL}; /* the first error is kept, as the Python stops at it */
    for (int i = 0; i < 3; i++) {
        double s = k->GL_NODES[i] * dt;
        Node *n = &m->nodes[i];
        n->weight = k->GL_WEIGHTS[i];
        joint(w[0], u[0], lag, s, &n->a1, &n->r1, &e);
        joint(w[1], u[1], lag, s, &n->a2, &n->r2, &e);
        joint(w[2], u[2], lag, s, &n->a3, &n->r3, &e);
    }
    joint(w[0], u[0], lag, dt, &m->a1, &m->r1, &e);
    joint(w[1], u[1], lag, dt, &m->a2, &m->r2, &e);
    joint(w[2], u[2], lag, dt, &m->a3, &m->r3, &e);
    return e.type != PY_OK ? model_from_py(err, &e) : 0;
}

/* The variables of step's loop over the sub-steps. */
typedef struct {
    double q1, q2, q3;
    double w[3];
    pycomplex z;
    Quaternion quat;
    double turned;
    Pose pose0;
} Rolling;

/* One end of a sub-step as _turn_ball takes it: (pose, joint speeds, z, theta_e). */
typedef struct {
    const Pose *pose;
    const double *w;
    pycomplex z;
    double theta;
} End;

/* E_dot and theta_e_dot at a Gauss node (the Python's `rates`). */
typedef struct {
    pycomplex e_dot;
    double t;
} Rate;

/* dt dz/ds at an end of the sub-step (eq. 12-13), as _turn_ball's dz0 and dz1:
 * dt * (spin * (dphi1_dq1 * w1 + dphi1_dq2 * w2 + w3) * z - slip * complex(J w)). */
static pycomplex end_slope(double dt, pycomplex spin, double slip, const End *end) {
    const Pose *p = end->pose;
    const double *w = end->w;
    double rate = p->dphi1_dq1 * w[0] + p->dphi1_dq2 * w[1] + w[2];
    pycomplex turning = c_prod(c_prod(spin, c_real(rate)), end->z);
    pycomplex moving = c_rprod(slip, c_make(p->j11 * w[0] + p->j12 * w[1], p->j21 * w[0] + p->j22 * w[1]));
    return c_rprod(dt, c_diff(turning, moving));
}

/* The ball centre's velocity at a node, rho * (e + 1j * t * (c[0] * z0 + c[1] * dz0 + c[2] * z1 +
 * c[3] * dz1)), the offset there from the cubic Hermite interpolant of z. */
static pycomplex node_velocity(double rho, const Rate *rate, const double c[4], const pycomplex zs[4]) {
    pycomplex offset = c_sum(c_sum(c_sum(c_rprod(c[0], zs[0]), c_rprod(c[1], zs[1])), c_rprod(c[2], zs[2])),
                             c_rprod(c[3], zs[3]));
    pycomplex turning = c_prod(c_prod(c_make(0.0, 1.0), c_real(rate->t)), offset);
    return c_rprod(rho, c_sum(rate->e_dot, turning));
}

/* plant._turn_ball: the ball's orientation and rolled angle after a sub-step (into r->quat,
 * r->turned) from its two ends and the rates at the nodes. */
static int turn_ball(const PlantParams *p, const PlantConstants *k, const End *start, const End *end,
                     const Rate rates[3], double dt, Rolling *r, ModelError *err) {
    double rho = p->rolling_ratio, radius = p->ball_radius;
    pycomplex spin = c_prod(c_make(0.0, 1.0), c_real(rho)); /* 1j * rho */
    double slip = 1.0 - rho;
    const pycomplex zs[4] = {start->z, end_slope(dt, spin, slip, start), end->z, end_slope(dt, spin, slip, end)};
    pycomplex u1 = node_velocity(rho, &rates[0], k->HERMITE_AT_NODES[0], zs);
    pycomplex u2 = node_velocity(rho, &rates[1], k->HERMITE_AT_NODES[1], zs);
    pycomplex u3 = node_velocity(rho, &rates[2], k->HERMITE_AT_NODES[2], zs);
    if (radius == 0.0) return model_fail(err, ERR_ARITHMETIC, "float division by zero");
    double ax = (u1.im - u3.im) / radius, ay = (u3.re - u1.re) / radius, az = 0.5 * (rates[2].t - rates[0].t);
    double bx = -u2.im / radius, by = u2.re / radius, bz = 0.5 * rates[1].t;
    double kk = dt * dt * k->COMMUTATOR_WEIGHT;
    const Pose *pose0 = start->pose, *pose1 = end->pose;
    double rotation[3] = {
        (start->z.im - end->z.im + pose0->ye - pose1->ye) / radius + kk * (ay * bz - az * by),
        (end->z.re - start->z.re + pose1->xe - pose0->xe) / radius + kk * (az * bx - ax * bz),
        0.5 * (end->theta - start->theta) + kk * (ax * by - ay * bx),
    };
    int kind = orientation_advance(r->quat, rotation, &r->quat, err);
    if (kind) return kind;
    r->turned = r->turned + sqrt(rotation[0] * rotation[0] + rotation[1] * rotation[1] + rotation[2] * rotation[2]);
    return 0;
}

/* The pose at angles (q1, q2), refused (SingularityError) within the margin. */
static int pose_at(const PlantParams *p, double q1, double q2, Pose *pose, ModelError *err) {
    int kind = pantograph_forward(&p->geometry, q1, q2, pose, err);
    if (kind) return kind;
    return pose->margin <= p->margin_limit ? check_margin(p, pose, err) : 0;
}

/* The Gauss nodes of a sub-step: the integral of eq. 12-13 (into *integral) and the rates. */
static int quadrature(const PlantParams *p, const Motion *m, const Rolling *r, double theta0, bool attitude,
                      pycomplex *integral, Rate rates[3], ModelError *err) {
    double rho = p->rolling_ratio;
    *integral = c_make(0.0, 0.0); /* 0j */
    for (int i = 0; i < 3; i++) {
        const Node *n = &m->nodes[i];
        Pose pn;
        int kind = pose_at(p, r->q1 + n->a1, r->q2 + n->a2, &pn, err);
        if (kind) return kind;
        pycomplex e_dot = c_make(pn.j11 * n->r1 + pn.j12 * n->r2, pn.j21 * n->r1 + pn.j22 * n->r2);
        py_err e = {PY_OK, NULL};
        pycomplex turn = c_exp(c_make(0.0, -rho * (pn.phi1 + r->q3 + n->a3 - theta0)), &e);
        if (e.type != PY_OK) return model_from_py(err, &e);
        *integral = c_sum(*integral, c_prod(c_rprod(n->weight, turn), e_dot)); /* eq. 12-13 */
        if (attitude) rates[i] = (Rate){e_dot, pn.dphi1_dq1 * n->r1 + pn.dphi1_dq2 * n->r2 + n->r3};
    }
    return 0;
}

/* One sub-step of dt s of step's loop, from r to r. */
static int substep(const PlantParams *p, const PlantConstants *k, const Motion *m, double dt, bool attitude,
                   Rolling *r, ModelError *err) {
    double rho = p->rolling_ratio, theta0 = r->pose0.phi1 + r->q3;
    pycomplex integral;
    Rate rates[3];
    int kind = quadrature(p, m, r, theta0, attitude, &integral, rates, err);
    if (kind) return kind;
    double q1n = r->q1 + m->a1, q2n = r->q2 + m->a2, q3n = r->q3 + m->a3;
    Pose pose1;
    kind = pose_at(p, q1n, q2n, &pose1, err);
    if (kind) return kind;
    py_err e = {PY_OK, NULL};
    pycomplex rot = c_exp(c_make(0.0, rho * (pose1.phi1 + q3n - theta0)), &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    pycomplex z1 = c_prod(rot, c_diff(r->z, c_rprod((1.0 - rho) * dt, integral)));
    const double w1[3] = {m->r1, m->r2, m->r3};
    if (attitude) {
        End start = {&r->pose0, r->w, r->z, theta0}, end = {&pose1, w1, z1, pose1.phi1 + q3n};
        kind = turn_ball(p, k, &start, &end, rates, dt, r, err);
        if (kind) return kind;
    }
    r->q1 = q1n, r->q2 = q2n, r->q3 = q3n;
    r->w[0] = w1[0], r->w[1] = w1[1], r->w[2] = w1[2];
    r->z = z1;
    r->pose0 = pose1;
    return 0;
}

/* The number of sub-steps, max(1, math.ceil(h / substep - 1e-9)), into *n_sub. */
static int substeps(const PlantParams *p, double h, int64_t *n_sub, ModelError *err) {
    double lag = p->motor_lag;
    double substep = lag == 0.0 ? MAX_SUBSTEP : py_min(MAX_SUBSTEP, 0.5 * lag); /* the lag's exponential: smooth */
    py_err e = {PY_OK, NULL};
    double ratio = py_div(h, substep, &e);
    int64_t n = py_ceil(ratio - 1e-9, &e);
    if (e.type == PY_INT_RANGE) /* the Python's int has no bound, but its loop would not end either */
        return model_fail(err, ERR_VALUE, "h = {r} s: more than 2**63 sub-steps", h);
    if (e.type != PY_OK) return model_from_py(err, &e);
    *n_sub = n > 1 ? n : 1;
    return 0;
}

/* step's loop: n_sub sub-steps of dt s under the command u, from r to r. */
static int roll(const PlantParams *p, const PlantConstants *k, const double u[3], int64_t n_sub, double dt,
                bool attitude, Rolling *r, ModelError *err) {
    double lag = p->motor_lag;
    Motion fixed, varying;
    if (lag == 0.0) motion(k, r->w, u, lag, dt, &fixed, err); /* the same on every sub-step without lag */
    for (int64_t i = 0; i < n_sub; i++) {
        const Motion *m = &fixed;
        if (lag != 0.0) {
            int kind = motion(k, r->w, u, lag, dt, &varying, err);
            if (kind) return kind;
            m = &varying;
        }
        int kind = substep(p, k, m, dt, attitude, r, err);
        if (kind) return kind;
    }
    return 0;
}

/* The start of step: the applied speeds u, h, the pose, the ball on the board. */
static int start(const PlantParams *p, const PlantState *state, const double commanded[3], double h, double u[3],
                 PoseCache *poses, Pose *pose0, ModelError *err) {
    int kind = applied(p, commanded, u, err);
    if (kind) return kind;
    if (!(0.0 < h && h < INFINITY)) return model_fail(err, ERR_VALUE, "h = {r} s: must be finite and > 0", h);
    kind = pantograph_forward_cached(poses, &p->geometry, state->q1, state->q2, pose0, err);
    if (kind) return kind;
    bool on;
    kind = on_board(p, pose0->phi1 + state->q3, state->xb, state->yb, &on, err);
    if (kind) return kind;
    if (!on)
        return model_fail(err, ERR_KINEMATICS, "the ball has left the board (" WHERE ")", state->xb, state->yb,
                          p->board_half_width);
    return 0;
}

int plant_step(const PlantParams *params, const PlantConstants *constants, const PlantState *state, double q1_dot,
               double q2_dot, double q3_dot, double h, bool attitude, PoseCache *poses, PlantState *out,
               ModelError *err) {
    const double commanded[3] = {q1_dot, q2_dot, q3_dot};
    const PlantState s = *state;
    double u[3];
    Rolling r;
    int kind = start(params, &s, commanded, h, u, poses, &r.pose0, err);
    if (kind) return kind;
    bool lagging = params->motor_lag != 0.0;
    r.w[0] = lagging ? s.w1 : u[0], r.w[1] = lagging ? s.w2 : u[1], r.w[2] = lagging ? s.w3 : u[2];
    if (u[0] == 0.0 && u[1] == 0.0 && u[2] == 0.0 && r.w[0] == 0.0 && r.w[1] == 0.0 && r.w[2] == 0.0) {
        *out = s; /* nothing moves: board at rest, so the ball is too (eq. 12-13) */
        out->w1 = 0.0, out->w2 = 0.0, out->w3 = 0.0;
        return 0;
    }
    int64_t n_sub = 1;
    kind = substeps(params, h, &n_sub, err);
    if (kind) return kind;
    double dt = h / (double)n_sub;
    r.q1 = s.q1, r.q2 = s.q2, r.q3 = s.q3;
    r.z = c_make(s.xb, s.yb);
    r.quat = (Quaternion){s.qw, s.qx, s.qy, s.qz};
    r.turned = s.ball_angle;
    kind = roll(params, constants, u, n_sub, dt, attitude, &r, err);
    if (kind) return kind;
    pantograph_cache_put(poses, &params->geometry, r.q1, r.q2, &r.pose0); /* (pose0: forward of r.q1, r.q2) */
    PlantState reached = {r.q1,     r.q2,     r.q3,     r.z.re,   r.z.im,   r.quat.w, r.quat.x,
                          r.quat.y, r.quat.z, r.turned, r.w[0],   r.w[1],   r.w[2]};
    bool on;
    kind = on_board(params, r.pose0.phi1 + r.q3, reached.xb, reached.yb, &on, err);
    if (kind) return kind;
    *out = reached;
    if (!on)
        return model_fail(err, ERR_BALL_LEFT_BOARD, "the ball left the board during this step (" WHERE ")", reached.xb,
                          reached.yb, params->board_half_width);
    return 0;
}

int plant_outputs(const PlantParams *params, const PlantState *state, PoseCache *poses, PlantOutputs *out,
                  ModelError *err) {
    Pose pose;
    int kind = pantograph_forward_cached(poses, &params->geometry, state->q1, state->q2, &pose, err);
    if (kind) return kind;
    double theta_e = pose.phi1 + state->q3;
    bool on;
    kind = on_board(params, theta_e, state->xb, state->yb, &on, err);
    if (kind) return kind;
    *out = (PlantOutputs){state->q1,
                          state->q2,
                          state->q3,
                          pose.xe,
                          pose.ye,
                          theta_e,
                          state->xb,
                          state->yb,
                          pose.xe + state->xb,
                          pose.ye + state->yb,
                          on,
                          pose.margin,
                          state->qw,
                          state->qx,
                          state->qy,
                          state->qz,
                          state->ball_angle,
                          state->w1,
                          state->w2,
                          state->w3};
    return 0;
}

/* -- Model Exchange ------------------------------------------------------------------------ */
int plant_derivatives(const PlantParams *params, const PlantState *state, double q1_dot, double q2_dot,
                      double q3_dot, PoseCache *poses, PlantState *out, ModelError *err) {
    const double commanded[3] = {q1_dot, q2_dot, q3_dot};
    double u[3];
    int kind = applied(params, commanded, u, err);
    if (kind) return kind;
    double lag = params->motor_lag;
    double r1 = lag == 0.0 ? u[0] : state->w1, r2 = lag == 0.0 ? u[1] : state->w2, r3 = lag == 0.0 ? u[2] : state->w3;
    Pose p;
    kind = pantograph_forward_cached(poses, &params->geometry, state->q1, state->q2, &p, err);
    if (kind) return kind;
    double xe_dot = p.j11 * r1 + p.j12 * r2, ye_dot = p.j21 * r1 + p.j22 * r2; /* eq. 23-24 */
    double theta_dot = p.dphi1_dq1 * r1 + p.dphi1_dq2 * r2 + r3;
    double rho = params->rolling_ratio;
    double xb_dot = -rho * state->yb * theta_dot - (1.0 - rho) * xe_dot; /* eq. 12 */
    double yb_dot = rho * state->xb * theta_dot - (1.0 - rho) * ye_dot;  /* eq. 13 */
    double w[3];
    kind = orientation_angular_velocity(xe_dot + xb_dot, ye_dot + yb_dot, theta_dot, params->ball_radius, w, err);
    if (kind) return kind;
    Quaternion dq = orientation_multiply((Quaternion){0.0, w[0], w[1], w[2]},
                                         (Quaternion){state->qw, state->qx, state->qy, state->qz});
    double dw[3] = {0.0, 0.0, 0.0};
    if (lag != 0.0) dw[0] = (u[0] - state->w1) / lag, dw[1] = (u[1] - state->w2) / lag, dw[2] = (u[2] - state->w3) / lag;
    double spin = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    *out = (PlantState){r1, r2, r3, xb_dot, yb_dot, 0.5 * dq.w, 0.5 * dq.x, 0.5 * dq.y, 0.5 * dq.z, spin,
                        dw[0], dw[1], dw[2]};
    return 0;
}

void plant_nominals(const PlantParams *params, PlantState *out) {
    double w = params->board_half_width;
    *out = (PlantState){1.0, 1.0, 1.0, w, w, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
}

int plant_event_indicators(const PlantParams *params, const PlantState *state, PoseCache *poses, double out[2],
                           ModelError *err) {
    Pose pose;
    int kind = pantograph_forward_cached(poses, &params->geometry, state->q1, state->q2, &pose, err);
    if (kind) return kind;
    py_err e = {PY_OK, NULL};
    double c, s;
    py_cos_sin(pose.phi1 + state->q3, &c, &s, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    double along = fabs(c * state->xb + s * state->yb), across = fabs(-s * state->xb + c * state->yb);
    out[0] = params->board_half_width - py_max(along, across);
    out[1] = pose.margin - params->margin_limit;
    return 0;
}

int plant_check_state(const PlantParams *params, const PlantState *state, PoseCache *poses, ModelError *err) {
    Pose pose;
    int kind = pantograph_forward_cached(poses, &params->geometry, state->q1, state->q2, &pose, err);
    if (kind) return kind;
    bool on;
    kind = on_board(params, pose.phi1 + state->q3, state->xb, state->yb, &on, err);
    if (kind) return kind;
    if (!on)
        return model_fail(err, ERR_KINEMATICS, "the ball has left the board (" WHERE ")", state->xb, state->yb,
                          params->board_half_width);
    return check_margin(params, &pose, err);
}

int plant_at_event(const PlantParams *params, const PlantState *state, double q1_dot, double q2_dot, double q3_dot,
                   PlantState *out, ModelError *err) {
    const double commanded[3] = {q1_dot, q2_dot, q3_dot};
    double u[3];
    int kind = applied(params, commanded, u, err);
    if (kind) return kind;
    Quaternion q;
    kind = orientation_normalised((Quaternion){state->qw, state->qx, state->qy, state->qz}, &q, err);
    if (kind) return kind;
    PlantState s = *state;
    s.qw = q.w, s.qx = q.x, s.qy = q.y, s.qz = q.z;
    if (params->motor_lag == 0.0) s.w1 = u[0], s.w2 = u[1], s.w3 = u[2];
    *out = s;
    return 0;
}
