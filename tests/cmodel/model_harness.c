/* The tests' bulk entry points to the C model (pantograph.c, orientation.c, sensor.c, plant.c):
 * one ctypes call applies one function to whole arrays of cases, flat arrays of doubles in and out,
 * so that the tests restate no struct layout (tests/helpers/cmodel.py binds them). Each case's error
 * is its kind (errors.h) and message, at a stride of `stride` bytes in `msg`. Test code, not the
 * model. */
#include <stdint.h>
#include <string.h>

#include "orientation.h"
#include "pantograph.h"
#include "plant.h"
#include "sensor.h"

/* Record case i's error (kind and message) or its absence. */
#include "harness_report.h"

static void pose_out(const Pose *p, double *out) {
    const double v[14] = {p->xe,  p->ye,  p->phi1,      p->phi2,      p->j11,      p->j12,      p->j21,
                          p->j22, p->dphi1_dq1, p->dphi1_dq2, p->serial_1, p->serial_2, p->parallel, p->margin};
    memcpy(out, v, sizeof v);
}

static Pose pose_in(const double *v) {
    return (Pose){v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11], v[12], v[13]};
}

/* ---- pantograph: in (l, d, a, b) per case ---------------------------------------------------- */

void h_d_below_two_l(size_t n, const double *in, double *out, int *kind, char *msg, size_t stride) {
    (void)out; /* no values */
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        Geometry g = {in[4 * i], in[4 * i + 1]};
        report(pantograph_d_below_two_l(&g, &e), &e, i, kind, msg, stride);
    }
}

void h_forward(size_t n, const double *in, double *out, int *found, int *kind, char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        Geometry g = {in[4 * i], in[4 * i + 1]};
        Pose p;
        int r;
        if (found) {
            bool ok = false;
            r = pantograph_forward_or_none(&g, in[4 * i + 2], in[4 * i + 3], &p, &ok, &e);
            found[i] = ok;
            if (!ok) memset(&p, 0, sizeof p);
        } else {
            r = pantograph_forward(&g, in[4 * i + 2], in[4 * i + 3], &p, &e);
        }
        if (!r) pose_out(&p, out + 14 * i);
        report(r, &e, i, kind, msg, stride);
    }
}

void h_inverse(size_t n, const double *in, double *out, int *kind, char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        Geometry g = {in[4 * i], in[4 * i + 1]};
        report(pantograph_inverse(&g, in[4 * i + 2], in[4 * i + 3], out + 2 * i, out + 2 * i + 1, &e), &e, i, kind,
               msg, stride);
    }
}

/* pose: 14 per case; in: (xe_dot, ye_dot, limit) per case */
void h_joint_speeds(size_t n, const double *pose, const double *in, double *out, int *kind, char *msg,
                    size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        Pose p = pose_in(pose + 14 * i);
        const double *v = in + 3 * i;
        report(pantograph_joint_speeds(&p, v[0], v[1], v[2], out + 2 * i, out + 2 * i + 1, &e), &e, i, kind, msg,
               stride);
    }
}

/* ---- orientation: ORIENTATION_IN doubles in, 4 out per case --------------------------------- */

#define ORIENTATION_IN 10

static Quaternion quat(const double *v) { return (Quaternion){v[0], v[1], v[2], v[3]}; }

static void quat_out(Quaternion q, double *out) {
    out[0] = q.w, out[1] = q.x, out[2] = q.y, out[3] = q.z;
}

/* The operations, in tests/helpers/cmodel.py's ORIENTATION order. */
static int orientation_op(int op, const double *v, double *out, ModelError *e) {
    Quaternion q;
    int r = 0;
    switch (op) {
    case 0: return orientation_angular_velocity(v[0], v[1], v[2], v[3], out, e);
    case 1: return orientation_integral_of_omega(v[0], v[1], v[2], v[3], out, e);
    case 2: orientation_commutator_term(v, v + 3, v + 6, v[9], out); return 0;
    case 3: r = orientation_from_rotation_vector(v[0], v[1], v[2], &q, e); break;
    case 4: q = orientation_multiply(quat(v), quat(v + 4)); break;
    case 5: r = orientation_normalised(quat(v), &q, e); break;
    case 6: r = orientation_advance(quat(v), v + 4, &q, e); break;
    case 7: orientation_rotate(quat(v), v + 4, out); return 0;
    case 8: q = orientation_conjugate(quat(v)); break;
    case 9: return orientation_rotation_vector(quat(v), out, e);
    case 10: out[0] = orientation_angle_between(quat(v), quat(v + 4)); return 0;
    case 11: orientation_body_z(quat(v), out); return 0;
    case 12: out[0] = orientation_tilt_between(quat(v), quat(v + 4)); return 0;
    case 13: return orientation_rotation_to(quat(v), quat(v + 4), v[8] != 0.0, out, e);
    case 14: out[0] = orientation_commutator_weight(); return 0;
    case 15: quat_out(IDENTITY, out); return 0;
    default: return -1;
    }
    if (!r) quat_out(q, out);
    return r;
}

void h_orientation(int op, size_t n, const double *in, double *out, int *kind, char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        report(orientation_op(op, in + ORIENTATION_IN * i, out + 4 * i, &e), &e, i, kind, msg, stride);
    }
}

/* ---- sensor ------------------------------------------------------------------------------- */

size_t h_sensor_size(void) { return sizeof(Sensor); }

void h_gaussian_pair(size_t n, const uint64_t *seed, const uint64_t *index, double *out) {
    for (size_t i = 0; i < n; i++) sensor_gaussian_pair(seed[i], index[i], out + 2 * i);
}

/* params: (sensor_noise, sensor_delay, orientation_noise); the Sensor in caller's memory */
int h_sensor_init(void *sensor, const double *params, uint64_t seed, char *msg, size_t size) {
    SensorParams p = {params[0], seed, (int64_t)params[1], params[2]};
    ModelError e;
    int r = sensor_init((Sensor *)sensor, &p, &e);
    int k = 0;
    report(r, &e, 0, &k, msg, size);
    return r;
}

/* n readings in a row: in (xb, yb, qw, qx, qy, qz), out the same as reported */
void h_sensor_read(void *sensor, size_t n, const double *in, double *out, int *kind, char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        const double *v = in + 6 * i;
        SensorOutputs o = {0};
        int r = sensor_read((Sensor *)sensor, v[0], v[1], quat(v + 2), &o, &e);
        const double got[6] = {o.xb_sensed, o.yb_sensed, o.ball_qw_sensed, o.ball_qx_sensed, o.ball_qy_sensed,
                               o.ball_qz_sensed};
        memcpy(out + 6 * i, got, sizeof got);
        report(r, &e, i, kind, msg, stride);
    }
}

uint64_t h_sensor_samples(const void *sensor) { return ((const Sensor *)sensor)->samples; }

/* ---- plant: PLANT_PARAMS doubles of parameters, 13 of state, 20 of outputs ------------------- */

#define PLANT_PARAMS 9 /* l, d, board_half_width, margin_limit, max_joint_speed, speed_limit_mode,
                          ball_radius, rolling_ratio, motor_lag */

static PlantParams params_in(const double *v) {
    return (PlantParams){{v[0], v[1]}, v[2], v[3], v[4], (SpeedLimitMode)(int)v[5], v[6], v[7], v[8]};
}

static PlantState state_in(const double *v) {
    return (PlantState){v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11], v[12]};
}

static void state_out(const PlantState *s, double *out) {
    const double v[13] = {s->q1, s->q2, s->q3, s->xb, s->yb, s->qw, s->qx,
                          s->qy, s->qz, s->ball_angle, s->w1, s->w2, s->w3};
    memcpy(out, v, sizeof v);
}

/* GL_NODES, GL_WEIGHTS, HERMITE_AT_NODES (row by row), COMMUTATOR_WEIGHT: 19 doubles */
void h_plant_constants(double *out) {
    PlantConstants k;
    plant_constants(&k);
    memcpy(out, k.GL_NODES, sizeof k.GL_NODES);
    memcpy(out + 3, k.GL_WEIGHTS, sizeof k.GL_WEIGHTS);
    memcpy(out + 6, k.HERMITE_AT_NODES, sizeof k.HERMITE_AT_NODES);
    out[18] = k.COMMUTATOR_WEIGHT;
}

/* params per case; in (xe0, ye0, theta_e0, xb0, yb0) */
void h_initial_state(size_t n, const double *params, const double *in, double *out, int *kind, char *msg,
                     size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        PlantParams p = params_in(params + PLANT_PARAMS * i);
        const double *v = in + 5 * i;
        PlantState s;
        int r = plant_initial_state(&p, v[0], v[1], v[2], v[3], v[4], &s, &e);
        if (!r) state_out(&s, out + 13 * i);
        report(r, &e, i, kind, msg, stride);
    }
}

/* params and state per case; cmd (q1_dot, q2_dot, q3_dot, h, attitude): the state after the step
 * (or the state reached when the ball left the board; else out is left as it was) */
void h_step(size_t n, const double *params, const double *state, const double *cmd, double *out, int *kind,
            char *msg, size_t stride) {
    PlantConstants k;
    plant_constants(&k);
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        PlantParams p = params_in(params + PLANT_PARAMS * i);
        PlantState s = state_in(state + 13 * i), t;
        const double *c = cmd + 5 * i;
        int r = plant_step(&p, &k, &s, c[0], c[1], c[2], c[3], c[4] != 0.0, NULL, &t, &e);
        if (!r || r == ERR_BALL_LEFT_BOARD) state_out(&t, out + 13 * i);
        report(r, &e, i, kind, msg, stride);
    }
}

/* One plant stepped n times from state with cmd (q1_dot, q2_dot, q3_dot, h) per step: the states
 * after each (out, 13 per step), until the first error (its kind and message); the steps made. The
 * steps share a PoseCache, as the FMU's do. */
size_t h_run(const double *params, const double *state, size_t n, const double *cmd, int attitude, double *out,
             int *kind, char *msg, size_t size) {
    PlantConstants k;
    plant_constants(&k);
    PlantParams p = params_in(params);
    PlantState s = state_in(state);
    PoseCache poses = {0};
    ModelError e;
    *kind = 0;
    msg[0] = '\0';
    for (size_t i = 0; i < n; i++) {
        const double *c = cmd + 4 * i;
        int r = plant_step(&p, &k, &s, c[0], c[1], c[2], c[3], attitude != 0, &poses, &s, &e);
        if (r == ERR_BALL_LEFT_BOARD) state_out(&s, out + 13 * i);
        if (r) {
            report(r, &e, 0, kind, msg, size);
            return i;
        }
        state_out(&s, out + 13 * i);
    }
    return n;
}

/* params and state per case: the outputs (on_board as 0.0 or 1.0) */
void h_outputs(size_t n, const double *params, const double *state, double *out, int *kind, char *msg,
               size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        PlantParams p = params_in(params + PLANT_PARAMS * i);
        PlantState s = state_in(state + 13 * i);
        PlantOutputs o;
        int r = plant_outputs(&p, &s, NULL, &o, &e);
        if (!r) {
            const double v[20] = {o.q1,      o.q2,      o.q3,      o.xe,      o.ye,         o.theta_e,
                                  o.xb,      o.yb,      o.x_ball,  o.y_ball,  o.on_board,   o.singularity_margin,
                                  o.ball_qw, o.ball_qx, o.ball_qy, o.ball_qz, o.ball_angle, o.q1_dot_motor,
                                  o.q2_dot_motor, o.q3_dot_motor};
            memcpy(out + 20 * i, v, sizeof v);
        }
        report(r, &e, i, kind, msg, stride);
    }
}

/* params and state per case; cmd (q1_dot, q2_dot, q3_dot): plant_derivatives (13 per case) */
void h_derivatives(size_t n, const double *params, const double *state, const double *cmd, double *out, int *kind,
                   char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        PlantParams p = params_in(params + PLANT_PARAMS * i);
        PlantState s = state_in(state + 13 * i), d;
        const double *c = cmd + 3 * i;
        int r = plant_derivatives(&p, &s, c[0], c[1], c[2], NULL, &d, &e);
        if (!r) state_out(&d, out + 13 * i);
        report(r, &e, i, kind, msg, stride);
    }
}

/* params and state per case: plant_event_indicators (2 per case) */
void h_event_indicators(size_t n, const double *params, const double *state, double *out, int *kind, char *msg,
                        size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        PlantParams p = params_in(params + PLANT_PARAMS * i);
        PlantState s = state_in(state + 13 * i);
        report(plant_event_indicators(&p, &s, NULL, out + 2 * i, &e), &e, i, kind, msg, stride);
    }
}

/* params and state per case; cmd (q1_dot, q2_dot, q3_dot): plant_at_event (13 per case) */
void h_at_event(size_t n, const double *params, const double *state, const double *cmd, double *out, int *kind,
                char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        PlantParams p = params_in(params + PLANT_PARAMS * i);
        PlantState s = state_in(state + 13 * i), t;
        const double *c = cmd + 3 * i;
        int r = plant_at_event(&p, &s, c[0], c[1], c[2], &t, &e);
        if (!r) state_out(&t, out + 13 * i);
        report(r, &e, i, kind, msg, stride);
    }
}

/* params and state per case: plant_check_state (no values) */
void h_check_state(size_t n, const double *params, const double *state, double *out, int *kind, char *msg,
                   size_t stride) {
    (void)out;
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        PlantParams p = params_in(params + PLANT_PARAMS * i);
        PlantState s = state_in(state + 13 * i);
        report(plant_check_state(&p, &s, NULL, &e), &e, i, kind, msg, stride);
    }
}
