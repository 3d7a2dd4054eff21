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

/* An instance of either interface (the function's name for the messages), its token checked. */
static fmi3Instance instantiate(const char *function, fmi3String instanceName, fmi3String instantiationToken,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                fmi3LogMessageCallback logMessage, bool model_exchange) {
    char message[256];
    if (instantiationToken == NULL || strcmp(instantiationToken, FMU_TABLES.token) != 0) {
        snprintf(message, sizeof message,
                 "%s: the instantiation token is not this FMU's (its modelDescription.xml has it)", function);
        logMessage(instanceEnvironment, fmi3Fatal, "logStatusFatal", message);
        return NULL;
    }
    Logger *logger = calloc(1, sizeof *logger);
    if (logger == NULL) {
        snprintf(message, sizeof message, "%s: out of memory", function);
        logMessage(instanceEnvironment, fmi3Fatal, "logStatusFatal", message);
        return NULL;
    }
    *logger = (Logger){instanceEnvironment, logMessage};
    Host host = {host_logger, NULL, NULL, logger};
    Fmu *f = fmu_instantiate(instanceName, "fmi3", &host, loggingOn, model_exchange);
    if (f == NULL)
        free(logger);
    return f;
}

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
    return instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken, loggingOn,
                       instanceEnvironment, logMessage, false);
}

/* A Model Exchange instance where the adapter has the interface (the plant), else refused as the
 * pythonfmu3 kind's loader refuses it. */
fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath, (void)visible;
    if (logMessage == NULL)
        return NULL;
    if (fmu_n_states() == 0) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", FMI3_NO_MODEL_EXCHANGE);
        return NULL;
    }
    return instantiate("fmi3InstantiateModelExchange", instanceName, instantiationToken, loggingOn,
                       instanceEnvironment, logMessage, true);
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
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    REQUIRE(c);
    if (INSTANCE(c)->model_exchange) /* its time starts here (a co-simulation one's at its first doStep) */
        fmu_setup_experiment(INSTANCE(c), startTime);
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
FMI3_REFUSED_ALWAYS(REFUSE)
#undef REFUSE
#pragma GCC diagnostic pop

/* -- Model Exchange (an instance of the plant made by fmi3InstantiateModelExchange): the core's
 * checks (fmu.h); on a co-simulation instance refused as the pythonfmu3 kind's loader refuses them
 * (the reasons of FMI3_MODEL_EXCHANGE_CALLS) ----------------------------------------------------- */
#define WHY(name, params, why) static const char WHY_##name[] = why;
FMI3_MODEL_EXCHANGE_CALLS(WHY)
#undef WHY
#define ME_ONLY(c, name)                                                                                           \
    do {                                                                                                            \
        REQUIRE(c);                                                                                                 \
        if (!INSTANCE(c)->model_exchange)                                                                           \
            return refuse(c, #name, WHY_##name);                                                                    \
    } while (0)

fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    ME_ONLY(c, fmi3EnterEventMode);
    return (fmi3Status)fmu_enter_event_mode(INSTANCE(c));
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    ME_ONLY(c, fmi3UpdateDiscreteStates);
    bool more, terminate, nominals, values;
    Status status = fmu_new_discrete_states(INSTANCE(c), &more, &terminate, &nominals, &values);
    if (discreteStatesNeedUpdate)
        *discreteStatesNeedUpdate = more;
    if (terminateSimulation)
        *terminateSimulation = terminate;
    if (nominalsOfContinuousStatesChanged)
        *nominalsOfContinuousStatesChanged = nominals;
    if (valuesOfContinuousStatesChanged)
        *valuesOfContinuousStatesChanged = values;
    if (nextEventTimeDefined)
        *nextEventTimeDefined = fmi3False; /* the plant has no time events of its own */
    if (nextEventTime)
        *nextEventTime = 0.0;
    return (fmi3Status)status;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    ME_ONLY(c, fmi3EnterContinuousTimeMode);
    return (fmi3Status)fmu_enter_continuous_time_mode(INSTANCE(c));
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ME_ONLY(c, fmi3CompletedIntegratorStep);
    bool event, terminate;
    Status status = fmu_completed_integrator_step(INSTANCE(c), &event, &terminate);
    if (enterEventMode)
        *enterEventMode = event;
    if (terminateSimulation)
        *terminateSimulation = terminate;
    return (fmi3Status)status;
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) {
    ME_ONLY(c, fmi3SetTime);
    return (fmi3Status)fmu_set_time(INSTANCE(c), time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    ME_ONLY(c, fmi3SetContinuousStates);
    return (fmi3Status)fmu_set_continuous_states(INSTANCE(c), continuousStates, nContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nContinuousStates) {
    ME_ONLY(c, fmi3GetContinuousStateDerivatives);
    return (fmi3Status)fmu_get_derivatives(INSTANCE(c), derivatives, nContinuousStates);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    ME_ONLY(c, fmi3GetEventIndicators);
    return (fmi3Status)fmu_get_event_indicators(INSTANCE(c), eventIndicators, nEventIndicators);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    ME_ONLY(c, fmi3GetContinuousStates);
    return (fmi3Status)fmu_get_continuous_states(INSTANCE(c), continuousStates, nContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nContinuousStates) {
    ME_ONLY(c, fmi3GetNominalsOfContinuousStates);
    return (fmi3Status)fmu_get_nominals(INSTANCE(c), nominals, nContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators) {
    ME_ONLY(c, fmi3GetNumberOfEventIndicators);
    if (nEventIndicators)
        *nEventIndicators = fmu_n_event_indicators();
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates) {
    ME_ONLY(c, fmi3GetNumberOfContinuousStates);
    if (nContinuousStates)
        *nContinuousStates = fmu_n_states();
    return fmi3OK;
}
