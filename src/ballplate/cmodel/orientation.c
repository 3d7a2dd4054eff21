/* orientation.c: model/orientation.py in C (orientation.h). Sums are left to right as the Python
 * writes them; math.sqrt of a sum of squares cannot raise (libm's sqrt), math.sin and math.cos can
 * (an infinite angle: py_sin, py_cos), and so can a float division by zero. */
#include "orientation.h"

#include <math.h>

/* ZeroDivisionError of a float division (float_div), as errors.c reports compat.h's. */
static int zero_division(ModelError *err) {
    py_err e = {PY_ZERO_DIVISION_ERROR, "float division by zero"};
    return model_from_py(err, &e);
}

double orientation_commutator_weight(void) { return sqrt(15.0) / 36.0; }

int orientation_angular_velocity(double vx, double vy, double theta_e_dot, double radius, double out[3],
                                 ModelError *err) {
    if (radius == 0.0) return zero_division(err);
    out[0] = -vy / radius;
    out[1] = vx / radius;
    out[2] = 0.5 * theta_e_dot;
    return 0;
}

int orientation_integral_of_omega(double dx, double dy, double dtheta_e, double radius, double out[3],
                                  ModelError *err) {
    if (radius == 0.0) return zero_division(err);
    out[0] = -dy / radius;
    out[1] = dx / radius;
    out[2] = 0.5 * dtheta_e;
    return 0;
}

void orientation_commutator_term(const double omega_1[3], const double omega_2[3], const double omega_3[3],
                                 double dt, double out[3]) {
    double ax = omega_3[0] - omega_1[0], ay = omega_3[1] - omega_1[1], az = omega_3[2] - omega_1[2];
    double bx = omega_2[0], by = omega_2[1], bz = omega_2[2];
    double c = dt * dt * orientation_commutator_weight();
    out[0] = c * (ay * bz - az * by);
    out[1] = c * (az * bx - ax * bz);
    out[2] = c * (ax * by - ay * bx);
}

/* The scalar part aw and the factor k = sin(a/2)/a of the rotation by the angle a (rad), as
 * from_rotation_vector and advance compute them: the series below 1e-8, else math.sin (first) and
 * math.cos, which raise for an infinite angle. */
static int half_angle(double angle, double *aw, double *k, ModelError *err) {
    if (angle < 1e-8) { /* sin(a/2)/a = 1/2 - a^2/48 + ...: the series is exact to rounding here */
        *aw = 1.0 - angle * angle / 8.0;
        *k = 0.5 - angle * angle / 48.0;
        return 0;
    }
    py_err e = {PY_OK, NULL};
    double c, s; /* s, c = math.sin(0.5 * angle), math.cos(...): the same error either way */
    py_cos_sin(0.5 * angle, &c, &s, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    *k = s / angle;
    *aw = c;
    return 0;
}

int orientation_from_rotation_vector(double rx, double ry, double rz, Quaternion *out, ModelError *err) {
    double angle = sqrt(rx * rx + ry * ry + rz * rz);
    double aw, k;
    int kind = half_angle(angle, &aw, &k, err);
    if (kind) return kind;
    *out = (Quaternion){aw, k * rx, k * ry, k * rz};
    return 0;
}

Quaternion orientation_multiply(Quaternion a, Quaternion b) {
    return (Quaternion){
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
    };
}

int orientation_normalised(Quaternion q, Quaternion *out, ModelError *err) {
    double n = sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    if (n == 0.0) return zero_division(err);
    *out = (Quaternion){q.w / n, q.x / n, q.y / n, q.z / n};
    return 0;
}

int orientation_advance(Quaternion q, const double rotation[3], Quaternion *out, ModelError *err) {
    double rx = rotation[0], ry = rotation[1], rz = rotation[2];
    double angle = sqrt(rx * rx + ry * ry + rz * rz);
    double aw, k;
    int kind = half_angle(angle, &aw, &k, err);
    if (kind) return kind;
    double ax = k * rx, ay = k * ry, az = k * rz;
    double w = aw * q.w - ax * q.x - ay * q.y - az * q.z;
    double x = aw * q.x + ax * q.w + ay * q.z - az * q.y;
    double y = aw * q.y - ax * q.z + ay * q.w + az * q.x;
    double z = aw * q.z + ax * q.y - ay * q.x + az * q.w;
    double n = sqrt(w * w + x * x + y * y + z * z);
    if (n == 0.0) return zero_division(err);
    *out = (Quaternion){w / n, x / n, y / n, z / n};
    return 0;
}

void orientation_rotate(Quaternion q, const double v[3], double out[3]) {
    Quaternion p = orientation_multiply(orientation_multiply(q, (Quaternion){0.0, v[0], v[1], v[2]}),
                                        (Quaternion){q.w, -q.x, -q.y, -q.z});
    out[0] = p.x;
    out[1] = p.y;
    out[2] = p.z;
}

Quaternion orientation_conjugate(Quaternion q) { return (Quaternion){q.w, -q.x, -q.y, -q.z}; }

int orientation_rotation_vector(Quaternion q, double out[3], ModelError *err) {
    if (!(q.w >= 0.0)) q = (Quaternion){-q.w, -q.x, -q.y, -q.z}; /* a NaN w is negated too */
    double s = sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    double k;
    if (s < 1e-12) { /* 2 atan2(s, w) / s = 2 / w (1 - s^2 / (3 w^2) + ...): exact to rounding here */
        if (q.w == 0.0) return zero_division(err);
        k = 2.0 / q.w;
    } else {
        k = 2.0 * py_atan2(s, q.w) / s;
    }
    out[0] = k * q.x;
    out[1] = k * q.y;
    out[2] = k * q.z;
    return 0;
}

double orientation_angle_between(Quaternion a, Quaternion b) {
    double w = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z; /* scalar part of a (x) b* */
    Quaternion d = orientation_multiply(a, orientation_conjugate(b));
    return 2.0 * py_atan2(sqrt(d.x * d.x + d.y * d.y + d.z * d.z), fabs(w));
}

void orientation_body_z(Quaternion q, double out[3]) {
    out[0] = 2.0 * (q.x * q.z + q.w * q.y);
    out[1] = 2.0 * (q.y * q.z - q.w * q.x);
    out[2] = 1.0 - 2.0 * (q.x * q.x + q.y * q.y);
}

/* a x b of two 3-vectors, in the Python's order of terms. */
static void cross(const double a[3], const double b[3], double c[3]) {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

double orientation_tilt_between(Quaternion a, Quaternion b) {
    double u[3], v[3], c[3];
    orientation_body_z(a, u);
    orientation_body_z(b, v);
    cross(u, v, c);
    return py_atan2(sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), u[0] * v[0] + u[1] * v[1] + u[2] * v[2]);
}

int orientation_rotation_to(Quaternion q, Quaternion goal, bool tilt_only, double out[3], ModelError *err) {
    int kind = orientation_normalised(q, &q, err);
    if (kind) return kind;
    if (!tilt_only) return orientation_rotation_vector(orientation_multiply(goal, orientation_conjugate(q)), out, err);
    double a[3], b[3], c[3];
    orientation_body_z(q, a);
    orientation_body_z(goal, b);
    cross(a, b, c);
    double s = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    double angle = py_atan2(s, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
    if (s < 1e-12) { /* parallel (nothing to do) or opposite (any axis at right angles to a) */
        if (py_hypot(a[0], a[1]) > 1e-6) {
            c[0] = a[1], c[1] = -a[0], c[2] = 0.0;
        } else {
            c[0] = 1.0, c[1] = 0.0, c[2] = 0.0;
        }
        s = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    }
    out[0] = angle * c[0] / s;
    out[1] = angle * c[1] / s;
    out[2] = angle * c[2] / s;
    return 0;
}
