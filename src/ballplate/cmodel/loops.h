/* loops.h: the time-state controller's orientation loops (orientation_mode tilt, attitude), the
 * mirror of model/loops.py (README.md): measuring the ball's orientation at rest, watching the
 * orientation inputs until they first change, and planning and flying a loop with theta_e held
 * still (attitude.h). They read and change the controller's state (contract.h); timestate calls
 * them. Lengths m, angles rad (errors in deg), times s.
 *
 * The functions that can fail return 0 or the ErrorKind of the Python's exception with its
 * message (errors.h), leaving the state as the Python's exception leaves it.
 */
#ifndef BALLPLATE_LOOPS_H
#define BALLPLATE_LOOPS_H

#include <stdbool.h>

#include "attitude.h"
#include "contract.h"
#include "errors.h"
#include "pantograph.h"

#define TRACK_GAIN 0.25 /* of the ball's measured distance from its planned path, per step, in a loop */
#define STALE_ROLL 1.0  /* rad the ball rolled with orientation inputs that never changed: not its measurement */

/* loops.measured: the orientation on the inputs ball_qw..ball_qz into q, its norm returned. */
double loops_measured(const Measurement *y, double q[4]);

/* loops.is_rotation: whether inputs of this norm are taken as a rotation (within 0.5 to 1.5). */
bool loops_is_rotation(double norm);

/* loops.errors: orientation and tilt error (deg) of the measurement from q_goal into out (NaN,
 * NaN when the inputs are no rotation). */
int loops_errors(const ControllerParams *p, const Measurement *y, double out[2], ModelError *err);

/* loops.watch: until the orientation inputs first change, how far the ball has rolled. */
void loops_watch(const ControllerParams *p, InputWatch *w, const Measurement *y);

/* loops.check_live: ERR_VALUE for inputs unchanged since the first sample while the ball rolled
 * over STALE_ROLL. */
int loops_check_live(const ControllerParams *p, const InputWatch *w, ModelError *err);

/* loops.averaged: *found false where the Python returns None (fewer than orientation_samples
 * readings in), else the mean into q. ERR_VALUE for a reading that is no rotation (the state
 * untouched); the errors of orientation.normalised with the readings summed (as the Python's). */
int loops_averaged(const ControllerParams *p, LoopFlight *st, const Measurement *y, double q[4], bool *found,
                   ModelError *err);

/* loops.error: the error (deg) that orientation_mode controls, of the orientation q. */
int loops_error(const ControllerParams *p, const double q[4], double *out, ModelError *err);

/* loops.start: plan the loop from the orientation q and start it (phase LOOP); *started false
 * where the Python returns False. work: attitude.plan's storage (in the caller's instance). */
int loops_start(const ControllerParams *p, ControllerState *st, const Measurement *y, const double q[4], double h,
                AttitudeWork *work, bool *started, ModelError *err);

/* loops.fly: the joint speeds (rad/s) of the loop's step from y (pose: its pantograph pose) into
 * q_dot; st->loop must hold a loop (phase LOOP). */
int loops_fly(const ControllerParams *p, ControllerState *st, const Measurement *y, double h, const Pose *pose,
              double q_dot[3], ModelError *err);

#endif /* BALLPLATE_LOOPS_H */
