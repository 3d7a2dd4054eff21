/* fmi3.c: the FMI 3.0 co-simulation functions of a native FMU, each one call of the core (fmu.h)
 * with the status the pythonfmu3 FMU gives for the same call: OK for every call the Python base
 * answers (a refusal is logged, not returned), Discard for a refused step; the functions it does
 * not support are answered as its loader answers them (fmu/native/fmi3_unsupported.h, shared with
 * it): fmi3Error and one message. As pythonfmu3 does, fmi3EnterInitializationMode's start time is
 * not used: the first doStep says where time starts (the core's time_from_first_step), and the
 * configuration and step modes change nothing. The standard's header declares every function
 * defined here, exported; the compiler checks each definition against it. */
#include "fmi3Functions.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_unsupported.h"
#include "fmu.h"

#define INSTANCE(c) ((Fmu *)(c))
/* A call on no instance: nothing to log to. */
#define REQUIRE(c)                                                                                                  \
    do {                                                                                                            \
        if ((c) == NULL)                                                                                            \
            return fmi3Error;                                                                                       \
    } while (0)

/* Where the core's messages go: the host's callback and its environment (FMI 3.0's logger has no
 * instance name: the core's messages carry it). One per instance, freed with it. */
typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
} Logger;

static void host_logger(void *env, const char *instance, int status, const char *category, const char *message) {
    (void)instance;
    const Logger *logger = env;
    logger->log(logger->environment, (fmi3Status)status, category, message);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath, (void)visible, (void)eventModeUsed, (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables, (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
    if (logMessage == NULL)
        return NULL; /* nothing to say why to */
    if (instantiationToken == NULL || strcmp(instantiationToken, FMU_TABLES.token) != 0) {
        logMessage(instanceEnvironment, fmi3Fatal, "logStatusFatal",
                   "fmi3InstantiateCoSimulation: the instantiation token is not this FMU's (its "
                   "modelDescription.xml has it)");
        return NULL;
    }
    Logger *logger = calloc(1, sizeof *logger);
    if (logger == NULL) {
        logMessage(instanceEnvironment, fmi3Fatal, "logStatusFatal", "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    *logger = (Logger){instanceEnvironment, logMessage};
    Host host = {host_logger, NULL, NULL, logger};
    Fmu *f = fmu_instantiate(instanceName, "fmi3", &host, loggingOn, false);
    if (f == NULL)
        free(logger);
    return f;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", FMI3_NO_MODEL_EXCHANGE);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", FMI3_NO_SCHEDULED_EXECUTION);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) {
    if (c == NULL)
        return;
    void *logger = INSTANCE(c)->host.env;
    fmu_free(INSTANCE(c));
    free(logger);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    REQUIRE(c);
    fmu_set_debug_logging(INSTANCE(c), loggingOn, nCategories, categories);
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)startTime, (void)stopTimeDefined, (void)stopTime;
    REQUIRE(c);
    return (fmi3Status)fmu_enter_initialization_mode(INSTANCE(c));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    REQUIRE(c);
    return (fmi3Status)fmu_exit_initialization_mode(INSTANCE(c));
}

/* pythonfmu3's own modes, which its Python never sees: OK, nothing changes. */
fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    REQUIRE(c);
    return fmi3OK;
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
    REQUIRE(c);
    return fmi3OK;
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
    REQUIRE(c);
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c) {
    REQUIRE(c);
    return (fmi3Status)fmu_terminate(INSTANCE(c));
}

fmi3Status fmi3Reset(fmi3Instance c) {
    REQUIRE(c);
    return (fmi3Status)fmu_reset(INSTANCE(c));
}

/* Get and set of the types the FMU has (and Int64, which each value reference refuses). */
#define ACCESSORS(TYPE, KIND)                                                                                      \
    fmi3Status fmi3Get##TYPE(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3##TYPE values[],      \
                             size_t nValues) {                                                                     \
        REQUIRE(c);                                                                                                \
        return (fmi3Status)fmu_get(INSTANCE(c), vr, nvr, KIND, #TYPE, values, nValues);                            \
    }                                                                                                              \
    fmi3Status fmi3Set##TYPE(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3##TYPE values[], \
                             size_t nValues) {                                                                     \
        REQUIRE(c);                                                                                                \
        return (fmi3Status)fmu_set(INSTANCE(c), vr, nvr, KIND, #TYPE, values, nValues);                            \
    }
ACCESSORS(Float64, SLOT_REAL)
ACCESSORS(Int32, SLOT_INTEGER)
ACCESSORS(Int64, SLOT_INT64)
ACCESSORS(UInt64, SLOT_UNSIGNED)
ACCESSORS(Boolean, SLOT_BOOLEAN)
#undef ACCESSORS

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                         size_t nValues) {
    REQUIRE(c);
    return (fmi3Status)fmu_get_string(INSTANCE(c), vr, nvr, values, nValues);
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                         size_t nValues) {
    (void)values, (void)nValues;
    REQUIRE(c);
    return (fmi3Status)fmu_set_string(INSTANCE(c), vr, nvr);
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    REQUIRE(c);
    return (fmi3Status)fmu_get_state(INSTANCE(c), state);
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    REQUIRE(c);
    return (fmi3Status)fmu_set_state(INSTANCE(c), state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    REQUIRE(c);
    return (fmi3Status)fmu_free_state(INSTANCE(c), state);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    REQUIRE(c);
    return (fmi3Status)fmu_state_size(INSTANCE(c), state, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte serializedState[], size_t size) {
    REQUIRE(c);
    return (fmi3Status)fmu_serialize_state(INSTANCE(c), state, (char *)serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *state) {
    REQUIRE(c);
    return (fmi3Status)fmu_deserialize_state(INSTANCE(c), (const char *)serializedState, size, state);
}

/* The step's outputs say what they truly are (pythonfmu3 leaves them unwritten): no event, no
 * early return, the end of the last step that ran; terminate after a discarded step. */
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentCommunicationPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    REQUIRE(c);
    Status status = fmu_do_step(INSTANCE(c), currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded)
        *eventHandlingNeeded = fmi3False;
    if (terminateSimulation)
        *terminateSimulation = status == STATUS_DISCARD ? fmi3True : fmi3False;
    if (earlyReturn)
        *earlyReturn = fmi3False;
    if (lastSuccessfulTime)
        *lastSuccessfulTime = INSTANCE(c)->last_successful_time;
    return (fmi3Status)status;
}

/* -- what the FMU does not support, answered as the pythonfmu3 kind's loader answers --------- */
static fmi3Status refuse(fmi3Instance c, const char *function, const char *why) {
    REQUIRE(c);
    const Fmu *f = INSTANCE(c);
    char message[512];
    snprintf(message, sizeof message, FMI3_UNSUPPORTED_FORMAT, function, why);
    f->host.logger(f->host.env, f->instance_name, STATUS_ERROR, "logStatusError", message);
    return fmi3Error;
}

/* (their parameters go unused: they say only why not) */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define REFUSE(name, params, why)                                                                                  \
    fmi3Status name params { return refuse(c, #name, why); }
FMI3_REFUSED(REFUSE)
#undef REFUSE
#pragma GCC diagnostic pop
