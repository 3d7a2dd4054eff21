/* contract.h: the time-state controller's contract, the mirror of model/contract.py (README.md):
 * its parameters and their rules across fields, what it measures and commands, and its state (one
 * plain struct per sub-state, fields in the Python's order). Lengths m, angles rad, speeds rad/s.
 *
 * A Python field that may be None (DelayWatch.theta_prev, LoopFlight.loop and .start,
 * InputWatch.q_first) is the value with a `has_` flag just before it: false for None (the value
 * is then zero and unused). A Python int of the state is an int64_t; tuples are arrays. A state
 * holds no pointer: saving and restoring it is copying the struct (the Python's to_dict and
 * from_dict write and read it as JSON).
 */
#ifndef BALLPLATE_CONTRACT_H
#define BALLPLATE_CONTRACT_H

#include <stdbool.h>
#include <stdint.h>

#include "attitude.h"
#include "errors.h"
#include "lq.h"
#include "orientation.h"
#include "pantograph.h"
#include "plant.h"
#include "schedule.h"

#define AUTO_DELAY (-1) /* command_delay: detect whether the command acts at once or one step late */
#define LOOP 2          /* phase: an orientation loop with theta_e held still (loops.py) */

/* contract.TurnRule: when phase +1 turns. */
typedef enum { TURN_RULE_PAPER = 0, TURN_RULE_PREDICTIVE = 1, TURN_RULE_SCHEDULED = 2 } TurnRule;

/* contract.OrientationMode: what the controller brings to the goal besides the position. */
typedef enum { ORIENTATION_MODE_POSITION = 0, ORIENTATION_MODE_TILT = 1, ORIENTATION_MODE_ATTITUDE = 2 } OrientationMode;

/* contract.ControllerParams (the per-field ranges are checked where the parameters are read; the
 * internal margin_limit is 0.02 there, and the defaults are the variables' start values: no table
 * of them is typed here). */
typedef struct {
    Geometry geometry;
    double x_g; /* m */
    double y_g; /* m */
    double mu3_max; /* rad/s */
    LqWeights weights;
    double eps_stop;    /* 1 */
    double tau_max;     /* rad */
    double turn_margin; /* 1 */
    double margin_limit; /* 1 (internal) */
    TurnRule turn_rule;
    int64_t family_size;
    Limits limits;
    double recheck;     /* rad */
    double eps_restart; /* 1 */
    int64_t max_restarts;
    double time_budget;  /* s */
    double mismatch_tol; /* m */
    double motor_lag;    /* s */
    int64_t command_delay;
    OrientationMode orientation_mode;
    double q_goal_w;
    double q_goal_x;
    double q_goal_y;
    double q_goal_z;
    double orientation_tol; /* deg */
    double ball_radius;     /* m */
    double loop_speed;      /* m/s */
    int64_t orientation_samples;
} ControllerParams;

/* The rules across fields (ControllerParams.RULES, in that order): 0, or ERR_VALUE with the
 * Python's message. goal_reachable's is "goal: " and pantograph.inverse's KinematicsError. */
int contract_restart_not_below_stop(const ControllerParams *p, ModelError *err);
int contract_goal_is_rotation(const ControllerParams *p, ModelError *err);
int contract_goal_reachable(const ControllerParams *p, ModelError *err);

/* ControllerParams.q_goal: the goal orientation normalised (orientation.normalised: the errors of
 * a zero quaternion, which goal_is_rotation refuses). */
int ControllerParams_q_goal(const ControllerParams *p, Quaternion *out, ModelError *err);

/* ControllerParams.restart_threshold (eps_restart, or eps_stop for 0) and .budget (time_budget,
 * or inf for 0). */
double ControllerParams_restart_threshold(const ControllerParams *p);
double ControllerParams_budget(const ControllerParams *p);

/* contract.Measurement: what the controller reads of the plant at a sample. */
typedef struct {
    double xb;
    double yb;
    double xe;
    double ye;
    double theta_e;
    double q1;
    double q2;
    double ball_qw;
    double ball_qx;
    double ball_qy;
    double ball_qz;
} Measurement;

#define MEASUREMENT_FIELDS 11

/* Measurement._fields[i] and its unit, MEASUREMENT_DOC[name][0] (i in 0 .. MEASUREMENT_FIELDS - 1). */
const char *Measurement_name(int i);
const char *Measurement_unit(int i);

/* Measurement.of(y, ball): ball NULL (n_ball 0) for None, else n_ball >= 2 values: the offset, and
 * the orientation after it where n_ball >= 6. */
Measurement Measurement_of(const PlantOutputs *y, const double *ball, size_t n_ball);

/* The Measurement's field i (0 .. MEASUREMENT_FIELDS - 1), as the Python's tuple y[i]. */
double Measurement_at(const Measurement *y, int i);

/* contract.Command: the command for the next step and the controller's diagnostics. */
typedef struct {
    double q1_dot;
    double q2_dot;
    double q3_dot;
    double mu1;
    double mu2;
    double mu3;
    int64_t phase;
    int64_t switches;
    int64_t design;
    int64_t delay;
    int64_t restarts;
    bool holding;
    double chi_norm;
    bool converged;
    double orientation_error;
    double tilt_error;
} Command;

/* Command(): the controller at rest (design -1, the errors NaN). */
Command Command_default(void);

/* contract.LoopStart */
typedef struct {
    double q1;
    double q2;
    double theta_e;
    double cx;
    double cy;
    double ex;
    double ey;
} LoopStart;

/* contract.DelayWatch */
typedef struct {
    int64_t detected;
    bool has_theta_prev;
    double theta_prev;
    double h_prev;
    double mu3_sent[2];
    bool stalled;
} DelayWatch;

/* contract.Excursion */
typedef struct {
    int64_t direction;
    int64_t design;
    double recheck_at;
} Excursion;

/* contract.Budget */
typedef struct {
    int64_t excursions;
    double elapsed;
    bool holding;
} Budget;

/* Budget.exhausted(p): another excursion would be more than max_restarts after the first. */
bool Budget_exhausted(const Budget *b, const ControllerParams *p);

/* Budget.restarts: excursions started after the first. */
int64_t Budget_restarts(const Budget *b);

/* contract.LoopFlight */
typedef struct {
    bool has_loop;
    Loop loop;
    bool has_start;
    LoopStart start;
    double time;
    int64_t loops;
    bool oriented;
    double q_sum[4];
    int64_t q_count;
} LoopFlight;

/* contract.InputWatch */
typedef struct {
    bool has_q_first;
    double q_first[4];
    bool q_moved;
    double rolled;
    double centre_prev[2];
} InputWatch;

/* contract.ControllerState */
typedef struct {
    int64_t phase;
    int64_t switches;
    bool started;
    bool converged;
    bool held_start;
    double last_q_dot[3];
    double motor_speeds[3];
    DelayWatch delay;
    Excursion excursion;
    Budget budget;
    LoopFlight loop;
    InputWatch watch;
} ControllerState;

/* ControllerState(): not started, no switches. */
ControllerState ControllerState_default(void);

#endif /* BALLPLATE_CONTRACT_H */
