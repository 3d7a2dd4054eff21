/* The FMI 2.0 binary of a ballplate FMU (binaries/linux64/MODEL.so): every fmi2 function of a
 * co-simulation FMU, forwarded to pythonfmu's wrapper once pyhost has given the process a Python
 * and loaded the wrapper (in fmi2Instantiate, whose failure is logged through the host's logger). */

/* The standard's declarations of every function defined here, exported (FMI2_Export) and not
 * prefixed (FMI2_FUNCTION_PREFIX unset, as in any binary FMU): the compiler checks each definition
 * against them. */
#include "vendor/fmi/fmi2Functions.h"
#include "wrapper.h"

#include <stddef.h>
#include <stdlib.h>
#include <string.h>

/* X(name, parameters, arguments): every function forwarded with a component. */
#define FMI2_FORWARDED(X)                                                                                        \
    X(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]),           \
      (c, on, n, categories))                                                                                    \
    X(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance, fmi2Real start,  \
      fmi2Boolean stop_defined, fmi2Real stop), (c, tolerance_defined, tolerance, start, stop_defined, stop))     \
    X(fmi2EnterInitializationMode, (fmi2Component c), (c))                                                       \
    X(fmi2ExitInitializationMode, (fmi2Component c), (c))                                                        \
    X(fmi2Terminate, (fmi2Component c), (c))                                                                     \
    X(fmi2Reset, (fmi2Component c), (c))                                                                         \
    X(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v))      \
    X(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (c, vr, n, v)) \
    X(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (c, vr, n, v)) \
    X(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (c, vr, n, v))  \
    X(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), (c, vr, n, v)) \
    X(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),         \
      (c, vr, n, v))                                                                                             \
    X(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),         \
      (c, vr, n, v))                                                                                             \
    X(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),           \
      (c, vr, n, v))                                                                                             \
    X(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state))                                      \
    X(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), (c, state))                                       \
    X(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state))                                     \
    X(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size), (c, state, size))         \
    X(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),              \
      (c, state, bytes, size))                                                                                   \
    X(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state),      \
      (c, bytes, size, state))                                                                                   \
    X(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference unknown[], size_t nu,             \
      const fmi2ValueReference known[], size_t nk, const fmi2Real dv_known[], fmi2Real dv_unknown[]),            \
      (c, unknown, nu, known, nk, dv_known, dv_unknown))                                                         \
    X(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,                    \
      const fmi2Integer order[], const fmi2Real value[]), (c, vr, n, order, value))                              \
    X(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,                   \
      const fmi2Integer order[], fmi2Real value[]), (c, vr, n, order, value))                                    \
    X(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior_state), (c, t, h, no_prior_state)) \
    X(fmi2CancelStep, (fmi2Component c), (c))                                                                    \
    X(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *value), (c, s, value))               \
    X(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real *value), (c, s, value))             \
    X(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *value), (c, s, value))       \
    X(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value), (c, s, value))       \
    X(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *value), (c, s, value))

/* The wrapper's functions, of the standard's types, set once by wrapper_ready from wrapped_symbols. */
static struct {
#define SLOT(name, params, args) name##TYPE *name;
    FMI2_FORWARDED(SLOT)
#undef SLOT
    fmi2InstantiateTYPE *fmi2Instantiate;
    fmi2FreeInstanceTYPE *fmi2FreeInstance;
} wrapped;

#define SYMBOL(name, params, args) {#name, (void **)&wrapped.name},
static const pyhost_symbol wrapped_symbols[] = {
    FMI2_FORWARDED(SYMBOL) SYMBOL(fmi2Instantiate, , ) SYMBOL(fmi2FreeInstance, , )
};
#undef SYMBOL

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
    /* the message is a format string for the logger: % as %%, escaped on the heap (a host's thread
       may have a small stack) */
    size_t n = strlen(message);
    char *escaped = malloc(2 * n + 1);
    if (escaped) {
        size_t j = 0;
        for (size_t i = 0; i < n; i++) {
            if (message[i] == '%') escaped[j++] = '%';
            escaped[j++] = message[i];
        }
        escaped[j] = '\0';
    }
    static const fmi2Status status[] = {fmi2OK, fmi2Warning, fmi2Error};
    log->functions->logger(log->functions->componentEnvironment, log->instance ? log->instance : "", status[level],
                           wrapper_category[level], escaped ? escaped : "ballplate: no memory to report a message");
    free(escaped);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instance, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging_on)
{
    logger_t log = {functions, instance, logging_on};
    if (!wrapper_ready("pythonfmu", wrapped_symbols, PYHOST_COUNT(wrapped_symbols), report, &log)) return NULL;
    report(&log, PYHOST_INFO, pyhost_choice());
    return wrapped.fmi2Instantiate(instance, type, guid, resources, functions, visible, logging_on);
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c && wrapped.fmi2FreeInstance) wrapped.fmi2FreeInstance(c);
}

/* Every other function: forwarded; fmi2Error if there is no instance (none could be created). */
#define FORWARD(name, params, args) \
    fmi2Status name params { return wrapped.name ? wrapped.name args : fmi2Error; }
FMI2_FORWARDED(FORWARD)
#undef FORWARD
