/* cycles_host: N instantiate/free cycles of one FMI 2.0 co-simulation FMU, for valgrind.
 *
 * Usage: cycles_host BINARY GUID N [rVR=VALUE | iVR=VALUE ...]
 * Each cycle: fmi2Instantiate, setupExperiment, enterInitializationMode, the start values given
 * (Real or Integer, by value reference: parameters and inputs), exitInitializationMode, 10 steps of
 * 1 ms, getFMUstate, serialize, deserialize into a second state, setFMUstate of it, both states
 * freed, 2 more steps, terminate, reset, one more initialisation and step, freeInstance; besides,
 * every cycle one fmi2Instantiate with a wrong GUID, which must fail (NULL). The host's
 * allocateMemory and freeMemory (calloc and free) count their calls: an FMU whose model description
 * says canNotUseMemoryManagementFunctions makes none. Prints "cycles N messages M allocated A freed
 * F" (M: messages the FMU logged; A, F: its calls of allocateMemory and of freeMemory with a block)
 * and exits 0 when every call answered as expected (fmi2OK), 1 otherwise (the call on stderr), 2 on
 * a usage or load error.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h" /* the FMI standard's (fmu/native/vendor/fmi/) */

#define MAX_STARTS 64

typedef struct {
    char type; /* 'r' or 'i' */
    fmi2ValueReference vr;
    double value;
} Start;

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} Api;

static long messages, allocated, freed;

static void *allocate(size_t n, size_t size) {
    allocated++;
    return calloc(n, size);
}

static void release(void *p) {
    if (p != NULL)
        freed++;
    free(p);
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env, (void)name, (void)status, (void)category, (void)message;
    messages++;
}

static void *symbol(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (p == NULL) {
        fprintf(stderr, "cycles_host: no %s in the binary\n", name);
        exit(2);
    }
    return p;
}

#define CHECK(call)                                                                                                 \
    do {                                                                                                            \
        fmi2Status status_ = (call);                                                                                \
        if (status_ != fmi2OK) {                                                                                    \
            fprintf(stderr, "cycles_host: cycle %d: %s returned %d\n", cycle, #call, (int)status_);                 \
            return 1;                                                                                               \
        }                                                                                                           \
    } while (0)

static int initialise(const Api *api, fmi2Component c, const Start *starts, int n_starts, int cycle) {
    CHECK(api->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(api->enter(c));
    for (int i = 0; i < n_starts; i++) {
        if (starts[i].type == 'r') {
            CHECK(api->set_real(c, &starts[i].vr, 1, &starts[i].value));
        } else {
            fmi2Integer v = (fmi2Integer)starts[i].value;
            CHECK(api->set_integer(c, &starts[i].vr, 1, &v));
        }
    }
    CHECK(api->exit_init(c));
    return 0;
}

static int steps(const Api *api, fmi2Component c, double *t, int n, int cycle) {
    for (int k = 0; k < n; k++, *t += 1e-3)
        CHECK(api->do_step(c, *t, 1e-3, fmi2True));
    return 0;
}

static int states(const Api *api, fmi2Component c, int cycle) {
    fmi2FMUstate state = NULL, copy = NULL;
    size_t size = 0;
    CHECK(api->get_state(c, &state));
    CHECK(api->state_size(c, state, &size));
    fmi2Byte *bytes = malloc(size);
    if (bytes == NULL)
        return 1;
    fmi2Status ok = api->serialize(c, state, bytes, size);
    if (ok == fmi2OK)
        ok = api->deserialize(c, bytes, size, &copy);
    free(bytes);
    CHECK(ok);
    CHECK(api->set_state(c, copy));
    CHECK(api->free_state(c, &copy));
    CHECK(api->free_state(c, &state));
    return 0;
}

/* terminate, reset, and one more initialisation and step from t = 0 */
static int restart(const Api *api, fmi2Component c, const Start *starts, int n_starts, int cycle) {
    double t = 0.0;
    CHECK(api->terminate(c));
    CHECK(api->reset(c));
    return initialise(api, c, starts, n_starts, cycle) || steps(api, c, &t, 1, cycle);
}

static int cycle_once(const Api *api, const char *guid, const Start *starts, int n_starts, int cycle) {
    const fmi2CallbackFunctions callbacks = {logger, allocate, release, NULL, NULL};
    if (api->instantiate("wrong", fmi2CoSimulation, "not-the-guid", "", &callbacks, fmi2False, fmi2True) != NULL) {
        fprintf(stderr, "cycles_host: cycle %d: an instance with a wrong GUID\n", cycle);
        return 1;
    }
    fmi2Component c = api->instantiate("cycle", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2True);
    if (c == NULL) {
        fprintf(stderr, "cycles_host: cycle %d: fmi2Instantiate failed\n", cycle);
        return 1;
    }
    double t = 0.0;
    int failed = initialise(api, c, starts, n_starts, cycle) || steps(api, c, &t, 10, cycle) ||
                 states(api, c, cycle) || steps(api, c, &t, 2, cycle);
    if (!failed)
        failed = restart(api, c, starts, n_starts, cycle);
    api->free_instance(c);
    return failed;
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: cycles_host BINARY GUID N [rVR=VALUE | iVR=VALUE ...]\n");
        return 2;
    }
    Start starts[MAX_STARTS];
    int n_starts = 0;
    for (int i = 4; i < argc && n_starts < MAX_STARTS; i++) {
        unsigned vr;
        double value;
        if ((argv[i][0] != 'r' && argv[i][0] != 'i') || sscanf(argv[i] + 1, "%u=%lf", &vr, &value) != 2) {
            fprintf(stderr, "cycles_host: not a start value: %s\n", argv[i]);
            return 2;
        }
        starts[n_starts++] = (Start){argv[i][0], (fmi2ValueReference)vr, value};
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "cycles_host: %s\n", dlerror());
        return 2;
    }
    Api api = {
        symbol(lib, "fmi2Instantiate"),    symbol(lib, "fmi2FreeInstance"),
        symbol(lib, "fmi2SetupExperiment"), symbol(lib, "fmi2EnterInitializationMode"),
        symbol(lib, "fmi2ExitInitializationMode"), symbol(lib, "fmi2DoStep"),
        symbol(lib, "fmi2Terminate"),      symbol(lib, "fmi2Reset"),
        symbol(lib, "fmi2SetReal"),        symbol(lib, "fmi2SetInteger"),
        symbol(lib, "fmi2GetFMUstate"),    symbol(lib, "fmi2SetFMUstate"),
        symbol(lib, "fmi2FreeFMUstate"),   symbol(lib, "fmi2SerializedFMUstateSize"),
        symbol(lib, "fmi2SerializeFMUstate"), symbol(lib, "fmi2DeSerializeFMUstate"),
    };
    int n = atoi(argv[3]), failed = 0;
    for (int cycle = 0; cycle < n && !failed; cycle++)
        failed = cycle_once(&api, argv[2], starts, n_starts, cycle);
    dlclose(lib);
    printf("cycles %d messages %ld allocated %ld freed %ld\n", failed ? -1 : n, messages, allocated, freed);
    return failed ? 1 : 0;
}
