/* pantograph.c: model/pantograph.py in C (pantograph.h). Each expression is written in the order
 * the Python evaluates it; `2 * l` of the messages is the float 2.0 * l, printed as str(float). */
#include "pantograph.h"

#include <math.h>
#include <string.h>

int pantograph_d_below_two_l(const Geometry *g, ModelError *err) {
    if (g->d < 2.0 * g->l) return 0;
    return model_fail(err, ERR_VALUE, "d = {r} m: must be finite, 0 <= d < 2 l = {r} m", g->d, 2.0 * g->l);
}

/* math.sqrt(x) if math.isfinite(x) else x, of a sum of squares (never negative), as the messages
 * print a distance. */
static double finite_root(double x) { return isfinite(x) ? sqrt(x) : x; }

/* pantograph._forward (the Python's cached function), from the elbows on: the pose where the
 * distal links meet. */
static int meet(double l, double d, double q1, double q2, const double cs[4], Pose *pose, ModelError *err) {
    double c1 = cs[0], s1 = cs[1], c2 = cs[2], s2 = cs[3];
    double a1x = l * c1, a1y = l * s1;
    double a2x = d + l * c2, a2y = l * s2;
    double dx = a2x - a1x, dy = a2y - a1y;
    double c_sq = dx * dx + dy * dy;
    double h_sq = l * l - 0.25 * c_sq;
    if (!(h_sq > 0.0) || c_sq == 0.0)
        return model_fail(err, ERR_KINEMATICS,
                          "q1 = {r} rad, q2 = {r} rad: the distal links cannot meet "
                          "(elbows {r} m apart, allowed < 2 l = {r} m and > 0)",
                          q1, q2, finite_root(c_sq), 2.0 * l);
    double k = sqrt(h_sq / c_sq); /* h_sq > 0, c_sq > 0: math.sqrt cannot raise */
    double xe = 0.5 * (a1x + a2x) - k * dy;
    double ye = 0.5 * (a1y + a2y) + k * dx;
    double u1x = (xe - a1x) / l, u1y = (ye - a1y) / l; /* l != 0 where h_sq > 0 */
    double u2x = (xe - a2x) / l, u2y = (ye - a2y) / l;
    double g1 = u1y * c1 - u1x * s1;
    double g2 = u2y * c2 - u2x * s2;
    double det = u1x * u2y - u1y * u2x;
    if (det == 0.0)
        return model_fail(err, ERR_SINGULARITY,
                          "q1 = {r} rad, q2 = {r} rad: parallel singularity (distal links collinear)", q1, q2);
    double j11 = l * g1 * u2y / det;
    double j12 = -l * g2 * u1y / det;
    double j21 = -l * g1 * u2x / det;
    double j22 = l * g2 * u1x / det;
    double dphi1_dq1 = (-u1y * j11 + u1x * j21) / l - (u1y * s1 + u1x * c1);
    double dphi1_dq2 = (-u1y * j12 + u1x * j22) / l;
    double a1 = fabs(g1), a2 = fabs(g2), a3 = fabs(det);
    *pose = (Pose){xe,        ye,        py_atan2(u1y, u1x), py_atan2(u2y, u2x), j11, j12, j21, j22,
                   dphi1_dq1, dphi1_dq2, a1,                 a2,                 a3,  py_min(py_min(a1, a2), a3)};
    return 0;
}

void pantograph_cache_put(PoseCache *cache, const Geometry *g, double q1, double q2, const Pose *pose) {
    if (cache == NULL) return;
    const double key[4] = {g->l, g->d, q1, q2};
    unsigned k = cache->next % POSE_CACHE_SIZE;
    memcpy(cache->key[k], key, sizeof key);
    cache->pose[k] = *pose;
    cache->next = (k + 1) % POSE_CACHE_SIZE;
    if (cache->filled < POSE_CACHE_SIZE) cache->filled++;
}

int pantograph_forward_cached(PoseCache *cache, const Geometry *g, double q1, double q2, Pose *pose, ModelError *err) {
    if (cache != NULL) {
        const double key[4] = {g->l, g->d, q1, q2};
        for (unsigned k = 0; k < cache->filled && k < POSE_CACHE_SIZE; k++)
            if (memcmp(cache->key[k], key, sizeof key) == 0) return *pose = cache->pose[k], 0;
    }
    int kind = pantograph_forward(g, q1, q2, pose, err);
    if (!kind) pantograph_cache_put(cache, g, q1, q2, pose);
    return kind;
}

int pantograph_forward(const Geometry *g, double q1, double q2, Pose *pose, ModelError *err) {
    py_err e = {PY_OK, NULL};
    double cs[4];
    py_cos_sin(q1, &cs[0], &cs[1], &e); /* c1, s1 = math.cos(q1), math.sin(q1); ValueError for an infinite angle */
    py_cos_sin(q2, &cs[2], &cs[3], &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    return meet(g->l, g->d, q1, q2, cs, pose, err);
}

int pantograph_forward_or_none(const Geometry *g, double q1, double q2, Pose *pose, bool *found, ModelError *err) {
    ModelError caught;
    int kind = pantograph_forward(g, q1, q2, pose, &caught);
    *found = kind == ERR_NONE;
    if (kind == ERR_NONE || error_is_kinematics((ErrorKind)kind)) return 0;
    if (err) *err = caught;
    return kind;
}

int pantograph_inverse(const Geometry *g, double xe, double ye, double *q1, double *q2, ModelError *err) {
    const double l = g->l, roots[2] = {0.0, g->d}, sides[2] = {1.0, -1.0};
    double q[2];
    for (int i = 0; i < 2; i++) { /* Arm 1 elbow left of O->E, Arm 2 right */
        double rx = xe - roots[i], ry = ye;
        double r_sq = rx * rx + ry * ry;
        double h_sq = l * l - 0.25 * r_sq;
        if (!(h_sq > 0.0 && r_sq > 0.0))
            return model_fail(err, ERR_KINEMATICS,
                              "board centre ({r}, {r}) m is out of reach of the arm rooted at ({r}, 0) m: "
                              "distance {r} m, allowed 0 < r < 2 l = {r} m",
                              xe, ye, roots[i], finite_root(r_sq), 2.0 * l);
        double k = sides[i] * sqrt(h_sq / r_sq);
        double ax = 0.5 * rx - k * ry, ay = 0.5 * ry + k * rx;
        q[i] = py_atan2(ay, ax);
    }
    *q1 = q[0];
    *q2 = q[1];
    return 0;
}

int pantograph_joint_speeds(const Pose *pose, double xe_dot, double ye_dot, double limit, double *q1_dot,
                            double *q2_dot, ModelError *err) {
    if (pose->margin <= limit || pose->serial_1 == 0.0 || pose->serial_2 == 0.0)
        return model_fail(err, ERR_SINGULARITY,
                          "pantograph at E = ({.6g}, {.6g}) m is too close to a singularity: "
                          "serial_1 = {.3g}, serial_2 = {.3g}, parallel = {.3g}, allowed > {g}",
                          pose->xe, pose->ye, pose->serial_1, pose->serial_2, pose->parallel, limit);
    double det = pose->j11 * pose->j22 - pose->j12 * pose->j21;
    py_err e = {PY_OK, NULL};
    double a = py_div(pose->j22 * xe_dot - pose->j12 * ye_dot, det, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    double b = py_div(-pose->j21 * xe_dot + pose->j11 * ye_dot, det, &e);
    if (e.type != PY_OK) return model_from_py(err, &e);
    *q1_dot = a;
    *q2_dot = b;
    return 0;
}
