/* What fmi2.c and fmi3.c share: pythonfmu's (or pythonfmu3's) wrapper, loaded by pyhost, with its
 * FMI functions looked up once for the process; and the log category of each pyhost level.
 */
#ifndef BALLPLATE_WRAPPER_H
#define BALLPLATE_WRAPPER_H

#include <stddef.h>

#include "pyhost.h"

/* The log category of a message of each pyhost level: logAll, logStatusWarning, logStatusError. */
extern const char *const wrapper_category[3];

/* 1 when the process has a Python and the wrapper (pyhost_wrapper) and the wrapper has all the n
 * functions of table (looked up once, the first time, into their slots); else 0 after reporting why,
 * the functions missing named as those of `runtime`'s wrapper (pythonfmu, pythonfmu3). */
int wrapper_ready(const char *runtime, const pyhost_symbol *table, size_t n, pyhost_report report, void *context);

#endif
