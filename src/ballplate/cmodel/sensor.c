/* sensor.c: model/sensor.py in C (sensor.h). */
#include "sensor.h"

#include <math.h>

static const double TWO_PI = 2.0 * 3.141592653589793;      /* _TWO_PI = 2.0 * math.pi (exact doubling) */
static const uint64_t ORIENTATION_STREAM = 0x6F7269656E746174u; /* xor-ed into the seed for the orientation */

/* sensor._splitmix64: the Python masks each step to 64 bits (_MASK), which uint64_t does. */
static uint64_t splitmix64(uint64_t x) {
    x = x + 0x9E3779B97F4A7C15u;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9u;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBu;
    return x ^ (x >> 31);
}

bool sensor_params_ideal(const SensorParams *p) {
    return p->sensor_noise == 0.0 && p->sensor_delay == 0 && p->orientation_noise == 0.0;
}

void sensor_gaussian_pair(uint64_t seed, uint64_t n, double out[2]) {
    uint64_t a = splitmix64(splitmix64(seed) ^ (2 * n));
    uint64_t b = splitmix64(a ^ (2 * n + 1));
    /* 2.0**-53 is 0x1p-53 (pow of an exact power of two is exact); the ints below 2**53 are exact */
    double u1 = (double)((a >> 11) + 1) * 0x1p-53; /* in (0, 1] */
    double u2 = (double)(b >> 11) * 0x1p-53;       /* in [0, 1) */
    double r = sqrt(-2.0 * log(u1));              /* math.log of u1 > 0, math.sqrt of >= 0 (or -0.0) */
    out[0] = r * cos(TWO_PI * u2);
    out[1] = r * sin(TWO_PI * u2);
}

/* The refusal of a sensor_delay outside its range, as declared.check words it. */
static int check_delay(const SensorParams *p, ModelError *err) {
    if (p->sensor_delay >= 0 && p->sensor_delay <= SENSOR_MAX_DELAY) return 0;
    return model_fail(err, ERR_VALUE, "sensor_delay = {d}: must be a whole number of steps in [0, 1000]",
                      (long long)p->sensor_delay);
}

int sensor_init(Sensor *sensor, const SensorParams *params, ModelError *err) {
    int kind = check_delay(params, err);
    if (kind) return kind;
    sensor->params = *params;
    sensor->samples = 0;
    sensor->pipe.first = 0;
    sensor->pipe.len = 0;
    return 0;
}

/* pipe.append(reading), then del pipe[0] while the pipe is longer than sensor_delay + 1; returns
 * pipe[0]. */
static const double *pipe_push(SensorPipe *pipe, int64_t delay, const double reading[SENSOR_READING]) {
    int size = (int)delay + 1, slot;
    if (pipe->len < size) {
        slot = (pipe->first + pipe->len) % size;
        pipe->len += 1;
    } else { /* full: the new reading takes the oldest one's place */
        slot = pipe->first;
        pipe->first = (pipe->first + 1) % size;
    }
    for (int i = 0; i < SENSOR_READING; i++) pipe->readings[slot][i] = reading[i];
    return pipe->readings[pipe->first];
}

int sensor_read(Sensor *sensor, double xb, double yb, Quaternion q, SensorOutputs *out, ModelError *err) {
    const SensorParams *p = &sensor->params;
    if (sensor_params_ideal(p)) {
        sensor->samples += 1;
        *out = (SensorOutputs){xb, yb, q.w, q.x, q.y, q.z};
        return 0;
    }
    int kind = check_delay(p, err);
    if (kind) return kind;
    if (p->sensor_noise > 0.0) {
        double n[2];
        sensor_gaussian_pair(p->sensor_seed, sensor->samples, n);
        xb = xb + p->sensor_noise * n[0];
        yb = yb + p->sensor_noise * n[1];
    }
    if (p->orientation_noise > 0.0) {
        uint64_t stream = p->sensor_seed ^ ORIENTATION_STREAM;
        double k = py_radians(p->orientation_noise), n12[2], n3[2];
        sensor_gaussian_pair(stream, 2 * sensor->samples, n12);
        sensor_gaussian_pair(stream, 2 * sensor->samples + 1, n3);
        double rotation[3] = {k * n12[0], k * n12[1], k * n3[0]};
        kind = orientation_advance(q, rotation, &q, err);
        if (kind) return kind;
    }
    sensor->samples += 1;
    const double reading[SENSOR_READING] = {xb, yb, q.w, q.x, q.y, q.z};
    const double *due = pipe_push(&sensor->pipe, p->sensor_delay, reading);
    *out = (SensorOutputs){due[0], due[1], due[2], due[3], due[4], due[5]};
    return 0;
}
