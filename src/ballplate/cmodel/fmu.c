/* fmu.c: the core of the native FMUs (fmu.h): the Python FMU base's rules and messages
 * (fmu/slave.py, variables.py, state.py, protocol.py) over the generated tables and a model
 * adapter. Each function names the Python method it mirrors. */
#include "fmu.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* protocol.ALLOWED: the modes in which each call is allowed, one bit per mode. */
#define BIT(m) (1u << (m))
#define ANY_MODE                                                                                               \
    (BIT(MODE_INSTANTIATED) | BIT(MODE_INITIALIZATION) | BIT(MODE_STEPPING) | BIT(MODE_TERMINATED) |          \
     BIT(MODE_EVENT) | BIT(MODE_CONTINUOUS_TIME))
#define RUNNING (BIT(MODE_EVENT) | BIT(MODE_CONTINUOUS_TIME))
static const unsigned ALLOWED[CALL_COUNT] = {
    [CALL_SETUP_EXPERIMENT] = BIT(MODE_INSTANTIATED),
    [CALL_ENTER_INITIALIZATION_MODE] = BIT(MODE_INSTANTIATED),
    [CALL_EXIT_INITIALIZATION_MODE] = BIT(MODE_INITIALIZATION),
    [CALL_DO_STEP] = BIT(MODE_STEPPING),
    [CALL_TERMINATE] = BIT(MODE_STEPPING),
    [CALL_GET] = ANY_MODE,
    [CALL_SET] = ANY_MODE,
    [CALL_GET_FMU_STATE] = ANY_MODE,
    [CALL_SET_FMU_STATE] = ANY_MODE,
};
/* The same for an instance made for Model Exchange (which the Python FMU has not): the FMI 2.0 and
 * 3.0 state machines' (FMI 2.0.4 section 3.2.3, FMI 3.0 section 3.2), as the Reference FMUs' masks
 * give them; the states and derivatives once the model is initialised. */
static const unsigned ALLOWED_ME[CALL_COUNT] = {
    [CALL_SETUP_EXPERIMENT] = BIT(MODE_INSTANTIATED),
    [CALL_ENTER_INITIALIZATION_MODE] = BIT(MODE_INSTANTIATED),
    [CALL_EXIT_INITIALIZATION_MODE] = BIT(MODE_INITIALIZATION),
    [CALL_DO_STEP] = 0,
    [CALL_TERMINATE] = RUNNING,
    [CALL_GET] = ANY_MODE,
    [CALL_SET] = ANY_MODE,
    [CALL_GET_FMU_STATE] = ANY_MODE,
    [CALL_SET_FMU_STATE] = ANY_MODE,
    [CALL_ENTER_EVENT_MODE] = RUNNING,
    [CALL_NEW_DISCRETE_STATES] = BIT(MODE_EVENT),
    [CALL_ENTER_CONTINUOUS_TIME_MODE] = BIT(MODE_EVENT),
    [CALL_COMPLETED_INTEGRATOR_STEP] = BIT(MODE_CONTINUOUS_TIME),
    [CALL_SET_TIME] = RUNNING,
    [CALL_SET_CONTINUOUS_STATES] = BIT(MODE_CONTINUOUS_TIME),
    [CALL_GET_DERIVATIVES] = RUNNING | BIT(MODE_TERMINATED),
    [CALL_GET_EVENT_INDICATORS] = RUNNING | BIT(MODE_TERMINATED),
    [CALL_GET_CONTINUOUS_STATES] = RUNNING | BIT(MODE_TERMINATED),
    [CALL_GET_NOMINALS] = ANY_MODE,
};
/* protocol.SETTABLE: the modes in which a variable of each causality may be set. */
static const unsigned SETTABLE[] = {
    [CAUSALITY_PARAMETER] = BIT(MODE_INSTANTIATED) | BIT(MODE_INITIALIZATION),
    [CAUSALITY_INPUT] = ANY_MODE,
    [CAUSALITY_OUTPUT] = 0,
    [CAUSALITY_INDEPENDENT] = 0,
    [CAUSALITY_LOCAL] = 0,
};
static const char *const MODE_NAMES[MODE_COUNT] = {"instantiated", "initialization", "stepping",
                                                   "terminated",   "event",          "continuous-time"};
static const char *const CALL_NAMES[CALL_COUNT] = {
    "SetupExperiment",
    "EnterInitializationMode",
    "ExitInitializationMode",
    "DoStep",
    "Terminate",
    "Get",
    "Set",
    "GetFMUstate",
    "SetFMUstate",
    "EnterEventMode",
    "NewDiscreteStates",
    "EnterContinuousTimeMode",
    "CompletedIntegratorStep",
    "SetTime",
    "SetContinuousStates",
    "GetDerivatives",
    "GetEventIndicators",
    "GetContinuousStates",
    "GetNominalsOfContinuousStates",
};
/* variables._NOT_SETTABLE */
static const char *const NOT_SETTABLE[] = {
    [CAUSALITY_PARAMETER] = "{s} is a fixed parameter and cannot be set after initialisation; value {s} ignored",
    [CAUSALITY_INPUT] = "{s} is an input and cannot be set in state '{s}'; value {s} ignored",
    [CAUSALITY_OUTPUT] = "{s} is an output and cannot be set; value {s} ignored",
    [CAUSALITY_INDEPENDENT] = "{s} is an independent and cannot be set; value {s} ignored",
    [CAUSALITY_LOCAL] = "{s} is a state's derivative and cannot be set; value {s} ignored",
};
static const char STATE_MAGIC[8] = "BPSTATE";

/* A message being written: model_format's pieces one after another, cut at the buffer's end. */
typedef struct {
    char text[4096];
    size_t len;
} Text;

static void grow(Text *t, int written) {
    if (written > 0)
        t->len += (size_t)written;
    if (t->len >= sizeof t->text)
        t->len = sizeof t->text - 1;
}
#define APPEND(t, ...) grow((t), model_format((t)->text + (t)->len, sizeof((t)->text) - (t)->len, __VA_ARGS__))

/* An empty message, set up where a step may need one: only its length and first byte are written
 * (an initialiser such as {.len = 0} would clear all of its 4 KiB on every step). */
#define EMPTY_TEXT(t) ((t).len = 0, (t).text[0] = '\0')
#define NO_ERROR(e) ((e).kind = ERR_NONE, (e).message[0] = '\0')

/* -- memory and messages ------------------------------------------------------------------- */
static void *allocate(const Host *host, size_t size) {
    if (!host->allocate)
        return calloc(1, size);
    void *p = host->allocate(1, size);
    if (p)
        memset(p, 0, size); /* (FMI asks a host's allocateMemory for zeroed memory; not every host's gives it) */
    return p;
}

static void release(const Host *host, void *p) {
    if (p == NULL)
        return;
    if (host->release)
        host->release(p);
    else
        free(p);
}

/* pythonfmu's Fmi2Slave.log: the category of a status (logStatusX, else logAll). */
static unsigned category_of(Status status, const char **name) {
    static const char *const NAMES[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                        "logStatusFatal"};
    static const unsigned BITS[] = {CATEGORY_ALL, CATEGORY_WARNING, CATEGORY_DISCARD, CATEGORY_ERROR, CATEGORY_FATAL};
    int i = status >= STATUS_OK && status <= STATUS_FATAL ? (int)status : 0;
    *name = NAMES[i];
    return BITS[i];
}

/* pythonfmu's PyLogger.log: only with logging on, and only the categories named if any were. */
static void deliver(const Fmu *f, Status status, const char *category, unsigned bit, const char *message) {
    if (!f->logging_on || f->host.logger == NULL)
        return;
    if (f->categories_given && (bit == 0 || !(f->categories & bit)))
        return;
    f->host.logger(f->host.env, f->instance_name, (int)status, category, message);
}

/* SafeSlave._error / _warning: "INSTANCE: message". */
void fmu_log(const Fmu *f, Status status, const char *message) {
    Text t = {.len = 0};
    const char *category;
    unsigned bit = category_of(status, &category);
    APPEND(&t, "{s}: {s}", f->instance_name, message);
    deliver(f, status, category, bit, t.text);
}

void fmu_log_plain(const Fmu *f, Status status, const char *message) { deliver(f, status, NULL, 0, message); }

/* A call's name as the FMI version calls it (FMI 3.0 renamed two of Model Exchange's). */
static const char *call_name(Call call) {
    if (FMU_TABLES.fmi_version == 3 && call == CALL_NEW_DISCRETE_STATES)
        return "UpdateDiscreteStates";
    if (FMU_TABLES.fmi_version == 3 && call == CALL_GET_DERIVATIVES)
        return "GetContinuousStateDerivatives";
    return CALL_NAMES[call];
}

/* SafeSlave._allows: whether `call` is allowed now; if not, say so (protocol.refusal). A Model
 * Exchange instance's calls are those of ALLOWED_ME. */
static bool allows(const Fmu *f, Call call) {
    const unsigned *table = f->model_exchange ? ALLOWED_ME : ALLOWED;
    if (table[call] & BIT(f->core.mode))
        return true;
    Text t = {.len = 0};
    APPEND(&t, "{s}{s} called in state '{s}': ", f->prefix, call_name(call), MODE_NAMES[f->core.mode]);
    if (call >= CALL_ENTER_EVENT_MODE && !f->model_exchange) {
        APPEND(&t, "this instance is for co-simulation, the call for Model Exchange only; ignored");
    } else if (call == CALL_DO_STEP && f->model_exchange) {
        APPEND(&t, "this instance is for Model Exchange, which has no doStep; ignored");
    } else if (table[call] == 0) {
        APPEND(&t, "allowed in no state; ignored");
    } else {
        APPEND(&t, "allowed only in state ");
        const char *sep = "";
        for (int m = 0; m < MODE_COUNT; m++)
            if (table[call] & BIT(m)) {
                APPEND(&t, "{s}'{s}'", sep, MODE_NAMES[m]);
                sep = " or ";
            }
        APPEND(&t, "; ignored");
    }
    fmu_log(f, STATUS_ERROR, t.text);
    return false;
}

/* -- instances ----------------------------------------------------------------------------- */
/* SafeSlave.__init__ (pythonfmu makes one at instantiation and at reset): start values, the
 * first mode, the model's instantiation, on a model whose memory is all zeros. */
static int start(Fmu *f, ModelError *err) {
    memcpy(f->slots, FMU_TABLES.starts, FMU_TABLES.n_slots * sizeof(Slot));
    f->core.mode = MODE_INSTANTIATED;
    f->core.time = 0.0;
    /* pythonfmu3 never calls setup_experiment; a Model Exchange instance has its time set */
    f->core.time_from_first_step = FMU_TABLES.fmi_version == 3 && !f->model_exchange;
    f->core.init_failed = false;
    f->core.init_error[0] = '\0';
    f->bad_inputs = false;
    return FMU_MODEL.instantiate ? FMU_MODEL.instantiate(f->model, f->slots, err) : 0;
}

static void fail_instantiation(const Host *host, const char *instance_name, const char *message) {
    if (host->logger)
        host->logger(host->env, instance_name, STATUS_FATAL, "logStatusFatal", message);
}

Fmu *fmu_instantiate(const char *instance_name, const char *prefix, const Host *host, bool logging_on,
                     bool model_exchange) {
    const char *name = instance_name ? instance_name : "";
    Fmu *f = allocate(host, sizeof(Fmu));
    if (f == NULL) {
        fail_instantiation(host, name, "cannot allocate the instance");
        return NULL;
    }
    f->host = *host;
    f->prefix = prefix;
    f->logging_on = logging_on;
    f->model_exchange = model_exchange && FMU_MODEL.exchange != NULL;
    f->last_successful_time = NAN;
    f->instance_name = allocate(host, strlen(name) + 1);
    f->slots = allocate(host, (FMU_TABLES.n_slots ? FMU_TABLES.n_slots : 1) * sizeof(Slot));
    f->model = allocate(host, FMU_MODEL.size ? FMU_MODEL.size : 1);
    if (f->instance_name == NULL || f->slots == NULL || f->model == NULL) {
        fail_instantiation(host, name, "cannot allocate the instance");
        fmu_free(f);
        return NULL;
    }
    memcpy(f->instance_name, name, strlen(name) + 1);
    ModelError err = {.kind = ERR_NONE, .message = ""};
    if (start(f, &err)) {
        Text t = {.len = 0};
        APPEND(&t, "{s}: cannot instantiate: {s}", name, err.message);
        fail_instantiation(host, name, t.text);
        fmu_free(f);
        return NULL;
    }
    return f;
}

void fmu_free(Fmu *f) {
    if (f == NULL)
        return;
    Host host = f->host;
    release(&host, f->instance_name);
    release(&host, f->slots);
    release(&host, f->model);
    release(&host, f);
}

/* fmi2Reset: pythonfmu makes a new Python instance (the wrapper's logger and status stay). */
Status fmu_reset(Fmu *f) {
    ModelError err = {.kind = ERR_NONE, .message = ""};
    memset(f->model, 0, FMU_MODEL.size);
    if (start(f, &err)) {
        fmu_log(f, STATUS_ERROR, err.message);
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

/* pythonfmu's fmi2SetDebugLogging: logging on or off, and the categories named (all if none). */
void fmu_set_debug_logging(Fmu *f, bool on, size_t n, const char *const categories[]) {
    static const char *const NAMES[] = {"logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal",
                                        "logAll"};
    f->logging_on = on;
    f->categories_given = n > 0;
    f->categories = 0;
    for (size_t i = 0; i < n && categories; i++)
        for (unsigned b = 0; b < 5; b++)
            if (categories[i] && strcmp(categories[i], NAMES[b]) == 0)
                f->categories |= 1u << b;
}

/* -- the lifecycle (SafeSlave) -------------------------------------------------------------- */
Status fmu_setup_experiment(Fmu *f, double start_time) {
    if (allows(f, CALL_SETUP_EXPERIMENT))
        f->core.time = start_time;
    return STATUS_OK;
}

Status fmu_enter_initialization_mode(Fmu *f) {
    if (allows(f, CALL_ENTER_INITIALIZATION_MODE))
        f->core.mode = MODE_INITIALIZATION;
    return STATUS_OK;
}

/* A Model Exchange instance's initialisation fails as well where its parameters ask what only a
 * co-simulation step does (FmuExchange.check). */
static void exchange_check(Fmu *f) {
    ModelError err = {.kind = ERR_NONE, .message = ""};
    if (FMU_MODEL.exchange->check && FMU_MODEL.exchange->check(f->model, f->slots, &err)) {
        f->core.init_failed = true;
        memcpy(f->core.init_error, err.message, sizeof f->core.init_error);
        Text t = {.len = 0};
        APPEND(&t, "invalid parameters for Model Exchange: {s}", err.message);
        fmu_log(f, STATUS_ERROR, t.text);
    }
}

Status fmu_exit_initialization_mode(Fmu *f) {
    if (!allows(f, CALL_EXIT_INITIALIZATION_MODE))
        return STATUS_OK;
    if (f->core.time_from_first_step)
        f->core.time = NAN; /* no step is where this is: the first one sets it (may_step) */
    ModelError err = {.kind = ERR_NONE, .message = ""};
    if (FMU_MODEL.initialize(f->model, f->slots, &err)) {
        f->core.init_failed = true;
        memcpy(f->core.init_error, err.message, sizeof f->core.init_error);
        Text t = {.len = 0};
        APPEND(&t, "invalid parameters: {s}", err.message);
        fmu_log(f, STATUS_ERROR, t.text);
    } else {
        f->core.init_failed = false;
        f->core.init_error[0] = '\0';
        if (f->model_exchange)
            exchange_check(f);
    }
    f->core.mode = f->model_exchange ? MODE_EVENT : MODE_STEPPING;
    return STATUS_OK;
}

Status fmu_terminate(Fmu *f) {
    if (allows(f, CALL_TERMINATE))
        f->core.mode = MODE_TERMINATED;
    return STATUS_OK;
}

/* Variables._non_finite_inputs: "name = value, ..." of the inputs that are not finite. */
static void non_finite_inputs(const Fmu *f, Text *t) {
    const char *sep = "";
    for (size_t i = 0; i < FMU_TABLES.n_variables; i++) {
        const VarInfo *v = &FMU_TABLES.variables[i];
        if (v->causality != CAUSALITY_INPUT || v->kind != SLOT_REAL)
            continue;
        for (unsigned k = 0; k < v->count; k++)
            if (!isfinite(f->slots[v->slot + k].real)) {
                APPEND(t, "{s}{s} = {r}", sep, v->name, f->slots[v->slot + k].real);
                sep = ", ";
            }
    }
}

/* SafeSlave._refuse_step: whether a doStep that is not plainly allowed may run after all (the
 * first doStep of an FMI 3.0 instance says where time starts: true, the time set), else why not
 * into out (false). */
static bool may_step(Fmu *f, double t, double h, Text *out) {
    if (!(ALLOWED[CALL_DO_STEP] & BIT(f->core.mode))) {
        APPEND(out, "doStep called in state '{s}': the FMU must be initialised first "
                    "(enterInitializationMode, exitInitializationMode)",
               MODE_NAMES[f->core.mode]);
    } else if (f->core.init_failed) {
        APPEND(out, "cannot step: invalid parameters ({s})", f->core.init_error);
    } else if (!(isfinite(h) && h > 0.0)) {
        APPEND(out, "communicationStepSize = {r} s: must be finite and > 0", h);
    } else if (f->bad_inputs) {
        APPEND(out, "input ");
        non_finite_inputs(f, out);
        APPEND(out, ": must be finite");
    } else if (f->core.time_from_first_step && isfinite(t)) {
        f->core.time = t;
        f->core.time_from_first_step = false;
        return true;
    } else {
        APPEND(out, "currentCommunicationPoint = {r} s is not where the last step ended ({r} s)", t, f->core.time);
    }
    return false;
}

/* SafeSlave.do_step */
Status fmu_do_step(Fmu *f, double t, double h) {
    if (f->model_exchange) {
        allows(f, CALL_DO_STEP);
        return STATUS_ERROR;
    }
    double scale = fabs(f->core.time) > 1.0 ? fabs(f->core.time) : 1.0; /* Python's max(1.0, abs(time)) */
    Text why;
    EMPTY_TEXT(why);
    if ((!(ALLOWED[CALL_DO_STEP] & BIT(f->core.mode)) || f->core.init_failed || f->bad_inputs ||
         !(0.0 < h && h < INFINITY) || !(fabs(t - f->core.time) <= 1e-9 * scale)) &&
        !may_step(f, t, h, &why)) {
        /* refused: why says it */
    } else {
        ModelError err;
        NO_ERROR(err);
        if (FMU_MODEL.step(f->model, f->slots, t, h, f, &err) == 0) {
            f->core.time = t + h;
            f->last_successful_time = t + h;
            return STATUS_OK;
        }
        APPEND(&why, "{s}", err.message);
    }
    Text t2 = {.len = 0};
    APPEND(&t2, "step at t = {r} s refused: {s}", t, why.text);
    fmu_log(f, STATUS_ERROR, t2.text);
    f->last_successful_time = t;
    f->wants_to_terminate = true;
    return STATUS_DISCARD;
}

/* -- variables (variables.py) -------------------------------------------------------------- */
/* The variable of value reference vr, NULL for none. The tables list the variables by rising,
 * consecutive value references (pythonfmu numbers them so): the one at vr's place is looked at
 * first, and only a table made otherwise is searched. */
static const VarInfo *variable(uint32_t vr) {
    size_t n = FMU_TABLES.n_variables;
    if (n > 0 && vr >= FMU_TABLES.variables[0].vr) {
        size_t guess = vr - FMU_TABLES.variables[0].vr;
        if (guess < n && FMU_TABLES.variables[guess].vr == vr)
            return &FMU_TABLES.variables[guess];
    }
    for (size_t i = 0; i < n; i++)
        if (FMU_TABLES.variables[i].vr == vr)
            return &FMU_TABLES.variables[i];
    return NULL;
}

/* FMI 3.0's fmi3Boolean is a C bool, FMI 2.0's fmi2Boolean an int. */
#define BOOLEANS_ARE_BOOL (FMU_TABLES.fmi_version == 3)

/* A value as the Python's repr shows it (an int32 for an Integer, True/False for a Boolean). */
static void shown_one(Text *t, SlotKind kind, const void *values, size_t i) {
    if (kind == SLOT_REAL) {
        APPEND(t, "{r}", ((const double *)values)[i]);
    } else if (kind == SLOT_BOOLEAN) {
        bool b = BOOLEANS_ARE_BOOL ? ((const bool *)values)[i] : ((const int *)values)[i] != 0;
        APPEND(t, "{s}", b ? "True" : "False");
    } else if (kind == SLOT_INT64) {
        APPEND(t, "{d}", (long long)((const int64_t *)values)[i]);
    } else if (kind == SLOT_UNSIGNED) {
        char digits[24];
        snprintf(digits, sizeof digits, "%llu", (unsigned long long)((const uint64_t *)values)[i]);
        APPEND(t, "{s}", digits);
    } else {
        APPEND(t, "{d}", (long long)((const int32_t *)values)[i]);
    }
}

/* Variables._set_one's `shown`: one value as itself, several (an array's) as a list. */
static void shown(Text *t, SlotKind kind, const void *values, size_t first, size_t k) {
    if (k == 1) {
        shown_one(t, kind, values, first);
        return;
    }
    APPEND(t, "[");
    for (size_t j = 0; j < k; j++) {
        APPEND(t, "{s}", j ? ", " : "");
        shown_one(t, kind, values, first + j);
    }
    APPEND(t, "]");
}

static void store(Slot *slot, SlotKind kind, const void *values, size_t i) {
    if (kind == SLOT_REAL)
        slot->real = ((const double *)values)[i];
    else if (kind == SLOT_BOOLEAN)
        slot->boolean = BOOLEANS_ARE_BOOL ? ((const bool *)values)[i] : ((const int *)values)[i] != 0;
    else if (kind == SLOT_UNSIGNED)
        slot->unsigned_ = ((const uint64_t *)values)[i];
    else if (kind == SLOT_INT64)
        slot->integer = ((const int64_t *)values)[i];
    else
        slot->integer = ((const int32_t *)values)[i];
}

static void fetch(const Slot *slot, SlotKind kind, void *values, size_t i) {
    if (kind == SLOT_REAL)
        ((double *)values)[i] = slot->real;
    else if (kind == SLOT_BOOLEAN && BOOLEANS_ARE_BOOL)
        ((bool *)values)[i] = slot->boolean;
    else if (kind == SLOT_BOOLEAN)
        ((int *)values)[i] = slot->boolean;
    else if (kind == SLOT_UNSIGNED)
        ((uint64_t *)values)[i] = slot->unsigned_;
    else if (kind == SLOT_INT64)
        ((int64_t *)values)[i] = slot->integer;
    else
        ((int32_t *)values)[i] = (int32_t)slot->integer;
}

static void fallback(SlotKind kind, void *values, size_t i) {
    Slot none = {.unsigned_ = 0};
    if (kind == SLOT_REAL)
        none.real = NAN;
    else if (kind == SLOT_BOOLEAN)
        none.boolean = false;
    fetch(&none, kind, values, i);
}

/* Variables._describe */
static void describe(Text *t, uint32_t vr, const VarInfo *v) {
    if (v == NULL)
        APPEND(t, "value reference {d} (no such variable)", (long long)(int32_t)vr);
    else
        APPEND(t, "{s} (value reference {d}, {s})", v->name, (long long)(int32_t)vr, v->type_name);
}

/* Variables._size: the values of a value reference (an array its elements; 1 for no variable). */
static size_t size_of(const VarInfo *v) { return v == NULL ? 1 : v->count; }

/* The values of variable v (of the right kind) into values[at..], at most `room` of them. */
static void fetch_variable(const Fmu *f, const VarInfo *v, void *values, size_t at, size_t room) {
    for (size_t k = 0; k < v->count && k < room; k++) {
        if (v->causality == CAUSALITY_INDEPENDENT) {
            Slot time = {.real = f->core.time};
            fetch(&time, SLOT_REAL, values, at + k);
        } else {
            fetch(&f->slots[v->slot + k], v->kind, values, at + k);
        }
    }
}

#define MAX_STATES 64 /* of any FMU's Model Exchange interface (FmuExchange.n_states) */
static int derivatives(Fmu *f, double dx[], ModelError *err);

/* When a Get reads a local variable, their slots from the model now (the states and inputs as
 * they are, once the model is initialised; NaN, logged, where it cannot say): the locals' elements are
 * the states' derivatives, in the states' order, then the event indicators (fmu/mexchange.py). */
static void refresh_locals(Fmu *f) {
    if (f->core.mode == MODE_INSTANTIATED || f->core.mode == MODE_INITIALIZATION)
        return;
    const FmuExchange *x = FMU_MODEL.exchange;
    double values[2 * MAX_STATES];
    ModelError err = {.kind = ERR_NONE, .message = ""};
    bool ok = x->n_states + x->n_indicators <= 2 * MAX_STATES && derivatives(f, values, &err) == 0 &&
              x->indicators(f->model, f->slots, values + x->n_states, &err) == 0;
    if (!ok) {
        Text t = {.len = 0};
        APPEND(&t, "the derivatives and event indicators at t = {r} s are nan: {s}", f->core.time, err.message);
        fmu_log(f, STATUS_ERROR, t.text);
    }
    size_t k = 0;
    for (size_t i = 0; i < FMU_TABLES.n_variables; i++) {
        const VarInfo *v = &FMU_TABLES.variables[i];
        for (unsigned j = 0; v->causality == CAUSALITY_LOCAL && j < v->count; j++, k++)
            f->slots[v->slot + j].real = ok && k < x->n_states + x->n_indicators ? values[k] : NAN;
    }
}

/* The values of the local variables among vr[] (of kind Real) again, their slots refreshed first. */
__attribute__((noinline)) static void fetch_locals(Fmu *f, const uint32_t vr[], size_t n, void *values,
                                                   size_t n_values) {
    refresh_locals(f);
    size_t at = 0;
    for (size_t i = 0; i < n; i++) {
        const VarInfo *v = variable(vr[i]);
        if (v != NULL && v->causality == CAUSALITY_LOCAL && v->kind == SLOT_REAL)
            fetch_variable(f, v, values, at, at < n_values ? n_values - at : 0);
        at += size_of(v);
    }
}

/* Variables._get and _get_each: the values, and for a value reference of another type (or none)
 * the fallback for each of its values and one error naming them all. */
Status fmu_get(Fmu *f, const uint32_t vr[], size_t n, SlotKind kind, const char *type, void *values,
               size_t n_values) {
    bool bad = false, locals = false;
    size_t at = 0;
    for (size_t i = 0; i < n; i++) {
        const VarInfo *v = variable(vr[i]);
        size_t size = size_of(v);
        if (v != NULL && v->kind == kind) {
            locals |= v->causality == CAUSALITY_LOCAL;
            fetch_variable(f, v, values, at, at < n_values ? n_values - at : 0);
        } else {
            for (size_t k = 0; k < size && at + k < n_values; k++)
                fallback(kind, values, at + k);
            bad = true;
        }
        at += size;
    }
    if (locals) /* their slots from the model now, and their values again (no step reads them: done here) */
        fetch_locals(f, vr, n, values, n_values);
    if (!bad)
        return STATUS_OK;
    Text t = {.len = 0};
    APPEND(&t, "{s}Get{s} on ", f->prefix, type);
    const char *sep = "";
    for (size_t i = 0; i < n; i++) {
        const VarInfo *v = variable(vr[i]);
        if (v == NULL || v->kind != kind) {
            APPEND(&t, "{s}", sep);
            describe(&t, vr[i], v);
            sep = ", ";
        }
    }
    const char *none = kind == SLOT_REAL ? "nan" : kind == SLOT_BOOLEAN ? "False" : "0"; /* variables._FALLBACK */
    APPEND(&t, ": wrong type; {s} returned for each", none);
    fmu_log(f, STATUS_ERROR, t.text);
    return STATUS_OK;
}

/* Variables._set_one: the k values at values[first..] for value reference vr (its variable v, NULL for
 * none). Whether it stored a value that is not finite (so that the inputs must be checked again). */
static bool set_one(Fmu *f, uint32_t vr, const VarInfo *v, SlotKind kind, const char *type, const void *values,
                    size_t first, size_t k) {
    if (v != NULL && v->kind == kind && (SETTABLE[v->causality] & BIT(f->core.mode))) {
        bool finite = true;
        for (size_t j = 0; j < k; j++) {
            store(&f->slots[v->slot + j], kind, values, first + j);
            finite = finite && (kind != SLOT_REAL || isfinite(f->slots[v->slot + j].real));
        }
        return !finite;
    }
    Text t = {.len = 0}, value = {.len = 0};
    shown(&value, kind, values, first, k);
    if (v == NULL) {
        APPEND(&t, "{s}Set{s}: value reference {d} is not a variable of this FMU; value {s} ignored", f->prefix, type,
               (long long)(int32_t)vr, value.text);
    } else if (v->kind != kind) {
        APPEND(&t, "{s}Set{s} on {s} (value reference {d}), which is {s}: wrong type, value {s} ignored; use {s}Set{s}",
               f->prefix, type, v->name, (long long)(int32_t)vr, v->type_name, value.text, f->prefix, v->type_name);
    } else if (v->causality == CAUSALITY_INPUT) { /* not settable now */
        APPEND(&t, NOT_SETTABLE[v->causality], v->name, MODE_NAMES[f->core.mode], value.text);
    } else {
        APPEND(&t, NOT_SETTABLE[v->causality], v->name, value.text);
    }
    fmu_log(f, STATUS_ERROR, t.text);
    return false;
}

/* Variables._check_inputs: whether an input is not finite (stored; the next doStep refuses). */
static void check_inputs(Fmu *f) {
    f->bad_inputs = false;
    for (size_t i = 0; i < FMU_TABLES.n_variables; i++) {
        const VarInfo *v = &FMU_TABLES.variables[i];
        if (v->causality == CAUSALITY_INPUT && v->kind == SLOT_REAL)
            for (unsigned k = 0; k < v->count; k++)
                if (!isfinite(f->slots[v->slot + k].real))
                    f->bad_inputs = true;
    }
}

/* Variables._set: each value reference takes as many of the values as it has (an array its
 * elements), as far as they go. */
Status fmu_set(Fmu *f, const uint32_t vr[], size_t n, SlotKind kind, const char *type, const void *values,
               size_t n_values) {
    size_t at = 0;
    bool non_finite = false;
    for (size_t i = 0; i < n; i++) {
        const VarInfo *v = variable(vr[i]);
        size_t size = size_of(v);
        size_t k = at >= n_values ? 0 : (n_values - at < size ? n_values - at : size);
        non_finite = set_one(f, vr[i], v, kind, type, values, at, k) || non_finite;
        at += size;
    }
    if (f->bad_inputs || non_finite) /* else every input is as finite as it was */
        check_inputs(f);
    return STATUS_OK;
}

/* Fmi2Dialect.get_string: this FMU has no String variables. */
static void vr_list(Text *t, const uint32_t vr[], size_t n) {
    APPEND(t, "[");
    for (size_t i = 0; i < n; i++)
        APPEND(t, "{s}{d}", i ? ", " : "", (long long)(int32_t)vr[i]);
    APPEND(t, "]");
}

/* Fmi3Dialect.get_string says fmi3GetString, Fmi2Dialect.get_string getString. */
static const char *string_call(const char *fmi3, const char *fmi2) { return FMU_TABLES.fmi_version == 3 ? fmi3 : fmi2; }

Status fmu_get_string(Fmu *f, const uint32_t vr[], size_t n, const char *values[], size_t n_values) {
    Text t = {.len = 0};
    APPEND(&t, "{s}: value references ", string_call("fmi3GetString", "getString"));
    vr_list(&t, vr, n);
    APPEND(&t, ": this FMU has no String variables");
    fmu_log(f, STATUS_ERROR, t.text);
    for (size_t i = 0; i < n_values; i++)
        values[i] = "";
    return STATUS_OK;
}

Status fmu_set_string(Fmu *f, const uint32_t vr[], size_t n) {
    Text t = {.len = 0};
    APPEND(&t, "{s}: value references ", string_call("fmi3SetString", "setString"));
    vr_list(&t, vr, n);
    APPEND(&t, ": this FMU has no String variables; ignored");
    fmu_log(f, STATUS_ERROR, t.text);
    return STATUS_OK;
}

/* -- FMU states (state.py): one block, a header and the bytes of the instance's state ------- */
#define KEPT (FMU_MODEL.size - FMU_MODEL.scratch) /* the model's bytes a state holds: all but its scratch */

static size_t state_size(void) {
    return sizeof(FmuStateHeader) + FMU_TABLES.n_slots * sizeof(Slot) + KEPT;
}

static uint64_t token_hash(void) {
    uint64_t h = 14695981039346656037ULL; /* FNV-1a */
    for (const char *c = FMU_TABLES.token; *c; c++)
        h = (h ^ (unsigned char)*c) * 1099511628211ULL;
    return h;
}

static uint64_t layout(void) { return ((uint64_t)FMU_TABLES.n_slots << 32) ^ (uint64_t)KEPT; }

static Slot *state_slots(FmuStateHeader *s) { return (Slot *)(void *)((char *)s + sizeof(FmuStateHeader)); }

static void *state_model(FmuStateHeader *s) {
    return (char *)s + sizeof(FmuStateHeader) + FMU_TABLES.n_slots * sizeof(Slot);
}

static bool ours(const void *state) {
    const FmuStateHeader *s = state;
    return s != NULL && memcmp(s->magic, STATE_MAGIC, sizeof STATE_MAGIC) == 0 && s->size == state_size();
}

/* StateStore._get_fmu_state: a new state, or the one given written over. */
Status fmu_get_state(Fmu *f, void **state) {
    FmuStateHeader *s = ours(*state) ? *state : allocate(&f->host, state_size());
    if (s == NULL) {
        fmu_log(f, STATUS_ERROR, "getFMUstate: cannot allocate the state");
        return STATUS_ERROR;
    }
    memcpy(s->magic, STATE_MAGIC, sizeof STATE_MAGIC);
    s->size = state_size();
    s->token = token_hash();
    s->layout = layout();
    s->valid = true;
    s->invalid[0] = '\0';
    s->core = f->core;
    memcpy(state_slots(s), f->slots, FMU_TABLES.n_slots * sizeof(Slot));
    memcpy(state_model(s), f->model, KEPT);
    *state = s;
    return STATUS_OK;
}

/* Whether an instance of f's kind can be in mode m (co-simulation steps, Model Exchange has events). */
static bool mode_of_kind(const Fmu *f, Mode m) {
    if (m == MODE_STEPPING)
        return !f->model_exchange;
    return (m != MODE_EVENT && m != MODE_CONTINUOUS_TIME) || f->model_exchange;
}

/* StateStore._set_fmu_state: a state is taken whole, or not at all (then logged). */
Status fmu_set_state(Fmu *f, const void *state) {
    FmuStateHeader *s = (FmuStateHeader *)(uintptr_t)state;
    if (ours(s) && s->valid && !mode_of_kind(f, s->core.mode)) {
        fmu_log(f, STATUS_ERROR,
                f->model_exchange ? "setFMUstate: a state of a co-simulation instance; state not restored"
                                  : "setFMUstate: a state of a Model Exchange instance; state not restored");
        return STATUS_OK;
    }
    if (!ours(s) || !s->valid) {
        Text t = {.len = 0};
        APPEND(&t, "setFMUstate: not a state of this FMU ({q}); state not (fully) restored",
               ours(s) ? s->invalid : "no state of a native FMU");
        fmu_log(f, STATUS_ERROR, t.text);
        return STATUS_OK;
    }
    f->core = s->core;
    memcpy(f->slots, state_slots(s), FMU_TABLES.n_slots * sizeof(Slot));
    memcpy(f->model, state_model(s), KEPT);
    check_inputs(f);
    return STATUS_OK;
}

Status fmu_free_state(Fmu *f, void **state) {
    if (state && *state) {
        release(&f->host, *state);
        *state = NULL;
    }
    return STATUS_OK;
}

Status fmu_state_size(Fmu *f, const void *state, size_t *size) {
    (void)f;
    (void)state;
    *size = state_size();
    return STATUS_OK;
}

Status fmu_serialize_state(Fmu *f, const void *state, char bytes[], size_t size) {
    if (!ours(state) || size < state_size()) {
        fmu_log(f, STATUS_ERROR, ours(state) ? "serializeFMUstate: the buffer is smaller than the state's size"
                                             : "serializeFMUstate: not a state of this FMU");
        return STATUS_ERROR;
    }
    memcpy(bytes, state, state_size());
    return STATUS_OK;
}

/* Why the bytes of a state are no state of this FMU (NULL: they are): checked whole before any of
 * it is taken, as state._checked does. */
static const char *unreadable(const FmuStateHeader *s, size_t size, ModelError *err) {
    if (size != state_size() || memcmp(s->magic, STATE_MAGIC, sizeof STATE_MAGIC) != 0)
        return "cannot deserialize the FMU state: not the bytes of a native FMU's state of this size";
    if (s->token != token_hash() || s->layout != layout())
        return "cannot deserialize the FMU state: a state of another FMU or build";
    unsigned char valid, failed, first; /* bools from bytes: read as bytes */
    memcpy(&valid, &s->valid, 1);
    memcpy(&failed, &s->core.init_failed, 1);
    memcpy(&first, &s->core.time_from_first_step, 1);
    if (valid != 1 || failed > 1 || first > 1 || (unsigned)s->core.mode >= MODE_COUNT ||
        !memchr(s->core.init_error, 0, MODEL_MESSAGE_SIZE))
        return "cannot deserialize the FMU state: its mode or messages are no instance's";
    if (FMU_MODEL.check && FMU_MODEL.check(state_model((FmuStateHeader *)(uintptr_t)s), err))
        return err->message;
    return NULL;
}

/* Each Boolean's slot from bytes made a bool (any byte but 0 is true). */
static void booleans(Slot *slots) {
    for (size_t i = 0; i < FMU_TABLES.n_variables; i++) {
        const VarInfo *v = &FMU_TABLES.variables[i];
        if (v->kind == SLOT_BOOLEAN && v->causality != CAUSALITY_INDEPENDENT) {
            unsigned char byte;
            memcpy(&byte, &slots[v->slot], 1);
            slots[v->slot].boolean = byte != 0;
        }
    }
}

/* StateStore._fmu_state_from_bytes: a state, or one that says why it is none (never a failure). */
Status fmu_deserialize_state(Fmu *f, const char bytes[], size_t size, void **state) {
    FmuStateHeader *s = allocate(&f->host, state_size());
    if (s == NULL) {
        fmu_log(f, STATUS_ERROR, "deSerializeFMUstate: cannot allocate the state");
        return STATUS_ERROR;
    }
    ModelError err = {.kind = ERR_NONE, .message = ""};
    const char *why = size >= sizeof(FmuStateHeader) ? NULL : "cannot deserialize the FMU state: too few bytes";
    if (why == NULL) {
        memcpy(s, bytes, size < state_size() ? size : state_size());
        why = unreadable(s, size, &err);
    }
    if (why != NULL) {
        Text t = {.len = 0};
        APPEND(&t, "{s}", why);
        memset(s, 0, state_size());
        memcpy(s->invalid, t.text, t.len + 1 < sizeof s->invalid ? t.len + 1 : sizeof s->invalid - 1);
    }
    memcpy(s->magic, STATE_MAGIC, sizeof STATE_MAGIC);
    s->size = state_size();
    s->valid = why == NULL;
    booleans(state_slots(s));
    *state = s;
    return STATUS_OK;
}

/* -- Model Exchange (which the Python FMU has not): FmuExchange's functions under the state machine
 * of ALLOWED_ME; a refusal is logged and answered STATUS_ERROR, as the standard asks ------------ */
size_t fmu_n_states(void) { return FMU_MODEL.exchange ? FMU_MODEL.exchange->n_states : 0; }

size_t fmu_n_event_indicators(void) { return FMU_MODEL.exchange ? FMU_MODEL.exchange->n_indicators : 0; }

/* Why the model cannot be evaluated now (into t; false), or true: initialised, inputs finite. */
static bool evaluable(const Fmu *f, Text *t) {
    if (f->core.init_failed) {
        APPEND(t, "invalid parameters ({s})", f->core.init_error);
    } else if (f->bad_inputs) {
        APPEND(t, "input ");
        non_finite_inputs(f, t);
        APPEND(t, ": must be finite");
    } else {
        return true;
    }
    return false;
}

/* The checks of a Model Exchange call: allowed now, on n values where the FMU has `expected`
 * (SIZE_MAX: any), and, where `evaluate`, a model that can be evaluated. */
static bool me_allows(Fmu *f, Call call, size_t n, size_t expected, bool evaluate) {
    if (!allows(f, call))
        return false;
    Text t;
    EMPTY_TEXT(t);
    if (expected != SIZE_MAX && n != expected) {
        APPEND(&t, "{s}{s}: {d} values given, the FMU has {d}", f->prefix, call_name(call), (long long)n,
               (long long)expected);
    } else if (evaluate) {
        Text why;
        EMPTY_TEXT(why);
        if (evaluable(f, &why))
            return true;
        APPEND(&t, "{s}{s} at t = {r} s refused: {s}", f->prefix, call_name(call), f->core.time, why.text);
    } else {
        return true;
    }
    fmu_log(f, STATUS_ERROR, t.text);
    return false;
}

/* A model function's failure at the call `call`, logged. */
static Status failed(const Fmu *f, Call call, const ModelError *err) {
    Text t = {.len = 0};
    APPEND(&t, "{s}{s} at t = {r} s failed: {s}", f->prefix, call_name(call), f->core.time, err->message);
    fmu_log(f, STATUS_ERROR, t.text);
    return STATUS_ERROR;
}

static int derivatives(Fmu *f, double dx[], ModelError *err) {
    Text why;
    EMPTY_TEXT(why);
    if (!evaluable(f, &why))
        return model_fail(err, ERR_VALUE, "{s}", why.text);
    return FMU_MODEL.exchange->derivatives(f->model, f->slots, dx, err);
}

Status fmu_enter_event_mode(Fmu *f) {
    if (!allows(f, CALL_ENTER_EVENT_MODE))
        return STATUS_ERROR;
    f->core.mode = MODE_EVENT;
    return STATUS_OK;
}

Status fmu_new_discrete_states(Fmu *f, bool *more, bool *terminate, bool *nominals_changed, bool *values_changed) {
    *more = false, *terminate = false, *nominals_changed = false, *values_changed = false;
    if (!me_allows(f, CALL_NEW_DISCRETE_STATES, 0, SIZE_MAX, true)) {
        *terminate = f->core.mode == MODE_EVENT;
        return STATUS_ERROR;
    }
    ModelError err = {.kind = ERR_NONE, .message = ""};
    bool stop = false;
    if (FMU_MODEL.exchange->event(f->model, f->slots, values_changed, &stop, &err)) {
        *terminate = true;
        return failed(f, CALL_NEW_DISCRETE_STATES, &err);
    }
    if (stop) { /* the model cannot go on: as a step that is refused, with its message */
        Text t = {.len = 0};
        APPEND(&t, "event at t = {r} s: {s}; the simulation must end here", f->core.time, err.message);
        fmu_log(f, STATUS_ERROR, t.text);
        *terminate = true;
        f->wants_to_terminate = true;
    }
    return STATUS_OK;
}

Status fmu_enter_continuous_time_mode(Fmu *f) {
    if (!allows(f, CALL_ENTER_CONTINUOUS_TIME_MODE))
        return STATUS_ERROR;
    f->core.mode = MODE_CONTINUOUS_TIME;
    return STATUS_OK;
}

Status fmu_completed_integrator_step(Fmu *f, bool *enter_event_mode, bool *terminate) {
    *enter_event_mode = false, *terminate = false;
    if (!allows(f, CALL_COMPLETED_INTEGRATOR_STEP))
        return STATUS_ERROR;
    *enter_event_mode = FMU_MODEL.exchange->step_event(f->model);
    f->last_successful_time = f->core.time;
    return STATUS_OK;
}

Status fmu_set_time(Fmu *f, double time) {
    if (!allows(f, CALL_SET_TIME))
        return STATUS_ERROR;
    if (!isfinite(time)) {
        Text t = {.len = 0};
        APPEND(&t, "{s}SetTime: time = {r} s: must be finite; ignored", f->prefix, time);
        fmu_log(f, STATUS_ERROR, t.text);
        return STATUS_ERROR;
    }
    f->core.time = time;
    return STATUS_OK;
}

/* The states as the host sets them: each must be finite (else none is taken). */
Status fmu_set_continuous_states(Fmu *f, const double x[], size_t n) {
    if (!me_allows(f, CALL_SET_CONTINUOUS_STATES, n, fmu_n_states(), false))
        return STATUS_ERROR;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i])) {
            Text t = {.len = 0};
            APPEND(&t, "{s}SetContinuousStates: state {d} = {r}: must be finite; no state set", f->prefix,
                   (long long)i, x[i]);
            fmu_log(f, STATUS_ERROR, t.text);
            return STATUS_ERROR;
        }
    ModelError err = {.kind = ERR_NONE, .message = ""};
    if (FMU_MODEL.exchange->set_states(f->model, f->slots, x, &err))
        return failed(f, CALL_SET_CONTINUOUS_STATES, &err);
    return STATUS_OK;
}

Status fmu_get_derivatives(Fmu *f, double dx[], size_t n) {
    if (!me_allows(f, CALL_GET_DERIVATIVES, n, fmu_n_states(), true))
        return STATUS_ERROR;
    ModelError err = {.kind = ERR_NONE, .message = ""};
    if (FMU_MODEL.exchange->derivatives(f->model, f->slots, dx, &err))
        return failed(f, CALL_GET_DERIVATIVES, &err);
    return STATUS_OK;
}

Status fmu_get_event_indicators(Fmu *f, double z[], size_t n) {
    if (!me_allows(f, CALL_GET_EVENT_INDICATORS, n, fmu_n_event_indicators(), true))
        return STATUS_ERROR;
    ModelError err = {.kind = ERR_NONE, .message = ""};
    if (FMU_MODEL.exchange->indicators(f->model, f->slots, z, &err))
        return failed(f, CALL_GET_EVENT_INDICATORS, &err);
    return STATUS_OK;
}

Status fmu_get_continuous_states(Fmu *f, double x[], size_t n) {
    if (!me_allows(f, CALL_GET_CONTINUOUS_STATES, n, fmu_n_states(), false))
        return STATUS_ERROR;
    FMU_MODEL.exchange->get_states(f->model, x);
    return STATUS_OK;
}

Status fmu_get_nominals(Fmu *f, double x[], size_t n) {
    if (!me_allows(f, CALL_GET_NOMINALS, n, fmu_n_states(), false))
        return STATUS_ERROR;
    FMU_MODEL.exchange->nominals(f->model, x);
    return STATUS_OK;
}
