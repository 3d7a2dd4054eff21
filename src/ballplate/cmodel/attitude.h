/* attitude.h: orientation manoeuvres, loops of the ball with the board angle held still, the mirror
 * of model/attitude.py (README.md). Lengths m, times s, angles rad; rotation vectors double[3].
 *
 * The functions that can fail return 0 or the ErrorKind of the Python's exception with its message
 * (errors.h): a float division by zero (a ball radius, speed or step of 0), math.sin/cos of an
 * infinite angle, math.ceil/round of an infinite or NaN count, ** overflowing, math.sqrt of a
 * negative number, math.remainder of an infinite angle.
 *
 * `sampled` is a stream here (Sampler), so a path needs no storage: check and plan consume its
 * points as they are made, in the Python's order. `candidates` stores its loops in an AttitudeWork
 * (about 800 KiB: it belongs in the caller's instance, never on the stack), sized for the most the
 * Python can make (ATTITUDE_MAX_CANDIDATES: 8 headings for every approach, as for a ball radius that
 * makes each approach a whole number of turns).
 */
#ifndef BALLPLATE_ATTITUDE_H
#define BALLPLATE_ATTITUDE_H

#include <stdbool.h>
#include <stdint.h>

#include "errors.h"
#include "orientation.h"
#include "pantograph.h"
#include "schedule.h"

#define STEPS_PER_TURN 200 /* a circle takes at least this many steps at its fastest */
#define PEAK 1.875         /* peak speed of the minimum-jerk profile over (length / duration) */
#define N_APPROACHES 16    /* len(APPROACHES) */
#define N_HEADINGS 8       /* len(HEADINGS) */
#define N_FRACTIONS 3      /* candidates' fractions 1, 1/2, 1/3 */
#define ATTITUDE_MAX_CANDIDATES (N_FRACTIONS * 2 * 2 * N_APPROACHES * N_HEADINGS * 2 * 2)

/* attitude.Loop: the fields in the Python's order, times (s) the five pieces' durations. */
typedef struct {
    double ax;
    double ay;
    double lx;
    double ly;
    double radius;
    double sense;
    double tx;
    double ty;
    double turns;
    double times[5];
} Loop;

/* Loop.duration: the pieces' times summed left to right from 0.0. */
double Loop_duration(const Loop *loop);

/* attitude.APPROACHES and attitude.HEADINGS, computed as the Python computes them (libm's cos and
 * sin, as CPython's math module calls them). */
void attitude_approaches(double out[N_APPROACHES][2]);
void attitude_headings(double out[N_HEADINGS][2]);

/* attitude.leg_rotation: (-dy / r, dx / r, 0.0); "float division by zero" for r = 0. */
int attitude_leg_rotation(double dx, double dy, double r, double out[3], ModelError *err);

/* attitude.circle_rotation; "float division by zero" for r = 0. */
int attitude_circle_rotation(double radius, double sense, double tx, double ty, double turns, double r,
                             double out[3], ModelError *err);

/* attitude.loop_rotation: the errors of leg_rotation, circle_rotation and from_rotation_vector. */
int attitude_loop_rotation(const Loop *loop, double r, Quaternion *out, ModelError *err);

/* attitude.position(loop, t): the ball centre t s into the loop (out[0], out[1]). */
int attitude_position(const Loop *loop, double t, double out[2], ModelError *err);

/* One piece of attitude._segments: a line from (p0, p1) by (p2, p3), or an arc about the centre
 * (p0, p1) from the angle p2 sweeping p3. */
typedef struct {
    double duration;
    bool arc;
    double p[4];
} Segment;

/* attitude.sampled(loop, h) as a stream: Sampler_init, then Sampler_next until *more is false. */
typedef struct {
    const Loop *loop;
    double h;
    Segment segments[5];
    int segment; /* the piece being sampled (5: done); -1 before the first point (0, 0) */
    bool counted; /* n is the piece's */
    int64_t k;    /* the last step of the piece made */
    int64_t n;    /* the piece's steps, int(round(duration / h)) */
} Sampler;

void Sampler_init(Sampler *s, const Loop *loop, double h);

/* The next point of sampled(loop, h) into point (*more true), or *more false at the end. */
int Sampler_next(Sampler *s, double point[2], bool *more, ModelError *err);

/* attitude._timed(loop, speed, h): *out is loop with its times. */
int attitude_timed(const Loop *loop, double speed, double h, Loop *out, ModelError *err);

/* attitude.Choice */
typedef struct {
    Loop loop;
    double min_margin;
    bool safe;
} Choice;

/* attitude.check(loop, geometry, limits, e0, z0, theta_e, h): the loop's smallest margin and
 * whether it keeps the limits, into *out. */
int attitude_check(const Loop *loop, const Geometry *geometry, const Limits *limits, const double e0[2],
                   const double z0[2], double theta_e, double h, Choice *out, ModelError *err);

/* What candidates makes: its loops in the order made, their keys (duration / fraction) and the
 * sorted order (order[i]: the index in loops of the i-th candidate, as the Python's stable sort
 * puts them: a stable merge sort, which orders any keys without NaN as list.sort does; a NaN key,
 * made only by a step or speed outside their ranges (h = inf: 0 * inf s), may be placed elsewhere
 * than timsort places it). */
typedef struct {
    size_t count;
    Loop loops[ATTITUDE_MAX_CANDIDATES];
    double key[ATTITUDE_MAX_CANDIDATES];
    uint16_t order[ATTITUDE_MAX_CANDIDATES];
    uint16_t scratch[ATTITUDE_MAX_CANDIDATES];
} AttitudeWork;

/* attitude.candidates(rotation, r, speed, h) into *work (work->count 0 for no rotation); the i-th
 * candidate is work->loops[work->order[i]]. */
int attitude_candidates(const double rotation[3], double r, double speed, double h, AttitudeWork *work,
                        ModelError *err);

/* attitude.plan: *found false where the Python returns None (no rotation), else *chosen. work is
 * candidates' storage. */
int attitude_plan(const double rotation[3], double r, const Geometry *geometry, const Limits *limits,
                  const double e0[2], const double z0[2], double theta_e, double speed, double h, AttitudeWork *work,
                  Choice *chosen, bool *found, ModelError *err);

#endif /* BALLPLATE_ATTITUDE_H */
