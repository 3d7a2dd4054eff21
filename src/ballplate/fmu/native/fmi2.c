/* The FMI 2.0 binary of a ballplate FMU (binaries/linux64/MODEL.so): every fmi2 function of a
 * co-simulation FMU, forwarded to pythonfmu's wrapper once pyhost has given the process a Python
 * and loaded the wrapper (in fmi2Instantiate, whose failure is logged through the host's logger). */
#include "pyhost.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

/* The FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h of the standard), as used here. */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

/* X(return type, name, parameters, arguments): every function forwarded with a component. */
#define FMI2_FORWARDED(X)                                                                                         \
    X(fmi2Status, fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]), \
      (c, on, n, categories))                                                                                     \
    X(fmi2Status, fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,       \
      fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop), (c, tolerance_defined, tolerance, start,          \
      stop_defined, stop))                                                                                        \
    X(fmi2Status, fmi2EnterInitializationMode, (fmi2Component c), (c))                                            \
    X(fmi2Status, fmi2ExitInitializationMode, (fmi2Component c), (c))                                             \
    X(fmi2Status, fmi2Terminate, (fmi2Component c), (c))                                                          \
    X(fmi2Status, fmi2Reset, (fmi2Component c), (c))                                                              \
    X(fmi2Status, fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]),          \
      (c, vr, n, v))                                                                                              \
    X(fmi2Status, fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),    \
      (c, vr, n, v))                                                                                              \
    X(fmi2Status, fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),    \
      (c, vr, n, v))                                                                                              \
    X(fmi2Status, fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),      \
      (c, vr, n, v))                                                                                              \
    X(fmi2Status, fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),    \
      (c, vr, n, v))                                                                                              \
    X(fmi2Status, fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n,                      \
      const fmi2Integer v[]), (c, vr, n, v))                                                                      \
    X(fmi2Status, fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n,                      \
      const fmi2Boolean v[]), (c, vr, n, v))                                                                      \
    X(fmi2Status, fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]), \
      (c, vr, n, v))                                                                                              \
    X(fmi2Status, fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state))                           \
    X(fmi2Status, fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), (c, state))                            \
    X(fmi2Status, fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state))                          \
    X(fmi2Status, fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size),               \
      (c, state, size))                                                                                           \
    X(fmi2Status, fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),    \
      (c, state, bytes, size))                                                                                    \
    X(fmi2Status, fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size,                 \
      fmi2FMUstate *state), (c, bytes, size, state))                                                              \
    X(fmi2Status, fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference unknown[], size_t nu,  \
      const fmi2ValueReference known[], size_t nk, const fmi2Real dv_known[], fmi2Real dv_unknown[]),             \
      (c, unknown, nu, known, nk, dv_known, dv_unknown))                                                          \
    X(fmi2Status, fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,         \
      const fmi2Integer order[], const fmi2Real value[]), (c, vr, n, order, value))                               \
    X(fmi2Status, fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,        \
      const fmi2Integer order[], fmi2Real value[]), (c, vr, n, order, value))                                     \
    X(fmi2Status, fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior_state),             \
      (c, t, h, no_prior_state))                                                                                  \
    X(fmi2Status, fmi2CancelStep, (fmi2Component c), (c))                                                         \
    X(fmi2Status, fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *value), (c, s, value))    \
    X(fmi2Status, fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real *value), (c, s, value))  \
    X(fmi2Status, fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *value),           \
      (c, s, value))                                                                                              \
    X(fmi2Status, fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value),           \
      (c, s, value))                                                                                              \
    X(fmi2Status, fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *value), (c, s, value))

/* The wrapper's functions, set once by resolve_wrapper. */
static struct {
#define SLOT(type, name, params, args) type(*name) params;
    FMI2_FORWARDED(SLOT)
#undef SLOT
    fmi2Component (*fmi2Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                     fmi2Boolean, fmi2Boolean);
    void (*fmi2FreeInstance)(fmi2Component);
} wrapped;

/* Where a message of pyhost goes: the host's logger of the instance being created. */
typedef struct {
    const fmi2CallbackFunctions *functions;
    fmi2String instance;
    fmi2Boolean logging_on;
} logger_t;

static void report(void *context, int level, const char *message)
{
    const logger_t *log = context;
    if (!log->functions || !log->functions->logger || (level == PYHOST_INFO && !log->logging_on)) return;
    char escaped[16384]; /* the message is a format string for the logger: % as %% */
    size_t j = 0;
    for (size_t i = 0; message[i] && j + 2 < sizeof escaped; i++) {
        if (message[i] == '%') escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    static const fmi2Status status[] = {fmi2OK, fmi2Warning, fmi2Error};
    static const char *const category[] = {"logAll", "logStatusWarning", "logStatusError"};
    log->functions->logger(log->functions->componentEnvironment, log->instance ? log->instance : "", status[level],
                           category[level], escaped);
}

/* Look up every function in the wrapper; 0 if all are there, else -1 after reporting the missing. */
static int resolve_wrapper(void *lib, logger_t *log)
{
    char missing[2048] = "";
    size_t used = 0;
#define LOOKUP(type, name, params, args)                                                                  \
    if (!(wrapped.name = (__typeof__(wrapped.name))dlsym(lib, #name)))                                    \
        used += (size_t)snprintf(missing + used, used < sizeof missing ? sizeof missing - used : 0, " %s", #name);
    FMI2_FORWARDED(LOOKUP)
    LOOKUP(, fmi2Instantiate, , )
    LOOKUP(, fmi2FreeInstance, , )
#undef LOOKUP
    if (!missing[0]) return 0;
    char message[4096];
    snprintf(message, sizeof message, "ballplate: pythonfmu's wrapper lacks the FMI functions%s", missing);
    report(log, PYHOST_ERROR, message);
    return -1;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instance, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging_on)
{
    static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
    static int resolved = 0;
    logger_t log = {functions, instance, logging_on};
    void *lib = pyhost_wrapper(report, &log);
    if (!lib) return NULL;
    pthread_mutex_lock(&lock);
    if (!resolved) resolved = resolve_wrapper(lib, &log) == 0;
    int ready = resolved;
    pthread_mutex_unlock(&lock);
    if (!ready) return NULL;
    report(&log, PYHOST_INFO, pyhost_choice());
    return wrapped.fmi2Instantiate(instance, type, guid, resources, functions, visible, logging_on);
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (c && wrapped.fmi2FreeInstance) wrapped.fmi2FreeInstance(c);
}

/* Every other function: forwarded; fmi2Error if there is no instance (none could be created). */
#define FORWARD(type, name, params, args) \
    EXPORT type name params { return wrapped.name ? wrapped.name args : fmi2Error; }
FMI2_FORWARDED(FORWARD)
#undef FORWARD
