/* timestate_fmu.c: the model adapter of the native TimeStateController (fmu_src/timestate_controller.py
 * in C): the time-state controller (timestate.h) behind the FMU core (fmu.h), through the generated
 * tables (generated.h: build_ControllerParams and its nested build_Geometry, build_LqWeights,
 * build_Limits, read_Measurement, publish_Command). */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fmu.h"
#include "generated.h"
#include "timestate.h"

/* The adapter's state (TimeStateController's _controller, None until initialised): a plain struct,
 * copied by an FMU state up to the controller's attitude-plan storage (its `work`, the last of it,
 * which is scratch: FMU_MODEL.scratch). The controller is about 800 KiB: it lives here, in the block
 * the core allocates, never on a stack. */
typedef struct {
    bool built; /* _controller is not None */
    TimeStateController controller;
} ControllerModel;

/* TimeStateController.__init__: nothing is built before initialisation (the slots hold the start
 * values: START_INPUTS and the Command at rest with both errors 0.0). */
static int instantiate(void *model, Slot *slots, ModelError *err) {
    ControllerModel *m = model;
    (void)slots, (void)err;
    m->built = false;
    return 0;
}

/* TimeStateController._initialize: the parameters from their slots, checked (ranges, then rules),
 * then the controller with its LQ designs (the fixed one and, turn_rule scheduled, the family's).
 * A failure leaves no controller (the steps are refused with its message). */
static int initialize(void *model, Slot *slots, ModelError *err) {
    ControllerModel *m = model;
    ControllerParams params;
    m->built = false;
    if (build_ControllerParams(slots, &params, err)) return (int)err->kind;
    if (TimeStateController_init(&m->controller, &params, NULL, 0, err)) return (int)err->kind;
    m->built = true;
    return 0;
}

/* The warning of a budget spent, as _step writes it: time_budget ran out, or max_restarts. */
static void warn_holding(const TimeStateController *c, double t, double chi_norm, const Fmu *fmu) {
    const ControllerParams *p = &c->params;
    char why[MODEL_MESSAGE_SIZE], message[MODEL_MESSAGE_SIZE];
    if (c->state.budget.elapsed > ControllerParams_budget(p))
        model_format(why, sizeof why, "time_budget = {r} s ran out", p->time_budget);
    else
        model_format(why, sizeof why,
                     "max_restarts = {d} excursions after the first did not reach |chi| <= eps_stop{s}",
                     (long long)p->max_restarts,
                     p->orientation_mode != ORIENTATION_MODE_POSITION ? " and the orientation within orientation_tol"
                                                                      : "");
    model_format(message, sizeof message, "t = {r} s: {s} (|chi| = {.3g}); holding still (output holding)", t, why,
                 chi_norm);
    fmu_log(fmu, STATUS_WARNING, message);
}

/* What _step says of a step that went on: the board stalled, the first inputs no plant state, a
 * budget spent (each once, when it becomes so; in the Python's order). */
static void warn(const TimeStateController *c, double t, const bool was[3], double chi_norm, const Fmu *fmu) {
    const ControllerState *st = &c->state;
    char message[MODEL_MESSAGE_SIZE];
    if (st->delay.stalled && !was[2]) {
        model_format(message, sizeof message,
                     "t = {r} s: the board angle theta_e has not moved over the last step although the commands "
                     "turned it: the plant does not follow (are the inputs connected to the plant's outputs?)",
                     t);
        fmu_log(fmu, STATUS_WARNING, message);
    }
    if (st->held_start && !was[0]) {
        model_format(message, sizeof message,
                     "the inputs at t = {r} s are not a plant state (did the importer pass the plant's initial "
                     "outputs on?); holding still for this first step",
                     t);
        fmu_log(fmu, STATUS_WARNING, message);
    }
    if (st->budget.holding && !was[1]) warn_holding(c, t, chi_norm, fmu);
}

/* TimeStateController._step: the command for [t, t + h] from the inputs (the plant at t), published
 * as the outputs. A refused step publishes nothing (the controller's state is as the Python's
 * exception leaves it). */
static int step(void *model, Slot *slots, double t, double h, const Fmu *fmu, ModelError *err) {
    ControllerModel *m = model;
    if (!m->built) return model_fail(err, ERR_VALUE, "the controller is not initialised");
    TimeStateController *c = &m->controller;
    const ControllerState *st = &c->state;
    const bool was[3] = {st->held_start, st->budget.holding, st->delay.stalled};
    Measurement y;
    Command cmd;
    read_Measurement(slots, &y);
    int kind = TimeStateController_step(c, &y, h, &cmd, err);
    if (kind) return kind;
    publish_Command(&cmd, slots);
    warn(c, t, was, cmd.chi_norm, fmu);
    return 0;
}

/* -- the check of a state's bytes ----------------------------------------------------------- */

/* A bool from bytes: whether its byte is 0 or 1 (any other is no bool). */
static bool is_bool(const bool *b) {
    unsigned char byte;
    memcpy(&byte, b, 1);
    return byte <= 1;
}

/* The first of the controller state's flags whose byte is no bool (NULL: none). */
static const char *bad_flag(const ControllerState *st) {
    const struct {
        const bool *flag;
        const char *name;
    } flags[] = {
        {&st->started, "started"},
        {&st->converged, "converged"},
        {&st->held_start, "held_start"},
        {&st->delay.has_theta_prev, "delay.theta_prev"},
        {&st->delay.stalled, "delay.stalled"},
        {&st->budget.holding, "budget.holding"},
        {&st->loop.has_loop, "loop.loop"},
        {&st->loop.has_start, "loop.start"},
        {&st->loop.oriented, "loop.oriented"},
        {&st->watch.has_q_first, "watch.q_first"},
        {&st->watch.q_moved, "watch.q_moved"},
    };
    for (size_t i = 0; i < sizeof flags / sizeof flags[0]; i++)
        if (!is_bool(flags[i].flag)) return flags[i].name;
    return NULL;
}

/* What no ControllerModel the adapter made can hold (a state's bytes may come from anywhere): flags
 * that are no bools, more designs than the family, an excursion of a design it does not have (which
 * would index out of bounds) or of no direction, a phase the controller has not, a loop flown
 * without its loop. */
static int check(const void *model, ModelError *err) {
    const ControllerModel *m = model;
    if (!is_bool(&m->built)) return model_fail(err, ERR_VALUE, "the state's controller is neither built nor not");
    if (!m->built) return 0;
    const TimeStateController *c = &m->controller;
    const ControllerState *st = &c->state;
    const char *flag = bad_flag(st);
    if (flag) return model_fail(err, ERR_VALUE, "the state's {s} is not a bool", flag);
    if (c->n_designs < 0 || c->n_designs > FAMILY_SIZE)
        return model_fail(err, ERR_VALUE, "the state's controller has {d} designs, not 0 to {d}",
                          (long long)c->n_designs, (long long)FAMILY_SIZE);
    const Excursion *x = &st->excursion;
    bool moving = st->phase == 1 || st->phase == -1;
    if (x->design < -1 || x->design >= c->n_designs || (x->direction != 1 && x->direction != -1) ||
        (moving && c->n_designs > 0 && x->design < 0))
        return model_fail(err, ERR_VALUE, "the state's excursion (design {d}, direction {d}) is not one of {d} designs",
                          (long long)x->design, (long long)x->direction, (long long)c->n_designs);
    if (!moving && st->phase != 0 && st->phase != LOOP)
        return model_fail(err, ERR_VALUE, "the state's phase = {d} is not -1, 0, 1 or 2", (long long)st->phase);
    if (st->phase == LOOP && !(st->loop.has_loop && st->loop.has_start))
        return model_fail(err, ERR_VALUE, "the state's phase 2 (an orientation loop) has no loop");
    return 0;
}

const FmuModel FMU_MODEL = {
    .size = sizeof(ControllerModel),
    .scratch = sizeof(ControllerModel) - (offsetof(ControllerModel, controller) + offsetof(TimeStateController, work)),
    .instantiate = instantiate,
    .initialize = initialize,
    .step = step,
    .check = check,
};
