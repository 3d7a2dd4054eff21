/* The tests' entry points to timestate.c (tests/cmodel/test_c_timestate.py binds them): a controller
 * in memory the caller owns (h_controller_size bytes), the structs as rows of doubles
 * (controller_rows.h), each error as its kind and message. Test code, not the model. */
#include <string.h>

#include "controller_rows.h"
#include "timestate.h"

#include "harness_report.h"

size_t h_controller_size(void) { return sizeof(TimeStateController); }

/* TimeStateController(params, family): family rows of 4 weights (n_family < 0: the default). */
int h_init(void *mem, const double *params, const double *family, long n_family, char *msg, size_t size) {
    ControllerParams p = row_params(params);
    LqWeights weights[16];
    size_t n = n_family < 0 ? 0 : (size_t)n_family;
    for (size_t i = 0; i < n && i < 16; i++)
        weights[i] = (LqWeights){family[4 * i], family[4 * i + 1], family[4 * i + 2], family[4 * i + 3]};
    ModelError e;
    int kind = 0;
    report(TimeStateController_init(mem, &p, n_family < 0 ? NULL : weights, n, &e), &e, 0, &kind, msg, size);
    return kind;
}

/* step(y, h): the command (COMMAND_ROW) and the state after it (STATE_ROW). */
int h_step(void *mem, const double *y_row, double h, double *command, double *state, char *msg, size_t size) {
    TimeStateController *c = mem;
    Measurement y = row_measurement(y_row);
    Command cmd = Command_default();
    ModelError e;
    int kind = 0;
    report(TimeStateController_step(c, &y, h, &cmd, &e), &e, 0, &kind, msg, size);
    if (!kind) command_row(&cmd, command);
    state_row(&c->state, state);
    return kind;
}

void h_get_state(const void *mem, double *state) { state_row(&((const TimeStateController *)mem)->state, state); }

void h_set_state(void *mem, const double *state) { ((TimeStateController *)mem)->state = row_state(state); }

void h_reset(void *mem) { TimeStateController_reset(mem); }

/* The fixed design's gains (16), its landing (predicted_landing of xi, tau rows: n out), the plant
 * model's parameters (9: l, d, board_half_width, margin_limit, max_joint_speed, mode, ball_radius,
 * rolling_ratio, motor_lag) and the designs' count. */
int h_inspect(const void *mem, size_t n, const double *rows, double *landing, double *gains, double *plant_model) {
    const TimeStateController *c = mem;
    memcpy(gains, c->fixed.k_plus, 8 * sizeof(double));
    memcpy(gains + 8, c->fixed.k_minus, 8 * sizeof(double));
    for (size_t i = 0; i < n; i++) {
        ModelError e;
        if (TimeStateController_predicted_landing(c, rows + 5 * i, rows[5 * i + 4], landing + i, &e)) landing[i] = -1.0;
    }
    const PlantParams *pp = &c->plant_model;
    const double v[9] = {pp->geometry.l, pp->geometry.d, pp->board_half_width, pp->margin_limit, pp->max_joint_speed,
                         (double)pp->speed_limit_mode, pp->ball_radius, pp->rolling_ratio, pp->motor_lag};
    memcpy(plant_model, v, sizeof v);
    return c->n_designs;
}

/* _check_measurement(geometry, y, h) and _chi_norm per case (y rows, h each): out chi_norm. */
void h_check_measurement(size_t n, const double *geometry, const double *ys, const double *hs, double *out, int *kind,
                         char *msg, size_t stride) {
    Geometry g = {geometry[0], geometry[1]};
    for (size_t i = 0; i < n; i++) {
        Measurement y = row_measurement(ys + MEASUREMENT_ROW * i);
        ModelError e;
        int r = timestate_check_measurement(&g, &y, hs[i], &e);
        const double xi[4] = {y.xb, y.yb, y.xe, y.ye};
        if (!r) r = timestate_chi_norm(xi, y.theta_e, out + i, &e);
        report(r, &e, i, kind, msg, stride);
    }
}
