/* timestate.h: the sampled time-state controller, the mirror of model/timestate.py (README.md):
 * the phase machine (start, turn, land, stop, start over), the turn rules paper, predictive and
 * scheduled (with the scheduled plan's re-checks), the command delay (given, or detected from the
 * board's response, with the plant predicted one step on), the motor lag (the state at rest), the
 * budgets, and the orientation loops (loops.h). The functions that can fail return 0 or the
 * ErrorKind of the Python's exception with its message (errors.h), leaving the controller's state
 * as the Python's exception leaves it (a step that raises part way has changed what it changed).
 *
 * A TimeStateController is about 800 KiB (the storage of attitude.plan's candidates): it belongs in
 * the caller's instance, never on a stack. Its state (ControllerState, contract.h) is a plain
 * struct: saving and restoring the controller's state is copying it.
 */
#ifndef BALLPLATE_TIMESTATE_H
#define BALLPLATE_TIMESTATE_H

#include <stdbool.h>

#include "attitude.h"
#include "contract.h"
#include "errors.h"
#include "lq.h"
#include "pantograph.h"
#include "plant.h"
#include "schedule.h"

#define LAND_TOL 1e-10   /* rad: |tau| below this after the landing step counts as tau = 0 */
#define ANGLE_LIMIT 1e3  /* rad: inputs theta_e, q1, q2 beyond this are refused (not a state of the plant) */
#define DELAY_TOL 1e-9   /* rad: a board-angle advance this close to mu3 h shows which command acted */

/* timestate.TimeStateController. The fixed design (the Python's k_plus, k_minus and _fixed, and
 * _modes its landing for direction +1) is a schedule Design of params.weights, which is what the
 * Python computes; designs: the scheduler's (turn_rule scheduled only, else n_designs 0). */
typedef struct {
    ControllerParams params;
    Design fixed;
    Design designs[FAMILY_SIZE];
    int n_designs;
    PlantParams plant_model; /* _plant_model: for command_delay 1 */
    PlantConstants plant_constants;
    ControllerState state;
    AttitudeWork work; /* loops.start's plan */
} TimeStateController;

/* TimeStateController(params, family): the designs the first family_size of the n_family weights
 * of family (NULL: schedule.FAMILY). The errors of LqWeights.gains and of Design. */
int TimeStateController_init(TimeStateController *c, const ControllerParams *params, const LqWeights *family,
                             size_t n_family, ModelError *err);

/* TimeStateController.reset: back to the start. */
void TimeStateController_reset(TimeStateController *c);

/* TimeStateController.predicted_landing: |xi| on arrival at tau = 0 if phase -1 of the fixed
 * design started now at tau (m). */
int TimeStateController_predicted_landing(const TimeStateController *c, const double xi[4], double tau, double *out,
                                          ModelError *err);

/* TimeStateController.step: the command for the step [t, t + h] from the plant measured at t. */
int TimeStateController_step(TimeStateController *c, const Measurement *y, double h, Command *cmd, ModelError *err);

/* timestate._check_measurement: ERR_VALUE for inputs that cannot be a state of the plant (the
 * first field out of its bounds, in field order), then for an h that is not finite and > 0. */
int timestate_check_measurement(const Geometry *g, const Measurement *y, double h, ModelError *err);

/* timestate._chi_norm: |chi| of eq. 10 from xi and tau. */
int timestate_chi_norm(const double xi[4], double tau, double *out, ModelError *err);

#endif /* BALLPLATE_TIMESTATE_H */
