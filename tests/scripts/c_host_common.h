/* What the two C hosts share: c_host.c (FMI 2.0) and c_host3.c (FMI 3.0) make the same run (see
 * c_host.c) through the functions of either standard.
 *
 * The including file defines, before including this:
 * - HOST, its name in messages;
 * - VARIABLE, what stands in the model description before a variable's valueReference (%s: its name);
 * - TOKEN, the attribute of the model description that start() passes on (guid, instantiationToken);
 * - fmu_t, with the fields lib, dir, token, xml, c (the instance), terminate and free_instance;
 * and, after it, the FMI calls declared below (start calls check_instance).
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Plant outputs read by the controller, in the order of its inputs (xb, yb come from the ball sensor). */
static const char *const MEASURED[] = {"xb_sensed", "yb_sensed", "xe", "ye", "theta_e", "q1", "q2"};
static const char *const INPUTS[] = {"xb", "yb", "xe", "ye", "theta_e", "q1", "q2"};
static const char *const SPEEDS[] = {"q1_dot", "q2_dot", "q3_dot"};
static const char *const STATE[] = {"xb", "yb", "xe", "ye", "theta_e"};

typedef struct { unsigned measured[7], inputs[7], speeds_out[3], speeds_in[3], state[5], converged; } wiring_t;

/* The FMI calls (the including file's): look up the binary's functions; instantiate and initialise;
 * get and set Reals, step from t over h, read the controller's Boolean `converged`. Each returns the
 * FMI status (0 for OK). */
static void load(fmu_t *fmu, const char *model);
static int start(fmu_t *fmu, const char *name);
static int get_reals(fmu_t *fmu, const unsigned refs[], size_t n, double values[]);
static int set_reals(fmu_t *fmu, const unsigned refs[], size_t n, const double values[]);
static int do_step(fmu_t *fmu, double t, double h);
static int get_converged(fmu_t *fmu, unsigned ref, int *converged);

static void die(const char *what, const char *detail) {
    fprintf(stderr, HOST ": %s: %s\n", what, detail);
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
    snprintf(key, sizeof key, VARIABLE, name);
    const char *at = strstr(fmu->xml, key);
    const char *ref = at ? strstr(at, "valueReference=\"") : NULL;
    if (!ref) die("no variable", name);
    return (unsigned)strtoul(ref + 16, NULL, 10);
}

/* After start() instantiated `name`: exit 3 if that failed (the FMU said why through the logger),
 * normally, with a status that says so. */
static void check_instance(const fmu_t *fmu, const char *name) {
    if (fmu->c) return;
    printf("instantiate failed: %s\n", name);
    exit(3);
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) die("no symbol", name);
    return f;
}

/* The extracted FMU in dir: its model description, its TOKEN, its binary MODEL.so loaded. */
static void open_fmu(fmu_t *fmu, const char *dir, const char *model) {
    snprintf(fmu->dir, sizeof fmu->dir, "%s", dir);
    char path[4200];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    fmu->xml = read_file(path);
    const char *at = strstr(fmu->xml, TOKEN "=\"");
    if (!at || sscanf(at + strlen(TOKEN "=\""), "%127[^\"]", fmu->token) != 1) die("no " TOKEN " in", path);
    load(fmu, model);
}

static int stop(fmu_t *fmu) {
    int status = fmu->terminate(fmu->c);
    fmu->free_instance(fmu->c);
    return status;
}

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
    int status = get_reals(plant, w->measured, 7, y);
    status |= set_reals(controller, w->inputs, 7, y);
    status |= do_step(controller, t, h);
    status |= get_reals(controller, w->speeds_out, 3, u);
    status |= set_reals(plant, w->speeds_in, 3, u);
    return status | do_step(plant, t, h);
}

static double chi(fmu_t *plant, const wiring_t *w, int *status) {
    double s[5];
    *status |= get_reals(plant, w->state, 5, s);
    double ex = s[2] - 0.0, ey = s[3] - 0.35; /* the paper's goal (0, 0.35) m */
    return sqrt(s[0] * s[0] + s[1] * s[1] + ex * ex + ey * ey + s[4] * s[4]);
}

/* What a host does after the first run instead of reopening both binaries (c_host's
 * C_HOST_DELETE_PLANT): the instances are not stopped; t is where the run ended. */
typedef int (*instead_t)(fmu_t *plant, fmu_t *controller, const wiring_t *w, double t, double h, long more);

/* The run of argv (PLANT_DIR CONTROLLER_DIR STOP_TIME STEP MORE_STEPS, see c_host.c); the exit status. */
static int run(char **argv, instead_t instead) {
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
    status |= get_converged(&controller, w.converged, &converged);
    if (!instead) status |= stop(&controller) | stop(&plant);
    printf("settled %.17g\nconverged %d\nsteps %ld\n", settled, converged, k);
    if (instead) return status | instead(&plant, &controller, &w, k * h, h, more);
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
