/* fmu.h: the core every native FMU shares (fmu.c), under the FMI 2.0 functions (fmi2.c) and over a
 * model adapter (plant_fmu.c, timestate_fmu.c): the C twin of the Python FMU base (fmu/slave.py,
 * variables.py, state.py on fmu/protocol.py's tables) as pythonfmu's wrapper runs it.
 *
 * One native FMU is linked from: fmi2.c, fmu.c, its adapter MODEL_fmu.c (which defines FMU_MODEL),
 * its generated tables (ctables.py: FMU_TABLES and the build_/read_/publish_ functions) and the
 * C model files the adapter calls. The core holds every variable's value in a slot (tables.h), in
 * the order of the model description; the adapter reads and writes slots only through the
 * generated functions, and keeps its own state in one plain struct (no pointers: an FMU state is
 * a copy of it) that the core allocates once per instance.
 *
 * What the core does, as the Python base does it: the mode and the calls each mode allows
 * (ALLOWED, protocol.py's table), get and set by value reference with the Python's refusals and
 * messages, the checks before a step (mode, parameters, step size, time, inputs), the messages to
 * the host's logger ("INSTANCE: text", category logStatusError / logStatusWarning, only when
 * logging is on and the category is enabled, as pythonfmu's wrapper filters them), FMU states
 * (get, set, free, serialise: the bytes of the state with a header), reset.
 */
#ifndef BALLPLATE_FMU_H
#define BALLPLATE_FMU_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "errors.h"
#include "tables.h"

/* protocol.Mode, and the two modes of a Model Exchange instance (which the Python FMU has not):
 * after initialisation it is in event mode or continuous-time mode, never stepping. */
typedef enum {
    MODE_INSTANTIATED,
    MODE_INITIALIZATION,
    MODE_STEPPING,
    MODE_TERMINATED,
    MODE_EVENT,
    MODE_CONTINUOUS_TIME,
    MODE_COUNT
} Mode;

/* protocol.Call */
typedef enum {
    CALL_SETUP_EXPERIMENT,
    CALL_ENTER_INITIALIZATION_MODE,
    CALL_EXIT_INITIALIZATION_MODE,
    CALL_DO_STEP,
    CALL_TERMINATE,
    CALL_GET,
    CALL_SET,
    CALL_GET_FMU_STATE,
    CALL_SET_FMU_STATE,
    /* Model Exchange only */
    CALL_ENTER_EVENT_MODE,
    CALL_NEW_DISCRETE_STATES,
    CALL_ENTER_CONTINUOUS_TIME_MODE,
    CALL_COMPLETED_INTEGRATOR_STEP,
    CALL_SET_TIME,
    CALL_SET_CONTINUOUS_STATES,
    CALL_GET_DERIVATIVES,
    CALL_GET_EVENT_INDICATORS,
    CALL_GET_CONTINUOUS_STATES,
    CALL_GET_NOMINALS,
    CALL_COUNT
} Call;

/* The FMI status numbers (fmi2Status, fmi3Status). */
typedef enum { STATUS_OK, STATUS_WARNING, STATUS_DISCARD, STATUS_ERROR, STATUS_FATAL } Status;

typedef struct Fmu Fmu; /* an instance (below) */

/* What a model adapter with a Model Exchange interface gives the core besides its co-simulation
 * functions (FmuModel.exchange). The continuous states are n_states doubles in the adapter's order;
 * the model description's local variables are their derivatives, in the same order (the core
 * writes their slots when a host reads one). Each function returns 0, or an ErrorKind with err's
 * message. */
typedef struct {
    size_t n_states;
    size_t n_indicators;
    /* After initialize, on a Model Exchange instance: what the parameters ask that only a
     * co-simulation step can do (0, or ERR_VALUE and why). */
    int (*check)(const void *model, const Slot *slots, ModelError *err);
    void (*get_states)(const void *model, double x[]);
    /* The states from x, and the outputs of them published. */
    int (*set_states)(void *model, Slot *slots, const double x[], ModelError *err);
    /* d x / dt now, the inputs read from the slots. */
    int (*derivatives)(void *model, const Slot *slots, double dx[], ModelError *err);
    int (*indicators)(void *model, const Slot *slots, double z[], ModelError *err);
    /* An event (fmi2NewDiscreteStates): the states after it, published; *changed whether they
     * changed. *stop with err's message: the model cannot go on from here (0 returned). */
    int (*event)(void *model, Slot *slots, bool *changed, bool *stop, ModelError *err);
    /* After an integrator step (the states as the host set them): whether an event is wanted. */
    bool (*step_event)(const void *model);
    void (*nominals)(const void *model, double x[]);
} FmuExchange;

/* What a model adapter gives the core: `extern const FmuModel FMU_MODEL` in MODEL_fmu.c. Each
 * function returns 0, or an ErrorKind with err's message (the Python exception's str()). */
typedef struct {
    size_t size; /* bytes of the adapter's state (a plain struct), allocated zeroed by the core */
    /* The trailing bytes of it that are work storage, which no step reads before it writes them
     * (the controller's attitude.plan candidates): an FMU state leaves them out (0: none). */
    size_t scratch;
    /* At instantiation and reset (the Python's __init__): constants, and the outputs' values
     * before initialisation into the slots (which hold the start values). A failure fails the
     * instantiation (logged at fatal level). */
    int (*instantiate)(void *model, Slot *slots, ModelError *err);
    /* exitInitializationMode (the adapter's _initialize): the model from the parameters' slots,
     * checked as the Python checks them, and its initial outputs published. A failure is logged as
     * "invalid parameters: MESSAGE" and every later step is refused with it. */
    int (*initialize)(void *model, Slot *slots, ModelError *err);
    /* doStep over [t, t + h] (the adapter's _step), once the core has checked the mode, the
     * parameters, h, t and the inputs: reads its inputs from the slots, publishes its outputs. A
     * failure is logged as "step at t = T s refused: MESSAGE" and the step discarded. The adapter's
     * own warnings of a step that goes on (the Python's self._warning) go to fmu_log(fmu,
     * STATUS_WARNING, message); fmu is for messages only. */
    int (*step)(void *model, Slot *slots, double t, double h, const Fmu *fmu, ModelError *err);
    /* Whether a model state from bytes (a deserialised FMU state) is one the adapter can run: 0,
     * or ERR_VALUE with what is wrong (indices out of their bounds, ...). NULL: any is. */
    int (*check)(const void *model, ModelError *err);
    /* The Model Exchange interface (NULL: the FMU is for co-simulation only). */
    const FmuExchange *exchange;
} FmuModel;

extern const FmuModel FMU_MODEL;   /* the model adapter's */
extern const FmuTables FMU_TABLES; /* the generated tables' */

/* The host's side: its logger and memory functions (those of fmi2CallbackFunctions). */
typedef void (*HostLogger)(void *env, const char *instance, int status, const char *category, const char *message);
typedef struct {
    HostLogger logger;
    void *(*allocate)(size_t n, size_t size); /* NULL: calloc */
    void (*release)(void *p);                 /* NULL: free */
    void *env;
} Host;

/* What an FMU state restores besides the slots and the model (the Python's state dict). */
typedef struct {
    Mode mode;
    double time;
    bool init_failed;
    char init_error[MODEL_MESSAGE_SIZE]; /* the message of the failed initialisation */
    bool time_from_first_step; /* FMI 3.0: the start time never reaches the FMU, the first doStep says it */
} CoreState;

/* The categories a message may have (pythonfmu's log_categories), as bits. */
enum { CATEGORY_WARNING = 1, CATEGORY_DISCARD = 2, CATEGORY_ERROR = 4, CATEGORY_FATAL = 8, CATEGORY_ALL = 16 };

struct Fmu {
    Host host;
    char *instance_name;
    const char *prefix; /* of the FMI functions as messages name them: "fmi2" */
    bool logging_on;
    bool categories_given; /* setDebugLogging named categories: only those are logged */
    unsigned categories;   /* CATEGORY_* bits of the named ones */
    CoreState core;
    bool bad_inputs; /* an input is not finite: the next doStep is refused */
    double last_successful_time; /* pythonfmu's wrapper: fmi2GetRealStatus(fmi2LastSuccessfulTime) */
    bool wants_to_terminate;     /* and fmi2GetBooleanStatus(fmi2Terminated): after a discarded step */
    bool model_exchange;         /* instantiated for Model Exchange (FmuModel.exchange), not co-simulation */
    Slot *slots;
    void *model;
};

/* An FMU state: a header, the core's state, the slots, the model's bytes, in one block (the
 * serialised form is the block itself). A state that could not be made or read carries why. */
typedef struct {
    char magic[8];   /* "BPSTATE" */
    uint64_t size;   /* bytes of the whole block */
    uint64_t token;  /* FNV-1a of the FMU's guid: a state of another FMU is refused */
    uint64_t layout; /* n_slots, the model's size: a state of another build is refused */
    bool valid;
    char invalid[MODEL_MESSAGE_SIZE]; /* why it is no state of this FMU (valid false) */
    CoreState core;
} FmuStateHeader;

/* fmi2Instantiate: NULL on failure (logged at fatal level whatever the logging, as nothing else
 * can say why). */
Fmu *fmu_instantiate(const char *instance_name, const char *prefix, const Host *host, bool logging_on,
                     bool model_exchange);
void fmu_free(Fmu *f);
Status fmu_reset(Fmu *f);
void fmu_set_debug_logging(Fmu *f, bool on, size_t n, const char *const categories[]);

/* The lifecycle (the status the Python FMU gives: OK, with a refusal logged; doStep OK or Discard). */
Status fmu_setup_experiment(Fmu *f, double start_time);
Status fmu_enter_initialization_mode(Fmu *f);
Status fmu_exit_initialization_mode(Fmu *f);
Status fmu_terminate(Fmu *f);
Status fmu_do_step(Fmu *f, double t, double h);

/* Model Exchange (an instance made with model_exchange; FmuModel.exchange's functions under the
 * checks of the mode): each returns STATUS_ERROR, logged, for a call its mode does not allow, on a
 * co-simulation instance, with the wrong number of values, or where the model fails. */
Status fmu_enter_event_mode(Fmu *f);
Status fmu_new_discrete_states(Fmu *f, bool *more, bool *terminate, bool *nominals_changed, bool *values_changed);
Status fmu_enter_continuous_time_mode(Fmu *f);
Status fmu_completed_integrator_step(Fmu *f, bool *enter_event_mode, bool *terminate);
Status fmu_set_time(Fmu *f, double time);
Status fmu_set_continuous_states(Fmu *f, const double x[], size_t n);
Status fmu_get_derivatives(Fmu *f, double dx[], size_t n);
Status fmu_get_event_indicators(Fmu *f, double z[], size_t n);
Status fmu_get_continuous_states(Fmu *f, double x[], size_t n);
Status fmu_get_nominals(Fmu *f, double x[], size_t n);
/* The FMU's numbers of continuous states and event indicators (0 and 0 without Model Exchange). */
size_t fmu_n_states(void);
size_t fmu_n_event_indicators(void);

/* Get and set by value reference; `type` is the FMI type's name ("Real", "Float64", ...), kind its
 * slot kind. values: n_values doubles, int32s, uint64s or booleans after the kind (FMI 2.0's
 * fmi2Boolean is an int, FMI 3.0's fmi3Boolean a bool); an FMI 3.0 array takes as many values as
 * it has elements, so n_values is the sum of the variables' sizes (FMI 2.0: n). The independent
 * variable (FMI 3.0's time) is the time of the last step's end. */
Status fmu_get(Fmu *f, const uint32_t vr[], size_t n, SlotKind kind, const char *type, void *values,
               size_t n_values);
Status fmu_set(Fmu *f, const uint32_t vr[], size_t n, SlotKind kind, const char *type, const void *values,
               size_t n_values);
Status fmu_get_string(Fmu *f, const uint32_t vr[], size_t n, const char *values[], size_t n_values);
Status fmu_set_string(Fmu *f, const uint32_t vr[], size_t n);

/* FMU states (void *: an FmuStateHeader and what follows it). */
Status fmu_get_state(Fmu *f, void **state);
Status fmu_set_state(Fmu *f, const void *state);
Status fmu_free_state(Fmu *f, void **state);
Status fmu_state_size(Fmu *f, const void *state, size_t *size);
Status fmu_serialize_state(Fmu *f, const void *state, char bytes[], size_t size);
Status fmu_deserialize_state(Fmu *f, const char bytes[], size_t size, void **state);

/* A message to the host's logger: "INSTANCE: message" at `status`, in the category pythonfmu gives
 * that status, if logging is on and the category enabled. */
void fmu_log(const Fmu *f, Status status, const char *message);
/* A message of the wrapper's own (no instance name, no category), as pythonfmu's logs them. */
void fmu_log_plain(const Fmu *f, Status status, const char *message);

#endif /* BALLPLATE_FMU_H */
