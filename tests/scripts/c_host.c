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
 * With C_HOST_DELETE_PLANT set, after the first run the plant is freed, closed and its folder
 * deleted (as hosts do with temporary folders) while the controller steps on alone, MORE_STEPS
 * steps, half of them in a new instance; it prints "alone steps M" instead of reopening.
 */
#define _XOPEN_SOURCE 700
#include <dlfcn.h>
#include <ftw.h>
#include <pthread.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} callbacks_t;

typedef struct {
    void *lib;
    char dir[4096], guid[128], *xml;
    fmi2Component c;
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const callbacks_t *, int, int);
    int (*setup)(fmi2Component, int, double, double, int, double);
    int (*enter)(fmi2Component), (*exit_init)(fmi2Component), (*terminate)(fmi2Component);
    int (*get_real)(fmi2Component, const unsigned *, size_t, double *);
    int (*set_real)(fmi2Component, const unsigned *, size_t, const double *);
    int (*get_boolean)(fmi2Component, const unsigned *, size_t, int *);
    int (*do_step)(fmi2Component, double, double, int);
    void (*free_instance)(fmi2Component);
} fmu_t;

static void logger(void *env, const char *name, int status, const char *category, const char *message, ...) {
    (void)env; (void)category;
    printf("[%s %d] %s\n", name, status, message);
}

static void die(const char *what, const char *detail) {
    fprintf(stderr, "c_host: %s: %s\n", what, detail);
    exit(2);
}

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) die("cannot open", path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    rewind(f);
    char *text = malloc((size_t)n + 1);
    if (!text || fread(text, 1, (size_t)n, f) != (size_t)n) die("cannot read", path);
    text[n] = '\0';
    fclose(f);
    return text;
}

/* The value reference of variable `name` in the model description. */
static unsigned vr(const fmu_t *fmu, const char *name) {
    char key[256];
    snprintf(key, sizeof key, "<ScalarVariable name=\"%s\"", name);
    const char *at = strstr(fmu->xml, key);
    const char *ref = at ? strstr(at, "valueReference=\"") : NULL;
    if (!ref) die("no variable", name);
    return (unsigned)strtoul(ref + 16, NULL, 10);
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) die("no symbol", name);
    return f;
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
    fmu->get_boolean = symbol(fmu->lib, "fmi2GetBoolean");
    fmu->do_step = symbol(fmu->lib, "fmi2DoStep");
    fmu->free_instance = symbol(fmu->lib, "fmi2FreeInstance");
}

static const callbacks_t callbacks = {logger, calloc, free, NULL, NULL};

static int start(fmu_t *fmu, const char *name) {
    char resources[4200];
    snprintf(resources, sizeof resources, "file://%s/resources", fmu->dir);
    fmu->c = fmu->instantiate(name, 1, fmu->guid, resources, &callbacks, 0, 1);
    if (!fmu->c) { /* the FMU said why through the logger: exit normally, with a status that says so */
        printf("instantiate failed: %s\n", name);
        exit(3);
    }
    return fmu->setup(fmu->c, 0, 0.0, 0.0, 0, 0.0) | fmu->enter(fmu->c) | fmu->exit_init(fmu->c);
}

static int stop(fmu_t *fmu) {
    int status = fmu->terminate(fmu->c);
    fmu->free_instance(fmu->c);
    return status;
}

static void open_fmu(fmu_t *fmu, const char *dir, const char *model) {
    snprintf(fmu->dir, sizeof fmu->dir, "%s", dir);
    char path[4200];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    fmu->xml = read_file(path);
    const char *g = strstr(fmu->xml, "guid=\"");
    if (!g || sscanf(g + 6, "%127[^\"]", fmu->guid) != 1) die("no guid in", path);
    load(fmu, model);
}

/* Plant outputs read by the controller, in the order of its inputs (xb, yb come from the ball sensor). */
static const char *const MEASURED[] = {"xb_sensed", "yb_sensed", "xe", "ye", "theta_e", "q1", "q2"};
static const char *const INPUTS[] = {"xb", "yb", "xe", "ye", "theta_e", "q1", "q2"};
static const char *const SPEEDS[] = {"q1_dot", "q2_dot", "q3_dot"};
static const char *const STATE[] = {"xb", "yb", "xe", "ye", "theta_e"};

typedef struct { unsigned measured[7], inputs[7], speeds_out[3], speeds_in[3], state[5], converged; } wiring_t;

static wiring_t wire(const fmu_t *plant, const fmu_t *controller) {
    wiring_t w;
    for (int i = 0; i < 7; i++) w.measured[i] = vr(plant, MEASURED[i]), w.inputs[i] = vr(controller, INPUTS[i]);
    for (int i = 0; i < 3; i++) w.speeds_out[i] = vr(controller, SPEEDS[i]), w.speeds_in[i] = vr(plant, SPEEDS[i]);
    for (int i = 0; i < 5; i++) w.state[i] = vr(plant, STATE[i]);
    w.converged = vr(controller, "converged");
    return w;
}

/* One Gauss-Seidel step from t: controller on the plant at t, then the plant on its command. */
static int step(fmu_t *plant, fmu_t *controller, const wiring_t *w, double t, double h) {
    double y[7], u[3];
    int status = plant->get_real(plant->c, w->measured, 7, y);
    status |= controller->set_real(controller->c, w->inputs, 7, y);
    status |= controller->do_step(controller->c, t, h, 1);
    status |= controller->get_real(controller->c, w->speeds_out, 3, u);
    status |= plant->set_real(plant->c, w->speeds_in, 3, u);
    return status | plant->do_step(plant->c, t, h, 1);
}

static double chi(fmu_t *plant, const wiring_t *w, int *status) {
    double s[5];
    *status |= plant->get_real(plant->c, w->state, 5, s);
    double ex = s[2] - 0.0, ey = s[3] - 0.35; /* the paper's goal (0, 0.35) m */
    return sqrt(s[0] * s[0] + s[1] * s[1] + ex * ex + ey * ey + s[4] * s[4]);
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
    for (; m < more / 2 && status == 0; m++, t += h) status |= controller->do_step(controller->c, t, h, 1);
    status |= stop(controller);
    status |= start(controller, "controller-alone");
    for (long j = 0; m < more && status == 0; m++, j++) status |= controller->do_step(controller->c, j * h, h, 1);
    status |= controller->get_real(controller->c, w->speeds_out, 3, u) | stop(controller);
    printf("alone steps %ld\ndone\n", m);
    fflush(stdout);
    free(plant->xml);
    free(controller->xml);
    return status ? 1 : 0;
}

static int run(char **argv) {
    double stop_time = atof(argv[3]), h = atof(argv[4]);
    long n = lround(stop_time / h), more = atol(argv[5]);
    fmu_t plant = {0}, controller = {0};
    open_fmu(&plant, argv[1], "BallPlatePlant");
    open_fmu(&controller, argv[2], "TimeStateController");
    wiring_t w = wire(&plant, &controller);
    int status = start(&plant, "plant") | start(&controller, "controller");
    double settled = 0.0; /* time of the sample after the last one with |chi| > 1e-6 */
    if (chi(&plant, &w, &status) > 1e-6) settled = NAN;
    long k = 0;
    for (; k < n && status == 0; k++) {
        status |= step(&plant, &controller, &w, k * h, h);
        if (chi(&plant, &w, &status) > 1e-6) settled = NAN;
        else if (isnan(settled)) settled = (k + 1) * h;
    }
    int converged = 0;
    status |= controller.get_boolean(controller.c, &w.converged, 1, &converged);
    if (!getenv("C_HOST_DELETE_PLANT")) status |= stop(&controller) | stop(&plant);
    printf("settled %.17g\nconverged %d\nsteps %ld\n", settled, converged, k);
    if (getenv("C_HOST_DELETE_PLANT")) return status | run_alone(&plant, &controller, &w, k * h, h, more);
    /* close both binaries, open them again, new instances, more steps */
    dlclose(plant.lib);
    dlclose(controller.lib);
    load(&plant, "BallPlatePlant");
    load(&controller, "TimeStateController");
    status |= start(&plant, "plant2") | start(&controller, "controller2");
    long m = 0;
    for (; m < more && status == 0; m++) status |= step(&plant, &controller, &w, m * h, h);
    status |= stop(&controller) | stop(&plant);
    printf("reopened steps %ld\ndone\n", m);
    fflush(stdout);
    free(plant.xml);
    free(controller.xml);
    return status ? 1 : 0;
}

static void *run_on_thread(void *argv) {
    static int rc;
    rc = run(argv);
    return &rc;
}

int main(int argc, char **argv) {
    if (argc != 6) die("usage", "c_host PLANT_DIR CONTROLLER_DIR STOP_TIME STEP MORE_STEPS");
    const char *kib = getenv("C_HOST_STACK_KIB");
    if (!kib || !kib[0]) return run(argv);
    pthread_attr_t attr;
    pthread_t thread;
    void *rc = NULL;
    pthread_attr_init(&attr);
    if (pthread_attr_setstacksize(&attr, (size_t)atol(kib) * 1024) != 0) die("stack size", kib);
    if (pthread_create(&thread, &attr, run_on_thread, argv) != 0) die("thread", kib);
    pthread_join(thread, &rc);
    return *(int *)rc;
}
