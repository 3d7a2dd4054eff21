/* pantograph.h: the five-bar pantograph's kinematics (model/pantograph.py). Lengths in m, angles
 * in rad. The same bits as the Python, and the same refusals with the same messages (errors.h). */
#ifndef BALLPLATE_PANTOGRAPH_H
#define BALLPLATE_PANTOGRAPH_H

#include <stdbool.h>

#include "errors.h"

/* pantograph.Geometry: link length l (m), distance between the arm roots d (m). The per-field
 * ranges are checked where the parameters are read; the rule across fields is below. */
typedef struct {
    double l;
    double d;
} Geometry;

/* pantograph.Pose: the configuration at given motor angles (the Python's field order). */
typedef struct {
    double xe; /* board centre E, m */
    double ye;
    double phi1; /* absolute angle of Arm 1's distal link, rad */
    double phi2; /* absolute angle of Arm 2's distal link, rad */
    double j11;  /* Jacobian of eq. 23-24, row-major, m/rad */
    double j12;
    double j21;
    double j22;
    double dphi1_dq1; /* gradient of phi1 with respect to (q1, q2), 1 */
    double dphi1_dq2;
    double serial_1;
    double serial_2;
    double parallel;
    double margin; /* smallest of the three singularity measures, 1 */
} Pose;

/* pantograph.d_below_two_l, Geometry's rule: 0, or ERR_VALUE with the Python's message. */
int pantograph_d_below_two_l(const Geometry *g, ModelError *err);

/* pantograph.forward, uncached (pantograph_forward_cached below keeps poses): the pose at motor
 * angles q1, q2 into *pose. ERR_KINEMATICS when the distal links cannot meet, ERR_SINGULARITY when they
 * are collinear, ERR_VALUE "math domain error" for an infinite angle (math.cos raises). */
int pantograph_forward(const Geometry *g, double q1, double q2, Pose *pose, ModelError *err);

/* The last poses forward gave, per instance (the Python caches them in an lru_cache of _forward):
 * a pose is taken from it only for the same bits of (l, d, q1, q2), so it is what forward would
 * compute. A cache of all zeros is empty. */
#define POSE_CACHE_SIZE 2
typedef struct {
    double key[POSE_CACHE_SIZE][4]; /* l, d, q1, q2 */
    Pose pose[POSE_CACHE_SIZE];
    unsigned filled, next;
} PoseCache;

/* forward through cache (NULL: none): a pose it holds, else computed and kept. */
int pantograph_forward_cached(PoseCache *cache, const Geometry *g, double q1, double q2, Pose *pose, ModelError *err);

/* Keep in cache (NULL: none) the pose that forward gives at (q1, q2). */
void pantograph_cache_put(PoseCache *cache, const Geometry *g, double q1, double q2, const Pose *pose);

/* pantograph.forward_or_none: *found is false where forward raises a KinematicsError (or one of
 * its subclasses), which it catches; *pose is written when found. The ValueError of an infinite
 * angle is not caught by the Python either: it is returned (ERR_VALUE). */
int pantograph_forward_or_none(const Geometry *g, double q1, double q2, Pose *pose, bool *found, ModelError *err);

/* pantograph.inverse: the motor angles (*q1, *q2) that put E at (xe, ye), elbows out;
 * ERR_KINEMATICS out of reach of either arm. */
int pantograph_inverse(const Geometry *g, double xe, double ye, double *q1, double *q2, ModelError *err);

/* pantograph.joint_speeds: the motor speeds (*q1_dot, *q2_dot) that move E at (xe_dot, ye_dot);
 * ERR_SINGULARITY when the pose's margin is at or below `limit` (the Python's default is 0.0) or a
 * serial measure is 0; ERR_ARITHMETIC "float division by zero" should the Jacobian's determinant
 * round to 0. */
int pantograph_joint_speeds(const Pose *pose, double xe_dot, double ye_dot, double limit, double *q1_dot,
                            double *q2_dot, ModelError *err);

#endif /* BALLPLATE_PANTOGRAPH_H */
