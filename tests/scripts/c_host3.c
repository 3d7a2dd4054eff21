/* A co-simulation host not written in Python: the plant and the controller FMU coupled in C, FMI 3.0.
 * (c_host.c is the same host for FMI 2.0.)
 *
 * Usage: c_host3 PLANT_DIR CONTROLLER_DIR STOP_TIME STEP MORE_STEPS
 * Each DIR is an extracted FMU. Only the FMI 3.0 API is used: no libpython preloaded, nothing
 * called outside fmi3*. Gauss-Seidel, controller first (the controller reads the plant at t, the
 * plant steps on its command over [t, t + h]), initial outputs passed on, as our Python master
 * does. Then both binaries are closed and opened again, new instances made, and MORE_STEPS steps
 * taken. Prints "settled T" (from when |chi| stays <= 1e-6, T = nan if never), "converged 0|1",
 * "steps N", "reopened steps M" and "done"; exit 0 when every call returned fmi3OK, 3 when an
 * instantiation failed (the FMU logs why), 1 when another call did not return fmi3OK.
 */
#include "fmi3FunctionTypes.h" /* the FMI standard's (src/ballplate/fmu/native/vendor/fmi/) */

typedef struct {
    void *lib;
    char dir[4096], token[128], *xml; /* token: the instantiationToken */
    fmi3Instance c;
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3TerminateTYPE *terminate;
    fmi3GetFloat64TYPE *get_real;
    fmi3SetFloat64TYPE *set_real;
    fmi3GetBooleanTYPE *get_boolean;
    fmi3DoStepTYPE *do_step;
    fmi3FreeInstanceTYPE *free_instance;
} fmu_t;

#define HOST "c_host3"
#define VARIABLE " name=\"%s\" valueReference=\""
#define TOKEN "instantiationToken"
#include "c_host_common.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)category;
    printf("[%s %d] %s\n", (const char *)env, status, message);
}

static void load(fmu_t *fmu, const char *model) {
    char path[4200];
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", fmu->dir, model);
    fmu->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!fmu->lib) die("dlopen", dlerror());
    fmu->instantiate = symbol(fmu->lib, "fmi3InstantiateCoSimulation");
    fmu->enter = symbol(fmu->lib, "fmi3EnterInitializationMode");
    fmu->exit_init = symbol(fmu->lib, "fmi3ExitInitializationMode");
    fmu->terminate = symbol(fmu->lib, "fmi3Terminate");
    fmu->get_real = symbol(fmu->lib, "fmi3GetFloat64");
    fmu->set_real = symbol(fmu->lib, "fmi3SetFloat64");
    fmu->get_boolean = symbol(fmu->lib, "fmi3GetBoolean");
    fmu->do_step = symbol(fmu->lib, "fmi3DoStep");
    fmu->free_instance = symbol(fmu->lib, "fmi3FreeInstance");
}

static int start(fmu_t *fmu, const char *name) {
    char resources[4200];
    snprintf(resources, sizeof resources, "%s/resources/", fmu->dir);
    fmu->c = fmu->instantiate(name, fmu->token, resources, false, true, false, false, NULL, 0, (void *)name, logger,
                              NULL);
    check_instance(fmu, name);
    return fmu->enter(fmu->c, false, 0.0, 0.0, false, 0.0) | fmu->exit_init(fmu->c);
}

static int get_reals(fmu_t *fmu, const unsigned refs[], size_t n, double values[]) {
    return fmu->get_real(fmu->c, refs, n, values, n);
}

static int set_reals(fmu_t *fmu, const unsigned refs[], size_t n, const double values[]) {
    return fmu->set_real(fmu->c, refs, n, values, n);
}

static int do_step(fmu_t *fmu, double t, double h) {
    bool event, terminate, early;
    double last;
    return fmu->do_step(fmu->c, t, h, true, &event, &terminate, &early, &last);
}

static int get_converged(fmu_t *fmu, unsigned ref, int *converged) {
    bool value = false;
    int status = fmu->get_boolean(fmu->c, &ref, 1, &value, 1);
    *converged = value;
    return status;
}

int main(int argc, char **argv) {
    if (argc != 6) die("usage", "c_host3 PLANT_DIR CONTROLLER_DIR STOP_TIME STEP MORE_STEPS");
    return run(argv, NULL);
}
