/* fmi3_unsupported.h: the FMI 3.0 functions a ballplate FMU does not support, and what its refusal
 * says, for both kinds of FMU: the pythonfmu3 kind's loader (fmi3.c here, which answers them
 * because pythonfmu3's wrapper would throw a C++ exception across the C interface) and the native
 * kind (ballplate/cmodel/fmi3.c). Each is answered fmi3Error with one message through the instance's
 * logger, category logStatusError: "NAME: not supported by this FMU: WHY" (FMI3_UNSUPPORTED_FORMAT).
 * Include after fmi3Functions.h. */
#ifndef BALLPLATE_FMI3_UNSUPPORTED_H
#define BALLPLATE_FMI3_UNSUPPORTED_H

typedef const fmi3ValueReference *VRS;

#define FMI3_UNSUPPORTED_FORMAT "%s: not supported by this FMU: %s"

/* fmi3InstantiateModelExchange and fmi3InstantiateScheduledExecution log these and return NULL. */
#define FMI3_NO_MODEL_EXCHANGE "fmi3InstantiateModelExchange: this is a co-simulation FMU; use fmi3InstantiateCoSimulation"
#define FMI3_NO_SCHEDULED_EXECUTION                                                                                \
    "fmi3InstantiateScheduledExecution: this is a co-simulation FMU; use fmi3InstantiateCoSimulation"

/* X(name, parameters, what the message says): answered fmi3Error; FMI3_REFUSED is all of them, the
 * pythonfmu3 kind's; the native kind's plant answers the Model Exchange calls (FMI3_MODEL_EXCHANGE_CALLS)
 * for an instance of Model Exchange and refuses them, as here, for one of co-simulation. */
#define FMI3_REFUSED(X) FMI3_REFUSED_ALWAYS(X) FMI3_MODEL_EXCHANGE_CALLS(X)
#define FMI3_REFUSED_ALWAYS(X)                                                                                     \
    X(fmi3GetFloat32, (fmi3Instance c, VRS vr, size_t nvr, fmi3Float32 v[], size_t n), "no Float32 variables")     \
    X(fmi3GetInt8, (fmi3Instance c, VRS vr, size_t nvr, fmi3Int8 v[], size_t n), "no Int8 variables")              \
    X(fmi3GetUInt8, (fmi3Instance c, VRS vr, size_t nvr, fmi3UInt8 v[], size_t n), "no UInt8 variables")           \
    X(fmi3GetInt16, (fmi3Instance c, VRS vr, size_t nvr, fmi3Int16 v[], size_t n), "no Int16 variables")           \
    X(fmi3GetUInt16, (fmi3Instance c, VRS vr, size_t nvr, fmi3UInt16 v[], size_t n), "no UInt16 variables")        \
    X(fmi3GetUInt32, (fmi3Instance c, VRS vr, size_t nvr, fmi3UInt32 v[], size_t n), "no UInt32 variables")        \
    X(fmi3SetFloat32, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Float32 v[], size_t n), "no Float32 variables") \
    X(fmi3SetInt8, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Int8 v[], size_t n), "no Int8 variables")        \
    X(fmi3SetUInt8, (fmi3Instance c, VRS vr, size_t nvr, const fmi3UInt8 v[], size_t n), "no UInt8 variables")     \
    X(fmi3SetInt16, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Int16 v[], size_t n), "no Int16 variables")     \
    X(fmi3SetUInt16, (fmi3Instance c, VRS vr, size_t nvr, const fmi3UInt16 v[], size_t n), "no UInt16 variables")  \
    X(fmi3SetUInt32, (fmi3Instance c, VRS vr, size_t nvr, const fmi3UInt32 v[], size_t n), "no UInt32 variables")  \
    X(fmi3GetBinary, (fmi3Instance c, VRS vr, size_t nvr, size_t sizes[], fmi3Binary v[], size_t n),               \
      "no Binary variables")                                                                                       \
    X(fmi3SetBinary, (fmi3Instance c, VRS vr, size_t nvr, const size_t sizes[], const fmi3Binary v[], size_t n),   \
      "no Binary variables")                                                                                       \
    X(fmi3GetClock, (fmi3Instance c, VRS vr, size_t nvr, fmi3Clock v[]), "no clocks")                              \
    X(fmi3SetClock, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Clock v[]), "no clocks")                        \
    X(fmi3GetNumberOfVariableDependencies, (fmi3Instance c, fmi3ValueReference vr, size_t *n),                     \
      "no per-element dependencies (providesPerElementDependencies=\"false\"); the model description has them")   \
    X(fmi3GetVariableDependencies, (fmi3Instance c, fmi3ValueReference dependent, size_t element[],                \
      fmi3ValueReference independents[], size_t elements[], fmi3DependencyKind kinds[], size_t n),                \
      "no per-element dependencies (providesPerElementDependencies=\"false\"); the model description has them")   \
    X(fmi3GetDirectionalDerivative, (fmi3Instance c, VRS unknowns, size_t nu, VRS knowns, size_t nk,              \
      const fmi3Float64 seed[], size_t ns, fmi3Float64 sensitivity[], size_t n), "no directional derivatives")     \
    X(fmi3GetAdjointDerivative, (fmi3Instance c, VRS unknowns, size_t nu, VRS knowns, size_t nk,                  \
      const fmi3Float64 seed[], size_t ns, fmi3Float64 sensitivity[], size_t n), "no adjoint derivatives")         \
    X(fmi3GetOutputDerivatives, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Int32 orders[], fmi3Float64 v[],    \
      size_t n), "no output derivatives (maxOutputDerivativeOrder=\"0\")")                                         \
    X(fmi3GetIntervalDecimal, (fmi3Instance c, VRS vr, size_t nvr, fmi3Float64 v[], fmi3IntervalQualifier q[]),    \
      "no clocks")                                                                                                 \
    X(fmi3GetIntervalFraction, (fmi3Instance c, VRS vr, size_t nvr, fmi3UInt64 counters[], fmi3UInt64 res[],       \
      fmi3IntervalQualifier q[]), "no clocks")                                                                     \
    X(fmi3GetShiftDecimal, (fmi3Instance c, VRS vr, size_t nvr, fmi3Float64 v[]), "no clocks")                     \
    X(fmi3GetShiftFraction, (fmi3Instance c, VRS vr, size_t nvr, fmi3UInt64 counters[], fmi3UInt64 res[]),         \
      "no clocks")                                                                                                 \
    X(fmi3SetIntervalDecimal, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Float64 v[]), "no clocks")            \
    X(fmi3SetIntervalFraction, (fmi3Instance c, VRS vr, size_t nvr, const fmi3UInt64 counters[],                   \
      const fmi3UInt64 res[]), "no clocks")                                                                        \
    X(fmi3SetShiftDecimal, (fmi3Instance c, VRS vr, size_t nvr, const fmi3Float64 v[]), "no clocks")               \
    X(fmi3SetShiftFraction, (fmi3Instance c, VRS vr, size_t nvr, const fmi3UInt64 counters[],                      \
      const fmi3UInt64 res[]), "no clocks")                                                                        \
    X(fmi3EvaluateDiscreteStates, (fmi3Instance c), "no event mode (hasEventMode=\"false\")")                      \
    X(fmi3ActivateModelPartition, (fmi3Instance c, fmi3ValueReference clock, fmi3Float64 t),                       \
      "a co-simulation FMU, not for Scheduled Execution")
#define FMI3_MODEL_EXCHANGE_CALLS(X)                                                                               \
    X(fmi3EnterEventMode, (fmi3Instance c), "no event mode (hasEventMode=\"false\")")                              \
    X(fmi3UpdateDiscreteStates, (fmi3Instance c, fmi3Boolean *update, fmi3Boolean *terminate,                      \
      fmi3Boolean *nominals_changed, fmi3Boolean *values_changed, fmi3Boolean *next_defined, fmi3Float64 *next),   \
      "no event mode (hasEventMode=\"false\")")                                                                    \
    X(fmi3EnterContinuousTimeMode, (fmi3Instance c), "a co-simulation FMU, not for Model Exchange")                \
    X(fmi3CompletedIntegratorStep, (fmi3Instance c, fmi3Boolean no_prior_state, fmi3Boolean *event,                \
      fmi3Boolean *terminate), "a co-simulation FMU, not for Model Exchange")                                      \
    X(fmi3SetTime, (fmi3Instance c, fmi3Float64 t), "a co-simulation FMU, not for Model Exchange")                 \
    X(fmi3SetContinuousStates, (fmi3Instance c, const fmi3Float64 x[], size_t n),                                  \
      "a co-simulation FMU, not for Model Exchange")                                                               \
    X(fmi3GetContinuousStateDerivatives, (fmi3Instance c, fmi3Float64 dx[], size_t n),                             \
      "a co-simulation FMU, not for Model Exchange")                                                               \
    X(fmi3GetEventIndicators, (fmi3Instance c, fmi3Float64 z[], size_t n),                                         \
      "a co-simulation FMU, not for Model Exchange")                                                               \
    X(fmi3GetContinuousStates, (fmi3Instance c, fmi3Float64 x[], size_t n),                                        \
      "a co-simulation FMU, not for Model Exchange")                                                               \
    X(fmi3GetNominalsOfContinuousStates, (fmi3Instance c, fmi3Float64 x[], size_t n),                              \
      "a co-simulation FMU, not for Model Exchange")                                                               \
    X(fmi3GetNumberOfEventIndicators, (fmi3Instance c, size_t *n), "a co-simulation FMU, not for Model Exchange")  \
    X(fmi3GetNumberOfContinuousStates, (fmi3Instance c, size_t *n), "a co-simulation FMU, not for Model Exchange")

#endif /* BALLPLATE_FMI3_UNSUPPORTED_H */
