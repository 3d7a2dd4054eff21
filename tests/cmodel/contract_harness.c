/* The tests' entry points to contract.c (tests/cmodel/test_c_contract.py binds them through
 * tests/helpers/controller_cases.py): the structs as rows of doubles (controller_rows.h), each
 * case's error as its kind and message at a stride of `stride` bytes. Test code, not the model. */
#include <string.h>

#include "contract.h"
#include "controller_rows.h"

#include "harness_report.h"

/* Each rule (0 restart_not_below_stop, 1 goal_is_rotation, 2 goal_reachable, 3 q_goal) on n rows of
 * params; out: q_goal (4) for rule 3, else restart_threshold and budget. */
void h_rules(int rule, size_t n, const double *params, double *out, int *kind, char *msg, size_t stride) {
    for (size_t i = 0; i < n; i++) {
        ControllerParams p = row_params(params + PARAMS_ROW * i);
        ModelError e;
        int r = 0;
        double *o = out + 4 * i;
        if (rule == 0) r = contract_restart_not_below_stop(&p, &e);
        if (rule == 1) r = contract_goal_is_rotation(&p, &e);
        if (rule == 2) r = contract_goal_reachable(&p, &e);
        if (rule == 3) {
            Quaternion q;
            r = ControllerParams_q_goal(&p, &q, &e);
            if (!r) o[0] = q.w, o[1] = q.x, o[2] = q.y, o[3] = q.z;
        } else {
            o[0] = ControllerParams_restart_threshold(&p), o[1] = ControllerParams_budget(&p);
        }
        report(r, &e, i, kind, msg, stride);
    }
}

/* The defaults: ControllerState() (STATE_ROW) and Command() (COMMAND_ROW). */
void h_defaults(double *state, double *command) {
    ControllerState st = ControllerState_default();
    state_row(&st, state);
    Command c = Command_default();
    command_row(&c, command);
}

/* A state row through the struct and back (the layout both ways). */
void h_state_round_trip(const double *in, double *out) {
    ControllerState st = row_state(in);
    state_row(&st, out);
}

/* Measurement's names and units, joined by spaces ("xb m yb m ..."). */
void h_measurement_doc(char *out, size_t size) {
    size_t len = 0;
    out[0] = '\0';
    for (int i = 0; i < MEASUREMENT_FIELDS; i++) {
        const char *parts[2] = {Measurement_name(i), Measurement_unit(i)};
        for (int j = 0; j < 2; j++) {
            size_t k = strlen(parts[j]);
            if (len + k + 2 > size) return;
            memcpy(out + len, parts[j], k), len += k;
            out[len++] = ' ', out[len] = '\0';
        }
    }
}

/* Measurement.of(y, ball) for outputs y (20 doubles in PlantOutputs' order, on_board 0 or 1) and a
 * ball of n_ball values (0: None); Measurement_at of each field into out (11). */
void h_measurement_of(const double *y, const double *ball, size_t n_ball, double *out) {
    PlantOutputs o = {y[0],  y[1],  y[2],  y[3],  y[4],  y[5],  y[6],  y[7],  y[8],  y[9],
                      y[10] != 0.0, y[11], y[12], y[13], y[14], y[15], y[16], y[17], y[18], y[19]};
    Measurement m = Measurement_of(&o, n_ball ? ball : NULL, n_ball);
    for (int i = 0; i < MEASUREMENT_FIELDS; i++) out[i] = Measurement_at(&m, i);
}

/* Budget.exhausted(p) and .restarts of budgets (excursions, elapsed, holding) with params rows. */
void h_budget(size_t n, const double *params, const double *budgets, double *out) {
    for (size_t i = 0; i < n; i++) {
        ControllerParams p = row_params(params + PARAMS_ROW * i);
        const double *b = budgets + 3 * i;
        Budget budget = {(int64_t)b[0], b[1], b[2] != 0.0};
        out[2 * i] = Budget_exhausted(&budget, &p);
        out[2 * i + 1] = (double)Budget_restarts(&budget);
    }
}
