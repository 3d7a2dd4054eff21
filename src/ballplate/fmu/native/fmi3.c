/* The FMI 3.0 binary of a ballplate FMU (binaries/x86_64-linux/MODEL.so): every fmi3 function, for
 * a co-simulation FMU. Those pythonfmu3's wrapper implements are forwarded to it once pyhost has
 * given the process a Python and loaded the wrapper (in fmi3InstantiateCoSimulation). The others
 * the wrapper would answer with a C++ exception thrown across the C interface, which aborts the host
 * (fmi3GetFloat32, clocks, binaries, dependencies, ...), and those of Model Exchange and Scheduled
 * Execution, are answered here: fmi3Error and one message through the instance's logger. */

/* The standard's declarations of every function defined here, exported (FMI3_Export) and not
 * prefixed (FMI3_FUNCTION_PREFIX unset, as in any binary FMU): the compiler checks each definition
 * against them. */
#include "vendor/fmi/fmi3Functions.h"
#include "fmi3_unsupported.h"
#include "wrapper.h"

#include <pthread.h>
#include <stddef.h>
#include <stdlib.h>

/* X(name, parameters, arguments): forwarded to the wrapper, with the instance first. */
#define FMI3_FORWARDED(X)                                                                                          \
    X(fmi3SetDebugLogging, (fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String categories[]),              \
      (c, on, n, categories))                                                                                      \
    X(fmi3EnterInitializationMode, (fmi3Instance c, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,          \
      fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop), (c, tolerance_defined, tolerance, start,     \
      stop_defined, stop))                                                                                         \
    X(fmi3ExitInitializationMode, (fmi3Instance c), (c))                                                           \
    X(fmi3EnterStepMode, (fmi3Instance c), (c))                                                                    \
    X(fmi3EnterConfigurationMode, (fmi3Instance c), (c))                                                           \
    X(fmi3ExitConfigurationMode, (fmi3Instance c), (c))                                                            \
    X(fmi3Terminate, (fmi3Instance c), (c))                                                                        \
    X(fmi3Reset, (fmi3Instance c), (c))                                                                            \
    X(fmi3GetFloat64, (fmi3Instance c, VRS vr, size_t nvr, fmi3Float64 v[], size_t n), (c, vr, nvr, v, n))         \
    X(fmi3GetInt32, (fmi3Instance c, VRS vr, size_t nvr, fmi3Int32 v[], size_t n), (c, vr, nvr, v, n))             \
    X(fmi3GetInt64, (fmi3Instance c, VRS vr, size_t nvr, fmi3Int64 v[], size_t n), (c, vr, nvr, v, n))             \
    X(fmi3GetUInt64, (fmi3Instance c, VRS vr, size_t nvr, fmi3UInt64 v[], size_t n), (c, vr, nvr, v, n))           \
    X(fmi3GetBoolean, (fmi3Instance c, VRS vr, size_t nvr, fmi3Boolean v[], size_t n), (c, vr, nvr, v, n))         \
    X(fmi3GetString, (fmi3Instance c, VRS vr, size_t nvr, fmi3String v[], size_t n), (c, vr, nvr, v, n))           \
    X(fmi3SetFloat64, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Float64 v[], size_t n), (c, vr, nvr, v, n))   \
    X(fmi3SetInt32, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Int32 v[], size_t n), (c, vr, nvr, v, n))       \
    X(fmi3SetInt64, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Int64 v[], size_t n), (c, vr, nvr, v, n))       \
    X(fmi3SetUInt64, (fmi3Instance c, VRS vr, size_t nvr, const fmi3UInt64 v[], size_t n), (c, vr, nvr, v, n))     \
    X(fmi3SetBoolean, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Boolean v[], size_t n), (c, vr, nvr, v, n))   \
    X(fmi3SetString, (fmi3Instance c, VRS vr, size_t nvr, const fmi3String v[], size_t n), (c, vr, nvr, v, n))     \
    X(fmi3GetFMUState, (fmi3Instance c, fmi3FMUState *state), (c, state))                                          \
    X(fmi3SetFMUState, (fmi3Instance c, fmi3FMUState state), (c, state))                                           \
    X(fmi3FreeFMUState, (fmi3Instance c, fmi3FMUState *state), (c, state))                                         \
    X(fmi3SerializedFMUStateSize, (fmi3Instance c, fmi3FMUState state, size_t *size), (c, state, size))            \
    X(fmi3SerializeFMUState, (fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size),                  \
      (c, state, bytes, size))                                                                                     \
    X(fmi3DeserializeFMUState, (fmi3Instance c, const fmi3Byte bytes[], size_t size, fmi3FMUState *state),         \
      (c, bytes, size, state))                                                                                     \
    X(fmi3DoStep, (fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior_state, fmi3Boolean *event,   \
      fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last), (c, t, h, no_prior_state, event, terminate,  \
      early, last))

/* The wrapper's functions, of the standard's types, set once by wrapper_ready from wrapped_symbols. */
static struct {
#define SLOT(name, params, args) name##TYPE *name;
    FMI3_FORWARDED(SLOT)
#undef SLOT
    fmi3InstantiateCoSimulationTYPE *fmi3InstantiateCoSimulation;
    fmi3FreeInstanceTYPE *fmi3FreeInstance;
} wrapped;

#define SYMBOL(name, params, args) {#name, (void **)&wrapped.name},
static const pyhost_symbol wrapped_symbols[] = {
    FMI3_FORWARDED(SYMBOL) SYMBOL(fmi3InstantiateCoSimulation, , ) SYMBOL(fmi3FreeInstance, , )
};
#undef SYMBOL

/* Each live instance's logger, for the messages of the functions answered here. */
typedef struct instance_log {
    fmi3Instance instance;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    struct instance_log *next;
} instance_log;
static instance_log *instances;
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

/* Where a message of pyhost goes while an instance is being made. */
typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    fmi3Boolean logging_on;
} logger_t;

static void report(void *context, int level, const char *message)
{
    const logger_t *log = context;
    if (!log->log || (level == PYHOST_INFO && !log->logging_on)) return;
    static const fmi3Status status[] = {fmi3OK, fmi3Warning, fmi3Error};
    log->log(log->environment, status[level], wrapper_category[level], message);
}

static void refuse(fmi3Instance c, const char *function, const char *why)
{
    pthread_mutex_lock(&lock);
    instance_log *entry = instances;
    while (entry && entry->instance != c) entry = entry->next;
    if (entry && entry->log) {
        char message[512];
        pyhost_put(message, sizeof message, FMI3_UNSUPPORTED_FORMAT, function, why);
        entry->log(entry->environment, fmi3Error, "logStatusError", message);
    }
    pthread_mutex_unlock(&lock);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                         fmi3Boolean visible, fmi3Boolean logging_on, fmi3Boolean event_mode,
                                         fmi3Boolean early_return, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment environment,
                                         fmi3LogMessageCallback log_message,
                                         fmi3IntermediateUpdateCallback intermediate)
{
    logger_t log = {environment, log_message, logging_on};
    if (!wrapper_ready("pythonfmu3", wrapped_symbols, PYHOST_COUNT(wrapped_symbols), report, &log)) return NULL;
    instance_log *entry = malloc(sizeof *entry);
    if (!entry) {
        report(&log, PYHOST_ERROR, "ballplate: out of memory");
        return NULL;
    }
    report(&log, PYHOST_INFO, pyhost_choice());
    fmi3Instance c = wrapped.fmi3InstantiateCoSimulation(name, token, resources, visible, logging_on, event_mode,
                                                         early_return, required, n_required, environment,
                                                         log_message, intermediate);
    if (!c) {
        free(entry);
        return NULL;
    }
    *entry = (instance_log){c, environment, log_message, NULL};
    pthread_mutex_lock(&lock);
    entry->next = instances;
    instances = entry;
    pthread_mutex_unlock(&lock);
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean logging_on,
                                          fmi3InstanceEnvironment environment,
                                          fmi3LogMessageCallback log_message)
{
    (void)name, (void)token, (void)resources, (void)visible, (void)logging_on;
    if (log_message)
        log_message(environment, fmi3Error, "logStatusError", FMI3_NO_MODEL_EXCHANGE);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean logging_on,
                                               fmi3InstanceEnvironment environment,
                                               fmi3LogMessageCallback log_message,
                                               fmi3ClockUpdateCallback clock_update,
                                               fmi3LockPreemptionCallback lock_preemption,
                                               fmi3UnlockPreemptionCallback unlock_preemption)
{
    (void)name, (void)token, (void)resources, (void)visible, (void)logging_on, (void)clock_update;
    (void)lock_preemption, (void)unlock_preemption;
    if (log_message)
        log_message(environment, fmi3Error, "logStatusError", FMI3_NO_SCHEDULED_EXECUTION);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    if (!c) return;
    pthread_mutex_lock(&lock);
    for (instance_log **p = &instances; *p; p = &(*p)->next) {
        if ((*p)->instance == c) {
            instance_log *gone = *p;
            *p = gone->next;
            free(gone);
            break;
        }
    }
    pthread_mutex_unlock(&lock);
    if (wrapped.fmi3FreeInstance) wrapped.fmi3FreeInstance(c);
}

#define FORWARD(name, params, args) \
    fmi3Status name params { return wrapped.name ? wrapped.name args : fmi3Error; }
FMI3_FORWARDED(FORWARD)
#undef FORWARD

/* (their parameters go unused: they say only why not) */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define REFUSE(name, params, why) \
    fmi3Status name params        \
    {                             \
        refuse(c, #name, why);    \
        return fmi3Error;         \
    }
FMI3_REFUSED(REFUSE)
#undef REFUSE
#pragma GCC diagnostic pop
