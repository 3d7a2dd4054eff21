/* plant_fmu.c: the model adapter of the native BallPlatePlant (fmu_src/ballplate_plant.py in C):
 * the plant (plant.h) and its ball sensor (sensor.h) behind the FMU core (fmu.h), through the
 * generated tables (generated.h: build_PlantParams, build_InitialPose, build_SensorParams,
 * read_JointSpeeds, publish_PlantOutputs, publish_SensorOutputs). */
#include <stdint.h>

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

const FmuModel FMU_MODEL = {
    .size = sizeof(PlantModel),
    .scratch = 0,
    .instantiate = instantiate,
    .initialize = initialize,
    .step = step,
    .check = check,
};
