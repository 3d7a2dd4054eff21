/* plant.h: the pantograph, the board and the rolling ball under joint speeds held over a step
 * (model/plant.py): the same bits as the Python's step, and its refusals with their messages. */
#ifndef BALLPLATE_PLANT_H
#define BALLPLATE_PLANT_H

#include <stdbool.h>

#include "errors.h"
#include "orientation.h"
#include "pantograph.h"

#define MAX_SUBSTEP 0.005 /* s: longer steps are split so the quadrature error stays below 1e-12 m */

/* The module's constants that the Python computes when it is imported: the Gauss-Legendre nodes
 * and weights on [0, 1] (GL_NODES, GL_WEIGHTS), the cubic Hermite basis at the nodes
 * (HERMITE_AT_NODES, by c**3 and c**2: glibc's pow, which is not correctly rounded, so they are
 * computed at run time as the Python computes them, never written as literals) and
 * orientation.COMMUTATOR_WEIGHT. Made once per instance by plant_constants; plant_step reads them. */
typedef struct {
    double GL_NODES[3];
    double GL_WEIGHTS[3];
    double HERMITE_AT_NODES[3][4]; /* (h00, h10, h01, h11) at each node */
    double COMMUTATOR_WEIGHT;
} PlantConstants;

void plant_constants(PlantConstants *out);

/* plant.SpeedLimitMode: what happens to a joint speed beyond max_joint_speed. */
typedef enum {
    SPEED_LIMIT_MODE_REFUSE = 0,  /* the step is refused */
    SPEED_LIMIT_MODE_SATURATE = 1 /* the speed is clamped to the limit */
} SpeedLimitMode;

/* plant.PlantParams (the per-field ranges are checked where the parameters are read). */
typedef struct {
    Geometry geometry;
    double board_half_width; /* m */
    double margin_limit;     /* 1 */
    double max_joint_speed;  /* rad/s */
    SpeedLimitMode speed_limit_mode;
    double ball_radius;   /* m */
    double rolling_ratio; /* 1 */
    double motor_lag;     /* s */
} PlantParams;

/* plant.InitialPose: board centre E (m), board angle (rad), ball offset from E (m, world axes). */
typedef struct {
    double xe0;
    double ye0;
    double theta_e0;
    double xb0;
    double yb0;
} InitialPose;

/* plant.PlantState: motor angles (rad), ball offset from E (m, world axes), the ball's orientation
 * (body to world, scalar first) and the angle it has rolled through (rad), the joint speeds the
 * motors deliver (rad/s). */
typedef struct {
    double q1;
    double q2;
    double q3;
    double xb;
    double yb;
    double qw;
    double qx;
    double qy;
    double qz;
    double ball_angle;
    double w1;
    double w2;
    double w3;
} PlantState;

/* plant.JointSpeeds: the plant's inputs (rad/s), held over a step. */
typedef struct {
    double q1_dot;
    double q2_dot;
    double q3_dot;
} JointSpeeds;

/* plant.PlantOutputs */
typedef struct {
    double q1;
    double q2;
    double q3;
    double xe;
    double ye;
    double theta_e;
    double xb;
    double yb;
    double x_ball;
    double y_ball;
    bool on_board;
    double singularity_margin;
    double ball_qw;
    double ball_qx;
    double ball_qy;
    double ball_qz;
    double ball_angle;
    double q1_dot_motor;
    double q2_dot_motor;
    double q3_dot_motor;
} PlantOutputs;

/* plant.initial_state: ERR_VALUE for a value that is not finite, ERR_KINEMATICS for an unreachable
 * pose, ERR_SINGULARITY for one within the margin. */
int plant_initial_state(const PlantParams *params, double xe0, double ye0, double theta_e0, double xb0, double yb0,
                        PlantState *out, ModelError *err);

/* plant.step: the state after h seconds with the joint speeds (rad/s) held; attitude false leaves
 * the orientation as it is. On ERR_BALL_LEFT_BOARD (the ball left the board during the step) *out
 * is the state reached, which the Python's BallLeftBoard carries; on any other error *out is not
 * written (the state is not advanced): ERR_VALUE for a refused speed or h, ERR_KINEMATICS,
 * ERR_SINGULARITY, and the errors the Python's arithmetic raises (ERR_VALUE "math domain error",
 * ERR_ARITHMETIC ...) for parameters or states no check lets through. state and out may be the
 * same. poses (NULL: none): the instance's PoseCache (the start's pose is the last step's end). */
int plant_step(const PlantParams *params, const PlantConstants *constants, const PlantState *state, double q1_dot,
               double q2_dot, double q3_dot, double h, bool attitude, PoseCache *poses, PlantState *out,
               ModelError *err);

/* plant.outputs: the errors of forward and math.cos (an infinite board angle). poses (NULL: none):
 * the instance's PoseCache, which plant_step leaves holding the pose it reached. */
int plant_outputs(const PlantParams *params, const PlantState *state, PoseCache *poses, PlantOutputs *out,
                  ModelError *err);

/* Model Exchange (plant.py's derivatives, event_indicators, at_event): the 13 fields of PlantState
 * are the continuous states, in their order. */
#define PLANT_N_STATES 13
#define PLANT_N_EVENT_INDICATORS 2
#define QUATERNION_DRIFT 1e-9 /* |q|^2 - 1 beyond which a step event renormalises the orientation */

/* plant.derivatives: d state / dt under the joint speeds held (eq. 12-13, 23-24), into *out; the
 * errors of applied (ERR_VALUE, a refused speed) and of forward (ERR_KINEMATICS, ...). */
int plant_derivatives(const PlantParams *params, const PlantState *state, double q1_dot, double q2_dot,
                      double q3_dot, PoseCache *poses, PlantState *out, ModelError *err);

/* plant.nominals: the states' typical magnitudes (1, the board's half-width for xb and yb). */
void plant_nominals(const PlantParams *params, PlantState *out);

/* plant.event_indicators: the board's half-width less the ball's larger offset in board axes (m), the
 * singularity margin less margin_limit (1), into out[0], out[1]. */
int plant_event_indicators(const PlantParams *params, const PlantState *state, PoseCache *poses, double out[2],
                           ModelError *err);

/* plant.check_state: ERR_KINEMATICS with the ball off the board, ERR_SINGULARITY within the margin. */
int plant_check_state(const PlantParams *params, const PlantState *state, PoseCache *poses, ModelError *err);

/* plant.at_event: the state after an event (the orientation renormalised, with no lag the motor speeds
 * the applied command), into *out; ERR_VALUE for a refused speed, ERR_ARITHMETIC for |q| = 0. */
int plant_at_event(const PlantParams *params, const PlantState *state, double q1_dot, double q2_dot, double q3_dot,
                   PlantState *out, ModelError *err);

#endif /* BALLPLATE_PLANT_H */
