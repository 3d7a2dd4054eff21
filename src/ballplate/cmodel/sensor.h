/* sensor.h: the ball sensor, its noise and latency (model/sensor.py). */
#ifndef BALLPLATE_SENSOR_H
#define BALLPLATE_SENSOR_H

#include <stdbool.h>
#include <stdint.h>

#include "errors.h"
#include "orientation.h"

#define SENSOR_MAX_DELAY 1000                   /* sensor_delay's range is [0, 1000] */
#define SENSOR_PIPE_SIZE (SENSOR_MAX_DELAY + 1) /* readings a pipe holds at most */
#define SENSOR_READING 6                        /* xb, yb, qw, qx, qy, qz */

/* sensor.SensorParams: noise standard deviation (m) on each axis of the offset, its seed,
 * latency (communication steps), orientation noise standard deviation (deg). */
typedef struct {
    double sensor_noise;
    uint64_t sensor_seed;
    int64_t sensor_delay;
    double orientation_noise;
} SensorParams;

/* sensor.SensorOutputs: the offset (m, world axes) and orientation as the sensor reports them. */
typedef struct {
    double xb_sensed;
    double yb_sensed;
    double ball_qw_sensed;
    double ball_qx_sensed;
    double ball_qy_sensed;
    double ball_qz_sensed;
} SensorOutputs;

/* The Python's Sensor.pipe (a list, oldest first): `len` readings from readings[first] on, in a
 * ring of sensor_delay + 1 slots. */
typedef struct {
    int first;
    int len;
    double readings[SENSOR_PIPE_SIZE][SENSOR_READING];
} SensorPipe;

/* sensor.Sensor: the readings taken so far (samples) and those in the pipe. A Sensor is a plain
 * value (no pointers): saving and restoring its state is copying the struct (the Python's to_dict
 * and restore write and read it as JSON). About 48 KiB: keep it in an instance, not on a stack. */
typedef struct {
    SensorParams params;
    uint64_t samples;
    SensorPipe pipe;
} Sensor;

/* SensorParams.ideal: no noise and no latency. */
bool sensor_params_ideal(const SensorParams *p);

/* sensor.gaussian_pair: two standard normal samples, a function of (seed, n) only. The Python's
 * ints are unbounded; its splitmix64 masks to 64 bits, so that seed and n modulo 2**64 (and 2 * n
 * wrapping) give the same samples. */
void sensor_gaussian_pair(uint64_t seed, uint64_t n, double out[2]);

/* Sensor(params): a sensor with no readings. ERR_VALUE for a sensor_delay outside [0, 1000] (the
 * Python's range check, which the parameters' checks make first: here it keeps the pipe in
 * bounds). */
int sensor_init(Sensor *sensor, const SensorParams *params, ModelError *err);

/* Sensor.read: take the reading of the true offset (m) and orientation q (orientation.IDENTITY in
 * the Python's default) and report the one due now. The errors of orientation.advance (for a
 * quaternion that is no rotation) leave the sensor as it was, as the Python's exception does. */
int sensor_read(Sensor *sensor, double xb, double yb, Quaternion q, SensorOutputs *out, ModelError *err);

#endif /* BALLPLATE_SENSOR_H */
