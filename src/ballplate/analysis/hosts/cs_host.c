/* cs_host: a plain C co-simulation master for FMI 2.0 and FMI 3.0 co-simulation FMUs, generic over FMUs.
 *
 * It couples extracted FMUs as our Python master does (cosim/master.py): setupExperiment (FMI 3.0: the
 * start and stop time at enterInitializationMode), start values, exitInitialization, the initial outputs
 * passed on, then at t = start + k h each instance in the given order steps and passes its outputs on at
 * once (Gauss-Seidel). It is what the tests and `ballplate bench` run the FMUs in where no Python may be:
 * inside a Debian 11 root, under valgrind or callgrind, on a thread with a small stack, in 8 threads at
 * once, under Wine (built for Windows) and under qemu-user (built for aarch64).
 *
 * Usage (value references and types are resolved from the model descriptions by hosts/__init__.py):
 *   cs_host [--step H] [--stop T] [--out FILE] [--threads N] [--stack BYTES] [--cycles N] [--reopen] [--logging]
 *           --fmu DIR MODEL GUID NAME ...       extracted FMI 2.0 FMU, its model identifier, GUID, instance name
 *           --fmu3 DIR MODEL TOKEN NAME ...     extracted FMI 3.0 FMU, ..., its instantiationToken, ...
 *           --set I r|i|b VR VALUE ...          a start value of instance I (its index, from 0)
 *           --connect I VR J VR [M N] ...       Real output VR of I to Real input VR of J (FMI 3.0: of M and N
 *                                               values; an array feeds, or is fed by, consecutive links)
 *           --record I VR ...                   a Real variable written to FILE at every point
 * FILE gets one row per communication point: t and the recorded values, as doubles in the machine's
 * byte order (the exact bits); with --threads N, FILE.0 ... FILE.N-1, one whole run per thread, each with its own
 * instances. --stack runs each run on a thread with that stack size. --cycles N first instantiates,
 * initialises, steps once and frees every instance N times (for valgrind). --reopen then closes every
 * binary, loads it again and makes one more run into FILE.reopened. --logging instantiates with logging
 * on (the FMUs' messages are written to stderr as "[INSTANCE STATUS CATEGORY] MESSAGE"). The binary of an FMU is the one of
 * this host's platform: binaries/linux64, win64 or aarch64-linux (FMI 3.0: x86_64-linux, x86_64-windows,
 * aarch64-linux). Exit status: 0 when every call returned OK or Warning, 1 when a call failed (the call,
 * the time and the status on stderr, the FMU's own log before it), 2 on a usage or load error.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h" /* the FMI standard's (fmu/native/vendor/fmi/) */
#include "fmi3FunctionTypes.h"

/* What differs between the systems: loading a library (dlopen or LoadLibrary), the binaries'
 * folders (FMI 2.0, FMI 3.0) and suffix, the resource URI of a folder, and threads (POSIX or Windows). */
#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
#define BINARY2 "%s/binaries/win64/%s.dll"
#define BINARY3 "%s/binaries/x86_64-windows/%s.dll"
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *library_symbol(Library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static void close_library(Library lib) { FreeLibrary(lib); }
static const char *library_error(void) {
    static char text[64]; /* (a load error is reported once, before any thread starts) */
    snprintf(text, sizeof text, "Windows error %lu", (unsigned long)GetLastError());
    return text;
}
typedef HANDLE Thread;
typedef struct { void *(*run)(void *); void *arg; } ThreadStart;
static DWORD WINAPI thread_main(LPVOID p) {
    ThreadStart *t = p;
    t->run(t->arg);
    return 0;
}
static int start_thread(Thread *t, ThreadStart *start, size_t stack) {
    *t = CreateThread(NULL, stack, thread_main, start, stack ? STACK_SIZE_PARAM_IS_A_RESERVATION : 0, NULL);
    return *t == NULL;
}
static void join_thread(Thread t) {
    WaitForSingleObject(t, INFINITE);
    CloseHandle(t);
}
#else
#include <dlfcn.h>
#include <pthread.h>
typedef void *Library;
#if defined(__aarch64__)
#define BINARY2 "%s/binaries/aarch64-linux/%s.so" /* FMI 2.0 names no ARM platform: FMI 3.0's name */
#define BINARY3 "%s/binaries/aarch64-linux/%s.so"
#else
#define BINARY2 "%s/binaries/linux64/%s.so"
#define BINARY3 "%s/binaries/x86_64-linux/%s.so"
#endif
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *library_symbol(Library lib, const char *name) { return dlsym(lib, name); }
static void close_library(Library lib) { dlclose(lib); }
static const char *library_error(void) { return dlerror(); }
typedef pthread_t Thread;
typedef struct { void *(*run)(void *); void *arg; } ThreadStart;
static int start_thread(Thread *t, ThreadStart *start, size_t stack) {
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    int bad = stack && pthread_attr_setstacksize(&attr, stack) != 0;
    bad = bad || pthread_create(t, &attr, start->run, start->arg) != 0;
    pthread_attr_destroy(&attr);
    return bad;
}
static void join_thread(Thread t) { pthread_join(t, NULL); }
#endif

#define MAX_FMUS 8
#define MAX_LINKS 128

typedef struct {
    Library lib;
    int fmi; /* 2 or 3 */
    const char *dir, *model, *guid, *name; /* guid: FMI 3.0's instantiationToken; name: the instance's */
    char resources[4200];
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization;
    fmi2ExitInitializationModeTYPE *exit_initialization;
    fmi2TerminateTYPE *terminate;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi3InstantiateCoSimulationTYPE *instantiate3;
    fmi3FreeInstanceTYPE *free_instance3;
    fmi3EnterInitializationModeTYPE *enter_initialization3;
    fmi3ExitInitializationModeTYPE *exit_initialization3;
    fmi3TerminateTYPE *terminate3;
    fmi3DoStepTYPE *do_step3;
    fmi3GetFloat64TYPE *get_float64;
    fmi3SetFloat64TYPE *set_float64;
    fmi3SetInt32TYPE *set_int32;
    fmi3SetBooleanTYPE *set_boolean3;
} Fmu;

typedef void *Instance; /* an fmi2Component or an fmi3Instance */

typedef struct { int i; char type; fmi2ValueReference vr; double value; } Start;
typedef struct { int from; fmi2ValueReference out; int to; fmi2ValueReference in; int n_out, n_in; } Link;
typedef struct { int i; fmi2ValueReference vr; } Record;
typedef struct { /* the links from one instance to another, passed on in one get and one set */
    int from, to, n_out, n_in, values_out, values_in; /* variables and values (FMI 3.0 arrays hold several) */
    fmi2ValueReference out[MAX_LINKS], in[MAX_LINKS];
} Transfer;

typedef struct {
    Fmu fmus[MAX_FMUS];
    int n_fmus;
    Start starts[MAX_LINKS];
    int n_starts;
    Link links[MAX_LINKS];
    int n_links;
    Transfer transfers[MAX_FMUS * MAX_FMUS];
    int n_transfers;
    Record records[MAX_LINKS];
    int n_records;
    double step, stop;
    const char *out;
    int threads, cycles;
    size_t stack;
    int reopen, logging;
} Setup;

typedef struct {
    const Setup *setup;
    const char *out; /* this run's file, or NULL */
    int status;      /* 0, 1: a call failed */
} Run;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name ? name : "?", (int)status, category ? category : "", message);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    fprintf(stderr, "[%s %d %s] %s\n", env ? (const char *)env : "?", (int)status, category ? category : "", message);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

static void *symbol(Library lib, const char *model, const char *name) {
    void *f = library_symbol(lib, name);
    if (!f) {
        fprintf(stderr, "cs_host: %s has no symbol %s\n", model, name);
        exit(2);
    }
    return f;
}

#define SYMBOL(f, type, name) ((type *)symbol((f)->lib, (f)->model, name))

static void load(Fmu *f) {
    char path[4200];
    snprintf(path, sizeof path, f->fmi == 3 ? BINARY3 : BINARY2, f->dir, f->model);
    f->lib = open_library(path);
    if (!f->lib) {
        fprintf(stderr, "cs_host: cannot load %s: %s\n", path, library_error());
        exit(2);
    }
    if (f->fmi == 3) { /* a path ending in a separator, not a URI */
        snprintf(f->resources, sizeof f->resources, "%s/resources/", f->dir);
        f->instantiate3 = SYMBOL(f, fmi3InstantiateCoSimulationTYPE, "fmi3InstantiateCoSimulation");
        f->free_instance3 = SYMBOL(f, fmi3FreeInstanceTYPE, "fmi3FreeInstance");
        f->enter_initialization3 = SYMBOL(f, fmi3EnterInitializationModeTYPE, "fmi3EnterInitializationMode");
        f->exit_initialization3 = SYMBOL(f, fmi3ExitInitializationModeTYPE, "fmi3ExitInitializationMode");
        f->terminate3 = SYMBOL(f, fmi3TerminateTYPE, "fmi3Terminate");
        f->do_step3 = SYMBOL(f, fmi3DoStepTYPE, "fmi3DoStep");
        f->get_float64 = SYMBOL(f, fmi3GetFloat64TYPE, "fmi3GetFloat64");
        f->set_float64 = SYMBOL(f, fmi3SetFloat64TYPE, "fmi3SetFloat64");
        f->set_int32 = SYMBOL(f, fmi3SetInt32TYPE, "fmi3SetInt32");
        f->set_boolean3 = SYMBOL(f, fmi3SetBooleanTYPE, "fmi3SetBoolean");
        return;
    }
    /* file:///C:/dir/resources on Windows (a drive letter after the third slash), file:///dir/... else */
    snprintf(f->resources, sizeof f->resources, "file://%s%s/resources", f->dir[0] == '/' ? "" : "/", f->dir);
    for (char *c = f->resources; *c; c++)
        if (*c == '\\') *c = '/';
    f->instantiate = SYMBOL(f, fmi2InstantiateTYPE, "fmi2Instantiate");
    f->free_instance = SYMBOL(f, fmi2FreeInstanceTYPE, "fmi2FreeInstance");
    f->setup_experiment = SYMBOL(f, fmi2SetupExperimentTYPE, "fmi2SetupExperiment");
    f->enter_initialization = SYMBOL(f, fmi2EnterInitializationModeTYPE, "fmi2EnterInitializationMode");
    f->exit_initialization = SYMBOL(f, fmi2ExitInitializationModeTYPE, "fmi2ExitInitializationMode");
    f->terminate = SYMBOL(f, fmi2TerminateTYPE, "fmi2Terminate");
    f->do_step = SYMBOL(f, fmi2DoStepTYPE, "fmi2DoStep");
    f->get_real = SYMBOL(f, fmi2GetRealTYPE, "fmi2GetReal");
    f->set_real = SYMBOL(f, fmi2SetRealTYPE, "fmi2SetReal");
    f->set_integer = SYMBOL(f, fmi2SetIntegerTYPE, "fmi2SetInteger");
    f->set_boolean = SYMBOL(f, fmi2SetBooleanTYPE, "fmi2SetBoolean");
}

static int check(int status, const char *call, const Fmu *f, double t) {
    if (status <= fmi2Warning) return 0; /* fmi3OK and fmi3Warning are 0 and 1 as well */
    fprintf(stderr, "cs_host: %s%s of %s at t = %.17g returned status %d\n", f->fmi == 3 ? "fmi3" : "fmi2", call,
            f->model, t, status);
    return 1;
}

/* The calls of either FMI version, each checked (1: it failed, said on stderr). */
/* n variables, m values (FMI 2.0: m = n) */
static int get_reals(const Fmu *f, Instance c, const fmi2ValueReference *vr, size_t n, double *v, size_t m, double t) {
    if (f->fmi == 3) return check(f->get_float64(c, vr, n, v, m), "GetFloat64", f, t);
    return check(f->get_real(c, vr, n, v), "GetReal", f, t);
}

static int set_reals(const Fmu *f, Instance c, const fmi2ValueReference *vr, size_t n, const double *v, size_t m,
                     double t) {
    if (f->fmi == 3) return check(f->set_float64(c, vr, n, v, m), "SetFloat64", f, t);
    return check(f->set_real(c, vr, n, v), "SetReal", f, t);
}

static int do_step(const Fmu *f, Instance c, double t, double h) {
    if (f->fmi == 2) return check(f->do_step(c, t, h, fmi2True), "DoStep", f, t);
    fmi3Boolean event = false, terminate = false, early = false;
    fmi3Float64 reached = t;
    return check(f->do_step3(c, t, h, true, &event, &terminate, &early, &reached), "DoStep", f, t);
}

static int set_start(const Fmu *f, Instance c, const Start *s) {
    if (s->type == 'r') return set_reals(f, c, &s->vr, 1, &s->value, 1, 0.0);
    if (s->type == 'i') {
        int v = (int)s->value;
        if (f->fmi == 3) return check(f->set_int32(c, &s->vr, 1, &v, 1), "SetInt32", f, 0.0);
        return check(f->set_integer(c, &s->vr, 1, &v), "SetInteger", f, 0.0);
    }
    if (f->fmi == 3) {
        fmi3Boolean b = s->value != 0.0;
        return check(f->set_boolean3(c, &s->vr, 1, &b, 1), "SetBoolean", f, 0.0);
    }
    fmi2Boolean b = s->value != 0.0;
    return check(f->set_boolean(c, &s->vr, 1, &b), "SetBoolean", f, 0.0);
}

/* an instance of f in initialisation mode (FMI 2.0: set up for [0, stop]); NULL if that failed */
static Instance instantiate(const Fmu *f, double stop, int logging) {
    Instance c;
    int bad;
    if (f->fmi == 3) {
        c = f->instantiate3(f->name, f->guid, f->resources, false, logging, false, false, NULL, 0, (void *)f->name,
                            logger3, NULL);
        bad = c == NULL || check(f->enter_initialization3(c, false, 0.0, 0.0, true, stop), "EnterInitializationMode",
                                 f, 0.0);
    } else {
        c = f->instantiate(f->name, fmi2CoSimulation, f->guid, f->resources, &CALLBACKS, fmi2False, logging);
        bad = c == NULL || check(f->setup_experiment(c, fmi2False, 0.0, 0.0, fmi2True, stop), "SetupExperiment", f, 0) ||
              check(f->enter_initialization(c), "EnterInitializationMode", f, 0.0);
    }
    if (c == NULL) fprintf(stderr, "cs_host: the instantiation of %s failed\n", f->model);
    if (bad && c != NULL) (f->fmi == 3 ? f->free_instance3(c) : f->free_instance(c));
    return bad ? NULL : c;
}

static int exit_initialization(const Fmu *f, Instance c) {
    if (f->fmi == 3) return check(f->exit_initialization3(c), "ExitInitializationMode", f, 0.0);
    return check(f->exit_initialization(c), "ExitInitializationMode", f, 0.0);
}

static void finish(const Fmu *f, Instance c) { /* terminate and free */
    if (f->fmi == 3) {
        f->terminate3(c);
        f->free_instance3(c);
    } else {
        f->terminate(c);
        f->free_instance(c);
    }
}

static void free_instance(const Fmu *f, Instance c) { (f->fmi == 3 ? f->free_instance3(c) : f->free_instance(c)); }

/* instantiate every FMU, set its starts, initialise it; 0, or 1 with the instances made so far freed */
static int start_all(const Setup *s, Instance *c) {
    for (int i = 0; i < s->n_fmus; i++) {
        const Fmu *f = &s->fmus[i];
        c[i] = instantiate(f, s->stop, s->logging);
        int bad = c[i] == NULL;
        for (int k = 0; !bad && k < s->n_starts; k++)
            if (s->starts[k].i == i) bad = set_start(f, c[i], &s->starts[k]);
        bad = bad || exit_initialization(f, c[i]);
        if (bad) {
            for (int j = 0; j <= i; j++)
                if (c[j]) free_instance(&s->fmus[j], c[j]);
            return 1;
        }
    }
    return 0;
}

static void free_all(const Setup *s, Instance *c) {
    for (int i = 0; i < s->n_fmus; i++) finish(&s->fmus[i], c[i]);
}

/* the links grouped by (from, to) instance, in the order of their first link */
static void group_links(Setup *s) {
    for (int k = 0; k < s->n_links; k++) {
        const Link *l = &s->links[k];
        int g = 0;
        while (g < s->n_transfers && !(s->transfers[g].from == l->from && s->transfers[g].to == l->to)) g++;
        Transfer *x = &s->transfers[g];
        if (g == s->n_transfers) *x = (Transfer){.from = l->from, .to = l->to}, s->n_transfers++;
        if (x->n_out == 0 || x->out[x->n_out - 1] != l->out || l->n_out == 1) /* an array once for its links */
            x->out[x->n_out++] = l->out, x->values_out += l->n_out;
        if (x->n_in == 0 || x->in[x->n_in - 1] != l->in || l->n_in == 1)
            x->in[x->n_in++] = l->in, x->values_in += l->n_in;
    }
    for (int g = 0; g < s->n_transfers; g++)
        if (s->transfers[g].values_out != s->transfers[g].values_in) {
            fprintf(stderr, "cs_host: the connections from instance %d to %d take %d values and give %d\n",
                    s->transfers[g].from, s->transfers[g].to, s->transfers[g].values_out, s->transfers[g].values_in);
            exit(2);
        }
}

/* pass the outputs of instance `from` (every instance for -1) on to the inputs they feed */
static int pass_on(const Setup *s, Instance *c, int from, double t) {
    for (int k = 0; k < s->n_transfers; k++) {
        const Transfer *x = &s->transfers[k];
        if (from >= 0 && x->from != from) continue;
        double v[MAX_LINKS];
        if (get_reals(&s->fmus[x->from], c[x->from], x->out, (size_t)x->n_out, v, (size_t)x->values_out, t) ||
            set_reals(&s->fmus[x->to], c[x->to], x->in, (size_t)x->n_in, v, (size_t)x->values_in, t))
            return 1;
    }
    return 0;
}

static int record(const Setup *s, Instance *c, double t, FILE *out) {
    if (!out) return 0;
    double row[MAX_LINKS + 1] = {t};
    for (int k = 0; k < s->n_records; k++) {
        const Record *r = &s->records[k];
        if (get_reals(&s->fmus[r->i], c[r->i], &r->vr, 1, &row[k + 1], 1, t)) return 1;
    }
    fwrite(row, sizeof row[0], (size_t)s->n_records + 1, out);
    return 0;
}

/* one whole run: start, the initial outputs, the steps, free */
static int simulate(const Setup *s, const char *path) {
    Instance c[MAX_FMUS] = {0};
    FILE *out = path ? fopen(path, "wb") : NULL;
    if (path && !out) {
        fprintf(stderr, "cs_host: cannot write %s\n", path);
        return 1;
    }
    int bad = start_all(s, c);
    if (!bad) {
        long n = (long)(s->stop / s->step + 0.5);
        bad = pass_on(s, c, -1, 0.0) || record(s, c, 0.0, out);
        for (long k = 0; !bad && k < n; k++) {
            double t = (double)k * s->step;
            for (int i = 0; !bad && i < s->n_fmus; i++)
                bad = do_step(&s->fmus[i], c[i], t, s->step) || pass_on(s, c, i, t);
            bad = bad || record(s, c, (double)(k + 1) * s->step, out);
        }
        free_all(s, c);
    }
    if (out) fclose(out);
    return bad;
}

static int cycles(const Setup *s) {
    for (int n = 0; n < s->cycles; n++) {
        Instance c[MAX_FMUS] = {0};
        if (start_all(s, c)) return 1;
        int bad = 0;
        for (int i = 0; !bad && i < s->n_fmus; i++) bad = do_step(&s->fmus[i], c[i], 0.0, s->step);
        free_all(s, c);
        if (bad) return 1;
    }
    return 0;
}

static void *run_thread(void *arg) {
    Run *r = arg;
    r->status = simulate(r->setup, r->out);
    return NULL;
}

/* the runs, each on its own thread when asked (--threads, --stack), else here */
static int run_all(const Setup *s) {
    int n = s->threads > 0 ? s->threads : 1;
    Run runs[64];
    char names[64][4200];
    Thread ids[64];
    ThreadStart starts[64];
    for (int k = 0; k < n; k++) {
        runs[k].setup = s;
        runs[k].status = 0;
        if (s->out && s->threads > 0) snprintf(names[k], sizeof names[k], "%s.%d", s->out, k);
        runs[k].out = s->out ? (s->threads > 0 ? names[k] : s->out) : NULL;
        starts[k] = (ThreadStart){run_thread, &runs[k]};
    }
    if (s->threads == 0 && s->stack == 0) return simulate(s, runs[0].out);
    int bad = 0;
    for (int k = 0; k < n; k++)
        if (start_thread(&ids[k], &starts[k], s->stack)) {
            fprintf(stderr, "cs_host: cannot start thread %d (stack size %llu)\n", k, (unsigned long long)s->stack);
            return 2;
        }
    for (int k = 0; k < n; k++) {
        join_thread(ids[k]);
        bad |= runs[k].status;
    }
    return bad;
}

static void usage(const char *why) {
    fprintf(stderr, "cs_host: %s (see the comment at the top of cs_host.c)\n", why);
    exit(2);
}

static int index_of(const Setup *s, const char *text) {
    int i = atoi(text);
    if (i < 0 || i >= s->n_fmus) usage("instance index out of range");
    return i;
}

static void parse(Setup *s, int argc, char **argv) {
    int values = 0; /* of all connections */
    for (int k = 1; k < argc; k++) {
        const char *a = argv[k];
        int left = argc - k - 1;
        if ((!strcmp(a, "--fmu") || !strcmp(a, "--fmu3")) && left >= 4 && s->n_fmus < MAX_FMUS) {
            Fmu *f = &s->fmus[s->n_fmus++];
            f->fmi = a[5] == '3' ? 3 : 2;
            f->dir = argv[++k], f->model = argv[++k], f->guid = argv[++k], f->name = argv[++k];
        } else if (!strcmp(a, "--set") && left >= 4 && s->n_starts < MAX_LINKS) {
            Start *st = &s->starts[s->n_starts++];
            st->i = index_of(s, argv[++k]), st->type = argv[++k][0];
            st->vr = (fmi2ValueReference)strtoul(argv[++k], NULL, 10), st->value = strtod(argv[++k], NULL);
        } else if (!strcmp(a, "--connect") && left >= 4 && s->n_links < MAX_LINKS) {
            Link *l = &s->links[s->n_links++];
            l->from = index_of(s, argv[++k]), l->out = (fmi2ValueReference)strtoul(argv[++k], NULL, 10);
            l->to = index_of(s, argv[++k]), l->in = (fmi2ValueReference)strtoul(argv[++k], NULL, 10);
            l->n_out = l->n_in = 1;
            if (k + 2 < argc && argv[k + 1][0] != '-') l->n_out = atoi(argv[++k]), l->n_in = atoi(argv[++k]);
            values += l->n_out > l->n_in ? l->n_out : l->n_in;
            if (l->n_out < 1 || l->n_in < 1 || values > MAX_LINKS) usage("connections of 1 .. 128 values in all");
        } else if (!strcmp(a, "--record") && left >= 2 && s->n_records < MAX_LINKS) {
            Record *r = &s->records[s->n_records++];
            r->i = index_of(s, argv[++k]), r->vr = (fmi2ValueReference)strtoul(argv[++k], NULL, 10);
        } else if (!strcmp(a, "--step") && left >= 1) s->step = strtod(argv[++k], NULL);
        else if (!strcmp(a, "--stop") && left >= 1) s->stop = strtod(argv[++k], NULL);
        else if (!strcmp(a, "--out") && left >= 1) s->out = argv[++k];
        else if (!strcmp(a, "--threads") && left >= 1) s->threads = atoi(argv[++k]);
        else if (!strcmp(a, "--stack") && left >= 1) s->stack = (size_t)strtoul(argv[++k], NULL, 10);
        else if (!strcmp(a, "--cycles") && left >= 1) s->cycles = atoi(argv[++k]);
        else if (!strcmp(a, "--reopen")) s->reopen = 1;
        else if (!strcmp(a, "--logging")) s->logging = 1;
        else usage(a);
    }
    if (s->n_fmus == 0 || !(s->step > 0.0) || !(s->stop >= s->step) || s->threads < 0 || s->threads > 64)
        usage("needs --fmu, a step > 0, a stop >= step and at most 64 threads");
}

int main(int argc, char **argv) {
    static Setup s; /* big; main's own, not shared between runs */
    s.step = 1e-3, s.stop = 1.0;
    parse(&s, argc, argv);
    group_links(&s);
    for (int i = 0; i < s.n_fmus; i++) load(&s.fmus[i]);
    if (s.cycles && cycles(&s)) return 1;
    int status = run_all(&s);
    for (int i = 0; i < s.n_fmus; i++) close_library(s.fmus[i].lib);
    if (s.reopen && !status) { /* the binaries closed above, opened again for one more run */
        static char reopened[4200];
        if (s.out) snprintf(reopened, sizeof reopened, "%s.reopened", s.out);
        for (int i = 0; i < s.n_fmus; i++) load(&s.fmus[i]);
        status = simulate(&s, s.out ? reopened : NULL);
        for (int i = 0; i < s.n_fmus; i++) close_library(s.fmus[i].lib);
    }
    return status;
}
