/* The tests' entry points to loops.c (tests/cmodel/test_c_loops.py binds them): the controller's
 * structs as rows of doubles (controller_rows.h), one case or a sequence of cases a call, each
 * case's error as its kind and message at a stride of `stride` bytes. Test code, not the model. */
#include <stdlib.h>
#include <string.h>

#include "controller_rows.h"
#include "loops.h"

#include "harness_report.h"

/* measured (q 4, norm) and is_rotation (1) per measurement: out 6 a case. */
void h_measured(size_t n, const double *ys, double *out) {
    for (size_t i = 0; i < n; i++) {
        Measurement y = row_measurement(ys + MEASUREMENT_ROW * i);
        double *o = out + 6 * i;
        o[4] = loops_measured(&y, o);
        o[5] = loops_is_rotation(o[4]);
    }
}

/* errors(p, y) per case (params and measurement rows): out 2. */
void h_errors(size_t n, const double *params, const double *ys, double *out, int *kind, char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ControllerParams p = row_params(params + PARAMS_ROW * i);
        Measurement y = row_measurement(ys + MEASUREMENT_ROW * i);
        ModelError e;
        report(loops_errors(&p, &y, out + 2 * i, &e), &e, i, kind, msg, stride);
    }
}

/* error(p, q) per case (params rows, q rows of 4): out 1. */
void h_error(size_t n, const double *params, const double *qs, double *out, int *kind, char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ControllerParams p = row_params(params + PARAMS_ROW * i);
        ModelError e;
        report(loops_error(&p, qs + 4 * i, out + i, &e), &e, i, kind, msg, stride);
    }
}

/* watch(p, st.watch, y) for the n measurements in turn from the state row `state`; then
 * check_live: states (n rows) after each, kind and msg of each check_live. */
void h_watch(const double *params, const double *state, size_t n, const double *ys, double *states, int *kind,
             char *msg, size_t stride) {
    ControllerParams p = row_params(params);
    ControllerState st = row_state(state);
    for (size_t i = 0; i < n; i++) {
        Measurement y = row_measurement(ys + MEASUREMENT_ROW * i);
        loops_watch(&p, &st.watch, &y);
        state_row(&st, states + STATE_ROW * i);
        ModelError e;
        report(loops_check_live(&p, &st.watch, &e), &e, i, kind, msg, stride);
    }
}

/* averaged(p, st.loop, y) for the n measurements in turn from the state row: out per case (found,
 * q 4), the state after each (n rows). */
void h_averaged(const double *params, const double *state, size_t n, const double *ys, double *out, double *states,
                int *kind, char *msg, size_t stride) {
    ControllerParams p = row_params(params);
    ControllerState st = row_state(state);
    for (size_t i = 0; i < n; i++) {
        Measurement y = row_measurement(ys + MEASUREMENT_ROW * i);
        ModelError e;
        bool found;
        double *o = out + 5 * i;
        report(loops_averaged(&p, &st.loop, &y, o + 1, &found, &e), &e, i, kind, msg, stride);
        o[0] = found;
        state_row(&st, states + STATE_ROW * i);
    }
}

/* start(p, st, y, q, h) from the state row: the state after (state_out); returns started. */
int h_start(const double *params, const double *state, const double *y_row, const double *q, double h,
            double *state_out, int *kind, char *msg, size_t size) {
    ControllerParams p = row_params(params);
    ControllerState st = row_state(state);
    Measurement y = row_measurement(y_row);
    AttitudeWork *work = malloc(sizeof *work);
    ModelError e;
    bool started = false;
    report(loops_start(&p, &st, &y, q, h, work, &started, &e), &e, 0, kind, msg, size);
    free(work);
    state_row(&st, state_out);
    return started;
}

/* fly(p, st, y, h, forward(geometry, y.q1, y.q2)) from the state row: q_dot (3), the state after. */
void h_fly(const double *params, const double *state, const double *y_row, double h, double *q_dot,
           double *state_out, int *kind, char *msg, size_t size) {
    ControllerParams p = row_params(params);
    ControllerState st = row_state(state);
    Measurement y = row_measurement(y_row);
    Pose pose;
    ModelError e;
    int r = pantograph_forward(&p.geometry, y.q1, y.q2, &pose, &e);
    if (!r) r = loops_fly(&p, &st, &y, h, &pose, q_dot, &e);
    report(r, &e, 0, kind, msg, size);
    state_row(&st, state_out);
}
