/* tables.h: what the generated variable tables of a native FMU hold (ballplate/fmu/ctables.py
 * writes them at build time, from the model description of the pythonfmu FMU and the model's
 * declarations: no table is typed by hand).
 *
 * Every FMU variable has one or more slots (an FMI 3.0 array one per element), in the order of the
 * model description. A slot holds the value as the host set it (as the Python FMU's attribute
 * does); the generated build_* functions make the model's parameter sets from the slots and check
 * them as declared.check does, read_* make its inputs, publish_* write its outputs.
 */
#ifndef BALLPLATE_TABLES_H
#define BALLPLATE_TABLES_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef union {
    double real;       /* Real, Float64 */
    int64_t integer;   /* Integer, Int32 (an Integer the host sets is an int32; int64 holds every one) */
    uint64_t unsigned_; /* UInt64 (FMI 3.0 only: a seed) */
    bool boolean;      /* Boolean */
} Slot;

/* SLOT_INT64: no variable has it; the kind of FMI 3.0's Int64 calls, which every value reference refuses. */
typedef enum { SLOT_REAL, SLOT_INTEGER, SLOT_UNSIGNED, SLOT_BOOLEAN, SLOT_INT64 } SlotKind;

/* CAUSALITY_LOCAL: a state's derivative (Model Exchange), which the core computes when it is read. */
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT, CAUSALITY_INDEPENDENT, CAUSALITY_LOCAL } Causality;

typedef struct {
    const char *name;      /* as in the model description */
    uint32_t vr;           /* value reference */
    SlotKind kind;
    const char *type_name; /* the FMI type's name: "Real", "Integer", "Boolean"; "Float64", "Int32", ... */
    Causality causality;
    uint16_t slot;  /* its first slot (an independent variable, FMI 3.0's time, has none: 0) */
    uint16_t count; /* slots: 1, or an array's elements */
} VarInfo;

typedef struct {
    const char *model_identifier;
    const char *token; /* FMI 2.0 guid, FMI 3.0 instantiationToken */
    int fmi_version;   /* 2 or 3 */
    const VarInfo *variables;
    size_t n_variables;
    const Slot *starts; /* the start value of every slot */
    size_t n_slots;
} FmuTables;

#endif /* BALLPLATE_TABLES_H */
