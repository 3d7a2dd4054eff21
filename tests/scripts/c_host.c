/* A co-simulation host not written in Python: the plant and the controller FMU coupled in C.
 *
 * Usage: c_host PLANT_DIR CONTROLLER_DIR STOP_TIME STEP MORE_STEPS
 * Each DIR is an extracted FMU. Only the FMI 2.0 API is used: no libpython preloaded, nothing
 * called outside fmi2*. Gauss-Seidel, controller first (the controller reads the plant at t, the
 * plant steps on its command over [t, t + h]), initial outputs passed on, as our Python master
 * does. Then both binaries are closed and opened again, new instances made, and MORE_STEPS steps
 * taken. Prints "settled T" (from when |chi| stays <= 1e-6, T = nan if never), "converged 0|1",
 * "steps N", "reopened steps M" and "done"; exit 0 when every call returned fmi2OK, 3 when an
 * instantiation failed (the FMU logs why), 1 when another call did not return fmi2OK.
 * With C_HOST_STACK_KIB set, everything runs on a thread with a stack of that many KiB (as JVM
 * hosts, musl and thread pools give), not on the main thread.
 * With C_HOST_TURN_RULE=N, the controller (the FMU with a turn_rule) starts with turn_rule N (0 plans
 * nothing: cheap under valgrind).
 * With C_HOST_DELETE_PLANT set, after the first run the plant is freed, closed and its folder
 * deleted (as hosts do with temporary folders) while the controller steps on alone, MORE_STEPS
 * steps, half of them in a new instance; it prints "alone steps M" instead of reopening.
 */
#define _XOPEN_SOURCE 700
#include <ftw.h>
#include <pthread.h>

#include "fmi2FunctionTypes.h" /* the FMI standard's (src/ballplate/fmu/native/vendor/fmi/) */

typedef struct {
    void *lib;
    char dir[4096], token[128], *xml; /* token: the guid */
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2DoStepTYPE *do_step;
    fmi2FreeInstanceTYPE *free_instance;
} fmu_t;

#define HOST "c_host"
#define VARIABLE "<ScalarVariable name=\"%s\""
#define TOKEN "guid"
#include "c_host_common.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)category;
    printf("[%s %d] %s\n", name, status, message);
}

static void load(fmu_t *fmu, const char *model) {
    char path[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", fmu->dir, model);
    fmu->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!fmu->lib) die("dlopen", dlerror());
    fmu->instantiate = symbol(fmu->lib, "fmi2Instantiate");
    fmu->setup = symbol(fmu->lib, "fmi2SetupExperiment");
    fmu->enter = symbol(fmu->lib, "fmi2EnterInitializationMode");
    fmu->exit_init = symbol(fmu->lib, "fmi2ExitInitializationMode");
    fmu->terminate = symbol(fmu->lib, "fmi2Terminate");
    fmu->get_real = symbol(fmu->lib, "fmi2GetReal");
    fmu->set_real = symbol(fmu->lib, "fmi2SetReal");
    fmu->set_integer = symbol(fmu->lib, "fmi2SetInteger");
    fmu->get_boolean = symbol(fmu->lib, "fmi2GetBoolean");
    fmu->do_step = symbol(fmu->lib, "fmi2DoStep");
    fmu->free_instance = symbol(fmu->lib, "fmi2FreeInstance");
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static int start(fmu_t *fmu, const char *name) {
    char resources[4200];
    snprintf(resources, sizeof resources, "file://%s/resources", fmu->dir);
    fmu->c = fmu->instantiate(name, fmi2CoSimulation, fmu->token, resources, &callbacks, fmi2False, fmi2True);
    check_instance(fmu, name);
    int status = fmu->setup(fmu->c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    const char *rule = getenv("C_HOST_TURN_RULE");
    if (rule && rule[0] && strstr(fmu->xml, "<ScalarVariable name=\"turn_rule\"")) {
        const unsigned ref = vr(fmu, "turn_rule");
        const int value = atoi(rule);
        status |= fmu->set_integer(fmu->c, &ref, 1, &value);
    }
    return status | fmu->enter(fmu->c) | fmu->exit_init(fmu->c);
}

static int get_reals(fmu_t *fmu, const unsigned refs[], size_t n, double values[]) {
    return fmu->get_real(fmu->c, refs, n, values);
}

static int set_reals(fmu_t *fmu, const unsigned refs[], size_t n, const double values[]) {
    return fmu->set_real(fmu->c, refs, n, values);
}

static int do_step(fmu_t *fmu, double t, double h) { return fmu->do_step(fmu->c, t, h, fmi2True); }

static int get_converged(fmu_t *fmu, unsigned ref, int *converged) {
    return fmu->get_boolean(fmu->c, &ref, 1, converged);
}

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw) {
    (void)st; (void)flag; (void)ftw;
    return remove(path);
}

/* Free and close the plant, delete its folder, step the controller alone from t (held inputs). */
static int run_alone(fmu_t *plant, fmu_t *controller, const wiring_t *w, double t, double h, long more) {
    int status = stop(plant);
    dlclose(plant->lib);
    if (nftw(plant->dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS) != 0) die("cannot delete", plant->dir);
    double u[3];
    long m = 0;
    for (; m < more / 2 && status == 0; m++, t += h) status |= do_step(controller, t, h);
    status |= stop(controller);
    status |= start(controller, "controller-alone");
    for (long j = 0; m < more && status == 0; m++, j++) status |= do_step(controller, j * h, h);
    status |= get_reals(controller, w->speeds_out, 3, u) | stop(controller);
    printf("alone steps %ld\ndone\n", m);
    fflush(stdout);
    free(plant->xml);
    free(controller->xml);
    return status ? 1 : 0;
}

static int run_c_host(char **argv) { return run(argv, getenv("C_HOST_DELETE_PLANT") ? run_alone : NULL); }

static void *run_on_thread(void *argv) {
    static int rc;
    rc = run_c_host(argv);
    return &rc;
}

int main(int argc, char **argv) {
    if (argc != 6) die("usage", "c_host PLANT_DIR CONTROLLER_DIR STOP_TIME STEP MORE_STEPS");
    const char *kib = getenv("C_HOST_STACK_KIB");
    if (!kib || !kib[0]) return run_c_host(argv);
    pthread_attr_t attr;
    pthread_t thread;
    void *rc = NULL;
    pthread_attr_init(&attr);
    if (pthread_attr_setstacksize(&attr, (size_t)atol(kib) * 1024) != 0) die("stack size", kib);
    if (pthread_create(&thread, &attr, run_on_thread, argv) != 0) die("thread", kib);
    pthread_join(thread, &rc);
    return *(int *)rc;
}
