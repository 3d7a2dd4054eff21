/* fmi2.c: the FMI 2.0 co-simulation (and, for an FMU whose adapter has it, Model Exchange) functions of a native FMU, each one call of the core (fmu.h)
 * with the status pythonfmu's wrapper gives for the same call of the Python FMU: OK for every call
 * the Python base answers (a refusal is logged, not returned), Discard for a refused step, and the
 * wrapper's own answers for what it does not support (fmi2CancelStep, the status inquiries, the
 * derivatives). The standard's header (fmu/native/vendor/fmi) declares every function defined
 * here, exported; the compiler checks each definition against it. */
#include "fmi2Functions.h"

#include <string.h>

#include "fmu.h"

#define COMPONENT(c) ((Fmu *)(c))
/* A call on no instance: nothing to log to. */
#define REQUIRE(c)                                                                                                  \
    do {                                                                                                            \
        if ((c) == NULL)                                                                                            \
            return fmi2Error;                                                                                       \
    } while (0)

/* The host's logger (variadic, its message a printf format) behind the core's plain one: a '%' of
 * the message is written '%%', so that a host that formats the message prints it as it is. */
static void host_logger(void *env, const char *instance, int status, const char *category, const char *message) {
    const fmi2CallbackFunctions *functions = env;
    char escaped[8192];
    size_t j = 0;
    for (const char *c = message; *c && j + 2 < sizeof escaped; c++) {
        if (*c == '%')
            escaped[j++] = '%';
        escaped[j++] = *c;
    }
    escaped[j] = '\0';
    functions->logger(functions->componentEnvironment, instance, (fmi2Status)status, category, escaped);
}

static void fatal(const fmi2CallbackFunctions *functions, fmi2String name, const char *message) {
    if (functions && functions->logger)
        functions->logger(functions->componentEnvironment, name ? name : "", fmi2Fatal, "logStatusFatal", message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->logger == NULL)
        return NULL; /* nothing to say why to */
    bool model_exchange = fmuType == fmi2ModelExchange && fmu_n_states() > 0; /* an FMU with the interface */
    if (fmuType != fmi2CoSimulation && !model_exchange) {
        fatal(functions, instanceName, "fmi2Instantiate: this FMU is for co-simulation only (fmuType fmi2CoSimulation)");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, FMU_TABLES.token) != 0) {
        fatal(functions, instanceName, "fmi2Instantiate: the GUID is not this FMU's (its modelDescription.xml has it)");
        return NULL;
    }
    /* calloc and free, not the host's memory functions: the model description says
     * canNotUseMemoryManagementFunctions="true", as the pythonfmu FMU's does */
    Host host = {host_logger, NULL, NULL, (void *)functions};
    return fmu_instantiate(instanceName, "fmi2", &host, loggingOn != fmi2False, model_exchange);
}

void fmi2FreeInstance(fmi2Component c) { fmu_free(COMPONENT(c)); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    REQUIRE(c);
    fmu_set_debug_logging(COMPONENT(c), loggingOn != fmi2False, nCategories, categories);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    REQUIRE(c);
    return (fmi2Status)fmu_setup_experiment(COMPONENT(c), startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    REQUIRE(c);
    return (fmi2Status)fmu_enter_initialization_mode(COMPONENT(c));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    REQUIRE(c);
    return (fmi2Status)fmu_exit_initialization_mode(COMPONENT(c));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    REQUIRE(c);
    return (fmi2Status)fmu_terminate(COMPONENT(c));
}

fmi2Status fmi2Reset(fmi2Component c) {
    REQUIRE(c);
    return (fmi2Status)fmu_reset(COMPONENT(c));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    REQUIRE(c);
    return (fmi2Status)fmu_get(COMPONENT(c), vr, nvr, SLOT_REAL, "Real", value, nvr);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    REQUIRE(c);
    return (fmi2Status)fmu_get(COMPONENT(c), vr, nvr, SLOT_INTEGER, "Integer", value, nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    REQUIRE(c);
    return (fmi2Status)fmu_get(COMPONENT(c), vr, nvr, SLOT_BOOLEAN, "Boolean", value, nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    REQUIRE(c);
    return (fmi2Status)fmu_get_string(COMPONENT(c), vr, nvr, value, nvr);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    REQUIRE(c);
    return (fmi2Status)fmu_set(COMPONENT(c), vr, nvr, SLOT_REAL, "Real", value, nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    REQUIRE(c);
    return (fmi2Status)fmu_set(COMPONENT(c), vr, nvr, SLOT_INTEGER, "Integer", value, nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    REQUIRE(c);
    return (fmi2Status)fmu_set(COMPONENT(c), vr, nvr, SLOT_BOOLEAN, "Boolean", value, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)value;
    REQUIRE(c);
    return (fmi2Status)fmu_set_string(COMPONENT(c), vr, nvr);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    REQUIRE(c);
    return (fmi2Status)fmu_get_state(COMPONENT(c), FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    REQUIRE(c);
    return (fmi2Status)fmu_set_state(COMPONENT(c), FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    REQUIRE(c);
    return (fmi2Status)fmu_free_state(COMPONENT(c), FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    REQUIRE(c);
    return (fmi2Status)fmu_state_size(COMPONENT(c), FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    REQUIRE(c);
    return (fmi2Status)fmu_serialize_state(COMPONENT(c), FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    REQUIRE(c);
    return (fmi2Status)fmu_deserialize_state(COMPONENT(c), serializedState, size, FMUstate);
}

/* -- what pythonfmu's wrapper does not support, answered as it answers ---------------------- */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    REQUIRE(c);
    fmu_log_plain(COMPONENT(c), STATUS_ERROR, "FMI function not supported: fmi2GetDirectionalDerivative");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    REQUIRE(c);
    fmu_log_plain(COMPONENT(c), STATUS_ERROR, "FMI function not supported: fmi2SetRealInputDerivatives");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    REQUIRE(c);
    fmu_log_plain(COMPONENT(c), STATUS_ERROR, "FMI function not supported: fmiGetRealOutputDerivatives");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    REQUIRE(c);
    return (fmi2Status)fmu_do_step(COMPONENT(c), currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    REQUIRE(c);
    fmu_log_plain(COMPONENT(c), STATUS_ERROR, "FMI function not supported: fmi2CancelStep");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    REQUIRE(c);
    fmu_log_plain(COMPONENT(c), STATUS_ERROR, "FMI function not supported: fmi2GetStatus");
    return fmi2Error;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    REQUIRE(c);
    if (s == fmi2LastSuccessfulTime) {
        *value = COMPONENT(c)->last_successful_time;
        return fmi2OK;
    }
    fmu_log_plain(COMPONENT(c), STATUS_DISCARD, "Invalid status inquiry for fmi2GetRealStatus");
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    REQUIRE(c);
    fmu_log_plain(COMPONENT(c), STATUS_DISCARD, "FMI function not supported: fmi2GetIntegerStatus");
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    REQUIRE(c);
    if (s == fmi2Terminated) {
        *value = COMPONENT(c)->wants_to_terminate ? fmi2True : fmi2False;
        return fmi2OK;
    }
    fmu_log_plain(COMPONENT(c), STATUS_DISCARD, "FMI function not supported: fmi2GetBooleanStatus");
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    REQUIRE(c);
    fmu_log_plain(COMPONENT(c), STATUS_DISCARD, "FMI function not supported: fmi2GetStringStatus");
    return fmi2Discard;
}

/* -- Model Exchange (an FMU whose adapter has FmuModel.exchange; the core's checks, fmu.h) ------ */
fmi2Status fmi2EnterEventMode(fmi2Component c) {
    REQUIRE(c);
    return (fmi2Status)fmu_enter_event_mode(COMPONENT(c));
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    REQUIRE(c);
    if (info == NULL)
        return fmi2Error;
    bool more, terminate, nominals, values;
    Status status = fmu_new_discrete_states(COMPONENT(c), &more, &terminate, &nominals, &values);
    info->newDiscreteStatesNeeded = more ? fmi2True : fmi2False;
    info->terminateSimulation = terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = nominals ? fmi2True : fmi2False;
    info->valuesOfContinuousStatesChanged = values ? fmi2True : fmi2False;
    info->nextEventTimeDefined = fmi2False; /* the plant has no time events of its own */
    info->nextEventTime = 0.0;
    return (fmi2Status)status;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    REQUIRE(c);
    return (fmi2Status)fmu_enter_continuous_time_mode(COMPONENT(c));
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    REQUIRE(c);
    bool event, terminate;
    Status status = fmu_completed_integrator_step(COMPONENT(c), &event, &terminate);
    if (enterEventMode)
        *enterEventMode = event ? fmi2True : fmi2False;
    if (terminateSimulation)
        *terminateSimulation = terminate ? fmi2True : fmi2False;
    return (fmi2Status)status;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    REQUIRE(c);
    return (fmi2Status)fmu_set_time(COMPONENT(c), time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    REQUIRE(c);
    return (fmi2Status)fmu_set_continuous_states(COMPONENT(c), x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    REQUIRE(c);
    return (fmi2Status)fmu_get_derivatives(COMPONENT(c), derivatives, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    REQUIRE(c);
    return (fmi2Status)fmu_get_event_indicators(COMPONENT(c), eventIndicators, ni);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    REQUIRE(c);
    return (fmi2Status)fmu_get_continuous_states(COMPONENT(c), x, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    REQUIRE(c);
    return (fmi2Status)fmu_get_nominals(COMPONENT(c), x_nominal, nx);
}
