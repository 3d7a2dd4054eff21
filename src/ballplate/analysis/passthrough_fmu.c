/* passthrough_fmu.c: a model adapter that computes nothing, for `ballplate bench` (bench_native.py):
 * built by cbuild over a model's own variable tables, it makes a native FMU with that model's
 * variables, the FMU core's checks and get/set, and a step that leaves every value as it is, so
 * that our master's cost over native FMUs (its floor) is measured apart from the model's. It is
 * built for the bench only and never shipped. */
#include "fmu.h"
#include "generated.h"

static int instantiate(void *model, Slot *slots, ModelError *err) {
    (void)model, (void)slots, (void)err;
    return 0;
}

static int initialize(void *model, Slot *slots, ModelError *err) {
    (void)model, (void)slots, (void)err;
    return 0;
}

static int step(void *model, Slot *slots, double t, double h, const Fmu *fmu, ModelError *err) {
    (void)model, (void)slots, (void)t, (void)h, (void)fmu, (void)err;
    return 0;
}

const FmuModel FMU_MODEL = {
    .size = 1,
    .scratch = 0,
    .instantiate = instantiate,
    .initialize = initialize,
    .step = step,
    .check = NULL,
};
