/* What fmi2.c and fmi3.c share: pythonfmu's (or pythonfmu3's) wrapper, loaded by pyhost, with its
 * FMI functions looked up once for the process; and the log category of each pyhost level.
 */
#ifndef BALLPLATE_WRAPPER_H
#define BALLPLATE_WRAPPER_H

#include <stddef.h>

#include "pyhost.h"

/* The log category of a message of each pyhost level: logAll, logStatusWarning, logStatusError. */
extern const char *const wrapper_category[3];

/* Looks up every function of the wrapper lib with wrapper_symbol, into the caller's table. */
typedef void (*wrapper_resolve)(void *lib, char *missing, size_t size);

/* The address of `name` in the wrapper lib; NULL after adding " name" to missing (size bytes). */
void *wrapper_symbol(void *lib, const char *name, char *missing, size_t size);

/* 1 when the process has a Python and the wrapper (pyhost_wrapper) and resolve has found all the
 * wrapper's functions (looked up once, the first time); else 0 after reporting why, the functions
 * missing named as those of `runtime`'s wrapper (pythonfmu, pythonfmu3). */
int wrapper_ready(const char *runtime, wrapper_resolve resolve, pyhost_report report, void *context);

#endif
