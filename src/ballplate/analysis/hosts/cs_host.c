/* cs_host: a plain C co-simulation master for FMI 2.0 co-simulation FMUs, generic over FMUs.
 *
 * It couples extracted FMUs as our Python master does (cosim/master.py): setupExperiment, start
 * values, exitInitialization, the initial outputs passed on, then at t = start + k h each instance
 * in the given order steps and passes its outputs on at once (Gauss-Seidel). It is what the tests
 * and `ballplate bench` run the FMUs in where no Python may be: inside a Debian 11 root, under
 * valgrind or callgrind, on a thread with a small stack, in 8 threads at once.
 *
 * Usage (value references and types are resolved from the model descriptions by hosts/__init__.py):
 *   cs_host [--step H] [--stop T] [--out FILE] [--threads N] [--stack BYTES] [--cycles N]
 *           --fmu DIR MODEL GUID NAME ...       extracted FMU, its model identifier, GUID, instance name
 *           --set I r|i|b VR VALUE ...          a start value of instance I (its index, from 0)
 *           --connect I VR J VR ...             Real output VR of I to Real input VR of J
 *           --record I VR ...                   a Real variable written to FILE at every point
 * FILE gets one row per communication point: t and the recorded values, as doubles in the machine's
 * byte order (the exact bits); with --threads N, FILE.0 ... FILE.N-1, one whole run per thread, each with its own
 * instances. --stack runs each run on a thread with that stack size. --cycles N first instantiates,
 * initialises, steps once and frees every instance N times (for valgrind). Exit status: 0 when every
 * call returned OK or Warning, 1 when a call failed (the call, the time and the status on stderr, the
 * FMU's own log before it), 2 on a usage or load error.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h" /* the FMI standard's (fmu/native/vendor/fmi/) */

/* What differs between the systems: loading a library (dlopen or LoadLibrary), the binaries'
 * folder and suffix, the resource URI of a folder, and threads (POSIX or Windows). */
#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
#define BINARY "%s/binaries/win64/%s.dll"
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
#define BINARY "%s/binaries/linux64/%s.so"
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
    const char *dir, *model, *guid, *name; /* name: the instance's */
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
} Fmu;

typedef struct { int i; char type; fmi2ValueReference vr; double value; } Start;
typedef struct { int from; fmi2ValueReference out; int to; fmi2ValueReference in; } Link;
typedef struct { int i; fmi2ValueReference vr; } Record;
typedef struct { /* the links from one instance to another, passed on in one get and one set */
    int from, to, n;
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

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

static void *symbol(Library lib, const char *model, const char *name) {
    void *f = library_symbol(lib, name);
    if (!f) {
        fprintf(stderr, "cs_host: %s has no symbol %s\n", model, name);
        exit(2);
    }
    return f;
}

static void load(Fmu *f) {
    char path[4200];
    snprintf(path, sizeof path, BINARY, f->dir, f->model);
    f->lib = open_library(path);
    if (!f->lib) {
        fprintf(stderr, "cs_host: cannot load %s: %s\n", path, library_error());
        exit(2);
    }
    /* file:///C:/dir/resources on Windows (a drive letter after the third slash), file:///dir/... else */
    snprintf(f->resources, sizeof f->resources, "file://%s%s/resources", f->dir[0] == '/' ? "" : "/", f->dir);
    for (char *c = f->resources; *c; c++)
        if (*c == '\\') *c = '/';
    f->instantiate = (fmi2InstantiateTYPE *)symbol(f->lib, f->model, "fmi2Instantiate");
    f->free_instance = (fmi2FreeInstanceTYPE *)symbol(f->lib, f->model, "fmi2FreeInstance");
    f->setup_experiment = (fmi2SetupExperimentTYPE *)symbol(f->lib, f->model, "fmi2SetupExperiment");
    f->enter_initialization =
        (fmi2EnterInitializationModeTYPE *)symbol(f->lib, f->model, "fmi2EnterInitializationMode");
    f->exit_initialization = (fmi2ExitInitializationModeTYPE *)symbol(f->lib, f->model, "fmi2ExitInitializationMode");
    f->terminate = (fmi2TerminateTYPE *)symbol(f->lib, f->model, "fmi2Terminate");
    f->do_step = (fmi2DoStepTYPE *)symbol(f->lib, f->model, "fmi2DoStep");
    f->get_real = (fmi2GetRealTYPE *)symbol(f->lib, f->model, "fmi2GetReal");
    f->set_real = (fmi2SetRealTYPE *)symbol(f->lib, f->model, "fmi2SetReal");
    f->set_integer = (fmi2SetIntegerTYPE *)symbol(f->lib, f->model, "fmi2SetInteger");
    f->set_boolean = (fmi2SetBooleanTYPE *)symbol(f->lib, f->model, "fmi2SetBoolean");
}

static int check(fmi2Status status, const char *call, const Fmu *f, double t) {
    if (status <= fmi2Warning) return 0;
    fprintf(stderr, "cs_host: %s of %s at t = %.17g returned status %d\n", call, f->model, t, (int)status);
    return 1;
}

static int set_start(const Fmu *f, fmi2Component c, const Start *s) {
    if (s->type == 'r') return check(f->set_real(c, &s->vr, 1, &s->value), "fmi2SetReal", f, 0.0);
    if (s->type == 'i') {
        fmi2Integer v = (fmi2Integer)s->value;
        return check(f->set_integer(c, &s->vr, 1, &v), "fmi2SetInteger", f, 0.0);
    }
    fmi2Boolean b = s->value != 0.0;
    return check(f->set_boolean(c, &s->vr, 1, &b), "fmi2SetBoolean", f, 0.0);
}

/* instantiate every FMU, set its starts, initialise it; 0, or 1 with the instances made so far freed */
static int start_all(const Setup *s, fmi2Component *c) {
    for (int i = 0; i < s->n_fmus; i++) {
        const Fmu *f = &s->fmus[i];
        c[i] = f->instantiate(f->name, fmi2CoSimulation, f->guid, f->resources, &CALLBACKS, fmi2False, fmi2False);
        int bad = c[i] == NULL;
        if (bad) fprintf(stderr, "cs_host: fmi2Instantiate of %s failed\n", f->model);
        bad = bad || check(f->setup_experiment(c[i], fmi2False, 0.0, 0.0, fmi2True, s->stop), "setupExperiment", f, 0);
        bad = bad || check(f->enter_initialization(c[i]), "fmi2EnterInitializationMode", f, 0.0);
        for (int k = 0; !bad && k < s->n_starts; k++)
            if (s->starts[k].i == i) bad = set_start(f, c[i], &s->starts[k]);
        bad = bad || check(f->exit_initialization(c[i]), "fmi2ExitInitializationMode", f, 0.0);
        if (bad) {
            for (int j = 0; j <= i; j++)
                if (c[j]) s->fmus[j].free_instance(c[j]);
            return 1;
        }
    }
    return 0;
}

static void free_all(const Setup *s, fmi2Component *c) {
    for (int i = 0; i < s->n_fmus; i++) {
        s->fmus[i].terminate(c[i]);
        s->fmus[i].free_instance(c[i]);
    }
}

/* the links grouped by (from, to) instance, in the order of their first link */
static void group_links(Setup *s) {
    for (int k = 0; k < s->n_links; k++) {
        const Link *l = &s->links[k];
        int g = 0;
        while (g < s->n_transfers && !(s->transfers[g].from == l->from && s->transfers[g].to == l->to)) g++;
        Transfer *x = &s->transfers[g];
        if (g == s->n_transfers) x->from = l->from, x->to = l->to, x->n = 0, s->n_transfers++;
        x->out[x->n] = l->out, x->in[x->n] = l->in, x->n++;
    }
}

/* pass the outputs of instance `from` (every instance for -1) on to the inputs they feed */
static int pass_on(const Setup *s, fmi2Component *c, int from, double t) {
    for (int k = 0; k < s->n_transfers; k++) {
        const Transfer *x = &s->transfers[k];
        if (from >= 0 && x->from != from) continue;
        double v[MAX_LINKS];
        if (check(s->fmus[x->from].get_real(c[x->from], x->out, (size_t)x->n, v), "fmi2GetReal", &s->fmus[x->from],
                  t) ||
            check(s->fmus[x->to].set_real(c[x->to], x->in, (size_t)x->n, v), "fmi2SetReal", &s->fmus[x->to], t))
            return 1;
    }
    return 0;
}

static int record(const Setup *s, fmi2Component *c, double t, FILE *out) {
    if (!out) return 0;
    double row[MAX_LINKS + 1] = {t};
    for (int k = 0; k < s->n_records; k++) {
        const Record *r = &s->records[k];
        if (check(s->fmus[r->i].get_real(c[r->i], &r->vr, 1, &row[k + 1]), "fmi2GetReal", &s->fmus[r->i], t))
            return 1;
    }
    fwrite(row, sizeof row[0], (size_t)s->n_records + 1, out);
    return 0;
}

/* one whole run: start, the initial outputs, the steps, free */
static int simulate(const Setup *s, const char *path) {
    fmi2Component c[MAX_FMUS] = {0};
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
                bad = check(s->fmus[i].do_step(c[i], t, s->step, fmi2True), "fmi2DoStep", &s->fmus[i], t) ||
                      pass_on(s, c, i, t);
            bad = bad || record(s, c, (double)(k + 1) * s->step, out);
        }
        free_all(s, c);
    }
    if (out) fclose(out);
    return bad;
}

static int cycles(const Setup *s) {
    for (int n = 0; n < s->cycles; n++) {
        fmi2Component c[MAX_FMUS] = {0};
        if (start_all(s, c)) return 1;
        int bad = 0;
        for (int i = 0; !bad && i < s->n_fmus; i++)
            bad = check(s->fmus[i].do_step(c[i], 0.0, s->step, fmi2True), "fmi2DoStep", &s->fmus[i], 0.0);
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
    for (int k = 1; k < argc; k++) {
        const char *a = argv[k];
        int left = argc - k - 1;
        if (!strcmp(a, "--fmu") && left >= 4 && s->n_fmus < MAX_FMUS) {
            Fmu *f = &s->fmus[s->n_fmus++];
            f->dir = argv[++k], f->model = argv[++k], f->guid = argv[++k], f->name = argv[++k];
        } else if (!strcmp(a, "--set") && left >= 4 && s->n_starts < MAX_LINKS) {
            Start *st = &s->starts[s->n_starts++];
            st->i = index_of(s, argv[++k]), st->type = argv[++k][0];
            st->vr = (fmi2ValueReference)strtoul(argv[++k], NULL, 10), st->value = strtod(argv[++k], NULL);
        } else if (!strcmp(a, "--connect") && left >= 4 && s->n_links < MAX_LINKS) {
            Link *l = &s->links[s->n_links++];
            l->from = index_of(s, argv[++k]), l->out = (fmi2ValueReference)strtoul(argv[++k], NULL, 10);
            l->to = index_of(s, argv[++k]), l->in = (fmi2ValueReference)strtoul(argv[++k], NULL, 10);
        } else if (!strcmp(a, "--record") && left >= 2 && s->n_records < MAX_LINKS) {
            Record *r = &s->records[s->n_records++];
            r->i = index_of(s, argv[++k]), r->vr = (fmi2ValueReference)strtoul(argv[++k], NULL, 10);
        } else if (!strcmp(a, "--step") && left >= 1) s->step = strtod(argv[++k], NULL);
        else if (!strcmp(a, "--stop") && left >= 1) s->stop = strtod(argv[++k], NULL);
        else if (!strcmp(a, "--out") && left >= 1) s->out = argv[++k];
        else if (!strcmp(a, "--threads") && left >= 1) s->threads = atoi(argv[++k]);
        else if (!strcmp(a, "--stack") && left >= 1) s->stack = (size_t)strtoul(argv[++k], NULL, 10);
        else if (!strcmp(a, "--cycles") && left >= 1) s->cycles = atoi(argv[++k]);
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
    return status;
}
