/* me_host: N lives of one FMI 2.0 Model Exchange instance, for valgrind.
 *
 * Usage: me_host BINARY GUID N
 * Each life: fmi2Instantiate (fmi2ModelExchange), setupExperiment, enter and exit initialisation,
 * the event iteration, then 200 forward Euler steps of 1 ms (getDerivatives, setTime,
 * setContinuousStates, getEventIndicators, completedIntegratorStep, getReal of every output and of
 * the derivatives and indicators), a new held command and an event every 10 steps, an FMU state
 * taken, serialised, deserialised and restored after step 100, then one refused call (a wrong
 * number of states), terminate, freeInstance. Prints "lives N messages M" (M: messages logged) and
 * exits 0 when every call answered as expected, 1 otherwise (the call on stderr), 2 on a usage or
 * load error.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h" /* the FMI standard's (fmu/native/vendor/fmi/) */

#define N_STATES 13
#define N_INDICATORS 2
#define N_VARIABLES 61 /* value references 0..60 (Real ones read; the others answer an error, not read) */

static long messages;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env, (void)name, (void)status, (void)category, (void)message;
    messages++;
}

#define LOAD(lib, name) ((name##TYPE *)load(lib, #name))
static void *load(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (p == NULL) {
        fprintf(stderr, "no %s\n", name);
        exit(2);
    }
    return p;
}

#define CHECK(call)                                                                                                \
    do {                                                                                                            \
        if ((call) != fmi2OK) {                                                                                     \
            fprintf(stderr, "failed: %s\n", #call);                                                                 \
            return 1;                                                                                               \
        }                                                                                                           \
    } while (0)

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2NewDiscreteStatesTYPE *new_states;
    fmi2EnterEventModeTYPE *enter_event;
    fmi2EnterContinuousTimeModeTYPE *enter_continuous;
    fmi2CompletedIntegratorStepTYPE *completed;
    fmi2SetTimeTYPE *set_time;
    fmi2SetContinuousStatesTYPE *set_states;
    fmi2GetContinuousStatesTYPE *get_states;
    fmi2GetDerivativesTYPE *get_derivatives;
    fmi2GetEventIndicatorsTYPE *get_indicators;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2TerminateTYPE *terminate;
} Api;

/* An event with the command u held from now on. */
static int event(const Api *f, fmi2Component c, const double u[3]) {
    const fmi2ValueReference inputs[3] = {17, 18, 19};
    fmi2EventInfo info;
    CHECK(f->enter_event(c));
    CHECK(f->set_real(c, inputs, 3, u));
    CHECK(f->new_states(c, &info));
    if (info.terminateSimulation) {
        fprintf(stderr, "the plant ended the simulation\n");
        return 1;
    }
    CHECK(f->enter_continuous(c));
    return 0;
}

/* Its FMU state through bytes and back. */
static int round_trip(const Api *f, fmi2Component c) {
    fmi2FMUstate state = NULL, copy = NULL;
    size_t size = 0;
    CHECK(f->get_state(c, &state));
    CHECK(f->state_size(c, state, &size));
    fmi2Byte *bytes = malloc(size);
    if (bytes == NULL)
        return 1;
    int bad = f->serialize(c, state, bytes, size) != fmi2OK || f->deserialize(c, bytes, size, &copy) != fmi2OK ||
              f->set_state(c, copy) != fmi2OK;
    free(bytes);
    CHECK(f->free_state(c, &copy));
    CHECK(f->free_state(c, &state));
    return bad;
}

static int life(const Api *f, const char *guid) {
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = f->instantiate("me", fmi2ModelExchange, guid, "", &callbacks, fmi2False, fmi2True);
    if (c == NULL)
        return 1;
    fmi2EventInfo info;
    double x[N_STATES], dx[N_STATES], z[N_INDICATORS], values[N_VARIABLES];
    fmi2ValueReference reals[40];
    size_t n_reals = 0;
    for (fmi2ValueReference vr = 20; vr < N_VARIABLES; vr++)
        if (vr != 30) /* on_board, a Boolean */
            reals[n_reals++] = vr;
    CHECK(f->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(f->enter(c));
    CHECK(f->exit_init(c));
    CHECK(f->new_states(c, &info));
    CHECK(f->enter_continuous(c));
    for (int k = 0; k < 200; k++) {
        double t = 1e-3 * k, u[3] = {-2.0 + 1e-3 * k, 1.4, -3.9 + 2e-3 * k};
        if (k % 10 == 0 && event(f, c, u))
            return 1;
        if (k == 100 && round_trip(f, c))
            return 1;
        CHECK(f->get_states(c, x, N_STATES));
        CHECK(f->get_derivatives(c, dx, N_STATES));
        for (int i = 0; i < N_STATES; i++)
            x[i] += 1e-3 * dx[i];
        CHECK(f->set_time(c, t + 1e-3));
        CHECK(f->set_states(c, x, N_STATES));
        CHECK(f->get_indicators(c, z, N_INDICATORS));
        fmi2Boolean step_event = fmi2False, stop = fmi2False;
        CHECK(f->completed(c, fmi2True, &step_event, &stop));
        CHECK(f->get_real(c, reals, n_reals, values));
    }
    if (f->get_states(c, x, N_STATES - 1) != fmi2Error) /* a wrong number of states: refused */
        return 1;
    CHECK(f->terminate(c));
    f->free_instance(c);
    return 0;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: me_host BINARY GUID N\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    const Api f = {
        LOAD(lib, fmi2Instantiate),         LOAD(lib, fmi2FreeInstance),         LOAD(lib, fmi2SetupExperiment),
        LOAD(lib, fmi2EnterInitializationMode), LOAD(lib, fmi2ExitInitializationMode),
        LOAD(lib, fmi2NewDiscreteStates),   LOAD(lib, fmi2EnterEventMode),       LOAD(lib, fmi2EnterContinuousTimeMode),
        LOAD(lib, fmi2CompletedIntegratorStep), LOAD(lib, fmi2SetTime),          LOAD(lib, fmi2SetContinuousStates),
        LOAD(lib, fmi2GetContinuousStates), LOAD(lib, fmi2GetDerivatives),       LOAD(lib, fmi2GetEventIndicators),
        LOAD(lib, fmi2GetReal),             LOAD(lib, fmi2SetReal),              LOAD(lib, fmi2GetFMUstate),
        LOAD(lib, fmi2SetFMUstate),         LOAD(lib, fmi2FreeFMUstate),         LOAD(lib, fmi2SerializedFMUstateSize),
        LOAD(lib, fmi2SerializeFMUstate),   LOAD(lib, fmi2DeSerializeFMUstate),  LOAD(lib, fmi2Terminate),
    };
    int n = atoi(argv[3]);
    for (int i = 0; i < n; i++)
        if (life(&f, argv[2])) {
            fprintf(stderr, "life %d failed\n", i);
            return 1;
        }
    printf("lives %d messages %ld\n", n, messages);
    dlclose(lib);
    return 0;
}
