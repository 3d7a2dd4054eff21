/* orientation.h: unit quaternions of the rolling ball and their advance over a step
 * (model/orientation.py). Quaternions are scalar first (w, x, y, z), body to world axes; vectors
 * are double[3] (the Python's 3-tuples), angles in rad. */
#ifndef BALLPLATE_ORIENTATION_H
#define BALLPLATE_ORIENTATION_H

#include <stdbool.h>

#include "errors.h"

/* orientation.Quaternion */
typedef struct {
    double w;
    double x;
    double y;
    double z;
} Quaternion;

/* orientation.IDENTITY */
static const Quaternion IDENTITY = {1.0, 0.0, 0.0, 0.0};

/* orientation.COMMUTATOR_WEIGHT = math.sqrt(15.0) / 36.0, computed as the Python computes it (a
 * function: C has no constant initialised by a library call; plant.h keeps it per instance). */
double orientation_commutator_weight(void);

/* orientation.angular_velocity: (-vy / radius, vx / radius, 0.5 * theta_e_dot);
 * ERR_ARITHMETIC "float division by zero" for radius 0. */
int orientation_angular_velocity(double vx, double vy, double theta_e_dot, double radius, double out[3],
                                 ModelError *err);

/* orientation.integral_of_omega: (-dy / radius, dx / radius, 0.5 * dtheta_e); as above. */
int orientation_integral_of_omega(double dx, double dy, double dtheta_e, double radius, double out[3],
                                  ModelError *err);

/* orientation.commutator_term: the second Magnus term from omega at the three Gauss nodes. */
void orientation_commutator_term(const double omega_1[3], const double omega_2[3], const double omega_3[3],
                                 double dt, double out[3]);

/* orientation.from_rotation_vector: ERR_VALUE "math domain error" for an infinite angle. */
int orientation_from_rotation_vector(double rx, double ry, double rz, Quaternion *out, ModelError *err);

/* orientation.multiply: the Hamilton product a (x) b. */
Quaternion orientation_multiply(Quaternion a, Quaternion b);

/* orientation.normalised: q / |q|; ERR_ARITHMETIC "float division by zero" for |q| = 0. */
int orientation_normalised(Quaternion q, Quaternion *out, ModelError *err);

/* orientation.advance: q after the world rotation vector `rotation`, normalised; ERR_VALUE "math
 * domain error" for an infinite angle, ERR_ARITHMETIC "float division by zero" for a zero result. */
int orientation_advance(Quaternion q, const double rotation[3], Quaternion *out, ModelError *err);

/* orientation.rotate: the body vector v in world axes, q v q*. */
void orientation_rotate(Quaternion q, const double v[3], double out[3]);

/* orientation.conjugate */
Quaternion orientation_conjugate(Quaternion q);

/* orientation.rotation_vector: ERR_ARITHMETIC "float division by zero" where the Python's 2.0 / w
 * divides by zero (a quaternion that is not a rotation). */
int orientation_rotation_vector(Quaternion q, double out[3], ModelError *err);

/* orientation.angle_between, orientation.tilt_between (never raise) and orientation.body_z. */
double orientation_angle_between(Quaternion a, Quaternion b);
void orientation_body_z(Quaternion q, double out[3]);
double orientation_tilt_between(Quaternion a, Quaternion b);

/* orientation.rotation_to: the errors of normalised and rotation_vector. */
int orientation_rotation_to(Quaternion q, Quaternion goal, bool tilt_only, double out[3], ModelError *err);

#endif /* BALLPLATE_ORIENTATION_H */
