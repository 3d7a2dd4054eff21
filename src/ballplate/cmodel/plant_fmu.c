/* plant_fmu.c: the model adapter of the native BallPlatePlant (fmu_src/ballplate_plant.py in C):
 * the plant (plant.h) and its ball sensor (sensor.h) behind the FMU core (fmu.h), through the
 * generated tables (generated.h: build_PlantParams, build_InitialPose, build_SensorParams,
 * read_JointSpeeds, publish_PlantOutputs, publish_SensorOutputs). */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "fmu.h"
#include "generated.h"
#include "plant.h"
#include "sensor.h"

/* The adapter's state (BallPlatePlant's _params, _state, _sensor, and plant.py's constants): a
 * plain struct, copied whole by an FMU state. */
typedef struct {
    PlantConstants constants;
    PlantParams params;
    PlantState state;
    Sensor sensor;
    PoseCache poses; /* the last poses of the state (pantograph.h) */
} PlantModel;

static Quaternion quaternion(const PlantState *s) { /* _quaternion */
    Quaternion q = {s->qw, s->qx, s->qy, s->qz};
    return q;
}

/* The plant's outputs of the state now into the slots (the pose from m's PoseCache). */
static int publish_plant(PlantModel *m, Slot *slots, ModelError *err) {
    PlantOutputs out;
    int kind = plant_outputs(&m->params, &m->state, &m->poses, &out, err);
    if (kind)
        return kind;
    publish_PlantOutputs(&out, slots);
    return 0;
}

/* A reading of the sensor of the state now into the slots. */
static int publish_reading(PlantModel *m, Slot *slots, ModelError *err) {
    SensorOutputs out;
    int kind = sensor_read(&m->sensor, m->state.xb, m->state.yb, quaternion(&m->state), &out, err);
    if (kind)
        return kind;
    publish_SensorOutputs(&out, slots);
    return 0;
}

/* BallPlatePlant.__init__: the outputs before initialisation are those of the default plant at
 * the default pose (the slots hold the start values, which are the defaults); the sensed ones the
 * true ones. */
static int instantiate(void *model, Slot *slots, ModelError *err) {
    PlantModel *m = model;
    InitialPose pose;
    plant_constants(&m->constants);
    if (build_PlantParams(slots, &m->params, err) || build_InitialPose(slots, &pose, err))
        return (int)err->kind;
    int kind = plant_initial_state(&m->params, pose.xe0, pose.ye0, pose.theta_e0, pose.xb0, pose.yb0, &m->state, err);
    if (kind || (kind = publish_plant(m, slots, err)))
        return kind;
    SensorOutputs sensed = {m->state.xb, m->state.yb, m->state.qw, m->state.qx, m->state.qy, m->state.qz};
    publish_SensorOutputs(&sensed, slots);
    return 0;
}

/* BallPlatePlant._initialize: the parameters, the sensor, the initial state, in the Python's order,
 * then the plant's outputs and the first reading, each published as it is made. */
static int initialize(void *model, Slot *slots, ModelError *err) {
    PlantModel *m = model;
    SensorParams sensor_params;
    InitialPose pose;
    if (build_PlantParams(slots, &m->params, err) || build_SensorParams(slots, &sensor_params, err))
        return (int)err->kind;
    if (sensor_init(&m->sensor, &sensor_params, err) || build_InitialPose(slots, &pose, err))
        return (int)err->kind;
    int kind = plant_initial_state(&m->params, pose.xe0, pose.ye0, pose.theta_e0, pose.xb0, pose.yb0, &m->state, err);
    if (kind || (kind = publish_plant(m, slots, err)))
        return kind;
    return publish_reading(m, slots, err);
}

/* BallPlatePlant._step: the state after h with the joint speeds held. A step the ball leaves the
 * board in completes (the state reached, read by the sensor) and is refused; any other refusal
 * leaves the state, and takes no reading. The outputs are published either way; an error there
 * is the one reported (the Python's `finally` raises it instead). */
static int step(void *model, Slot *slots, double t, double h, const Fmu *fmu, ModelError *err) {
    PlantModel *m = model;
    JointSpeeds u;
    (void)t, (void)fmu; /* the plant warns of nothing */
    read_JointSpeeds(slots, &u);
    int kind = plant_step(&m->params, &m->constants, &m->state, u.q1_dot, u.q2_dot, u.q3_dot, h, true, &m->poses,
                          &m->state, err);
    bool moved = kind == 0 || kind == ERR_BALL_LEFT_BOARD;
    int late = publish_plant(m, slots, err);
    if (!late && moved)
        late = publish_reading(m, slots, err);
    return late ? late : kind;
}

/* What no PlantModel the adapter made can hold: a sensor pipe outside its ring, a latency outside
 * its range (a state's bytes may come from anywhere; these would index out of bounds). */
static int check(const void *model, ModelError *err) {
    const PlantModel *m = model;
    const Sensor *s = &m->sensor;
    int64_t delay = s->params.sensor_delay;
    if (delay < 0 || delay > SENSOR_MAX_DELAY)
        return model_fail(err, ERR_VALUE, "the state's sensor_delay = {d} is outside [0, 1000]", (long long)delay);
    if (s->pipe.first < 0 || s->pipe.first > delay || s->pipe.len < 0 || s->pipe.len > delay + 1)
        return model_fail(err, ERR_VALUE, "the state's sensor pipe (first {d}, {d} readings) is not one of latency {d}",
                          (long long)s->pipe.first, (long long)s->pipe.len, (long long)delay);
    return 0;
}

/* -- Model Exchange: the 13 fields of PlantState are the continuous states (plant.STATE_OUTPUTS
 * names the outputs that show them), the derivatives plant.derivatives under the held inputs, the
 * event indicators plant.event_indicators, an event plant.at_event then plant.check_state. The
 * sensor is a co-simulation one (noise and latency per communication step): Model Exchange takes
 * an ideal sensor only, whose outputs are the true ones. */
static void to_array(const PlantState *s, double x[PLANT_N_STATES]) {
    const double v[PLANT_N_STATES] = {s->q1, s->q2, s->q3, s->xb, s->yb, s->qw, s->qx,
                                      s->qy, s->qz, s->ball_angle, s->w1, s->w2, s->w3};
    for (int i = 0; i < PLANT_N_STATES; i++) x[i] = v[i];
}

static PlantState from_array(const double x[PLANT_N_STATES]) {
    return (PlantState){x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11], x[12]};
}

/* The outputs of the state now: the plant's, and the sensed ones the true ones. */
static int publish_exact(PlantModel *m, Slot *slots, ModelError *err) {
    int kind = publish_plant(m, slots, err);
    if (kind) return kind;
    const PlantState *s = &m->state;
    SensorOutputs sensed = {s->xb, s->yb, s->qw, s->qx, s->qy, s->qz};
    publish_SensorOutputs(&sensed, slots);
    return 0;
}

static int me_check(const void *model, const Slot *slots, ModelError *err) {
    const SensorParams *p = &((const PlantModel *)model)->sensor.params;
    (void)slots;
    if (p->sensor_noise != 0.0 || p->sensor_delay != 0 || p->orientation_noise != 0.0)
        return model_fail(err, ERR_VALUE,
                          "sensor_noise = {r} m, sensor_delay = {d}, orientation_noise = {r} deg: the sensor's noise "
                          "and latency are per communication step, for co-simulation only; Model Exchange needs 0, 0, 0",
                          p->sensor_noise, (long long)p->sensor_delay, p->orientation_noise);
    return 0;
}

static void me_get_states(const void *model, double x[]) { to_array(&((const PlantModel *)model)->state, x); }

static int me_set_states(void *model, Slot *slots, const double x[], ModelError *err) {
    PlantModel *m = model;
    m->state = from_array(x);
    return publish_exact(m, slots, err);
}

static int me_derivatives(void *model, const Slot *slots, double dx[], ModelError *err) {
    PlantModel *m = model;
    JointSpeeds u;
    PlantState d;
    read_JointSpeeds(slots, &u);
    int kind = plant_derivatives(&m->params, &m->state, u.q1_dot, u.q2_dot, u.q3_dot, &m->poses, &d, err);
    if (kind) return kind;
    to_array(&d, dx);
    return 0;
}

static int me_indicators(void *model, const Slot *slots, double z[], ModelError *err) {
    PlantModel *m = model;
    (void)slots;
    return plant_event_indicators(&m->params, &m->state, &m->poses, z, err);
}

/* An event: the state plant.at_event makes of it, published; a state no step could go on from
 * (the ball off the board, the margin reached) stops the simulation with the step's message. */
static int me_event(void *model, Slot *slots, bool *changed, bool *stop, ModelError *err) {
    PlantModel *m = model;
    JointSpeeds u;
    PlantState after;
    read_JointSpeeds(slots, &u);
    int kind = plant_at_event(&m->params, &m->state, u.q1_dot, u.q2_dot, u.q3_dot, &after, err);
    if (kind) return kind;
    double x[PLANT_N_STATES], y[PLANT_N_STATES];
    to_array(&m->state, x);
    to_array(&after, y);
    *changed = memcmp(x, y, sizeof x) != 0;
    m->state = after;
    if ((kind = publish_exact(m, slots, err))) return kind;
    kind = plant_check_state(&m->params, &m->state, &m->poses, err);
    *stop = kind == ERR_KINEMATICS || kind == ERR_SINGULARITY;
    return *stop ? 0 : kind;
}

/* A step event where the orientation has drifted off the unit sphere (QUATERNION_DRIFT). */
static bool me_step_event(const void *model) {
    const PlantState *s = &((const PlantModel *)model)->state;
    return fabs(s->qw * s->qw + s->qx * s->qx + s->qy * s->qy + s->qz * s->qz - 1.0) > QUATERNION_DRIFT;
}

static void me_nominals(const void *model, double x[]) {
    PlantState n;
    plant_nominals(&((const PlantModel *)model)->params, &n);
    to_array(&n, x);
}

static const FmuExchange EXCHANGE = {
    .n_states = PLANT_N_STATES,
    .n_indicators = PLANT_N_EVENT_INDICATORS,
    .check = me_check,
    .get_states = me_get_states,
    .set_states = me_set_states,
    .derivatives = me_derivatives,
    .indicators = me_indicators,
    .event = me_event,
    .step_event = me_step_event,
    .nominals = me_nominals,
};

const FmuModel FMU_MODEL = {
    .size = sizeof(PlantModel),
    .scratch = 0,
    .instantiate = instantiate,
    .initialize = initialize,
    .step = step,
    .check = check,
    .exchange = &EXCHANGE,
};
