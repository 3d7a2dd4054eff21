/* The Python that a pythonfmu FMU runs in, for hosts of any kind (linux64).
 *
 * pythonfmu's wrapper library runs the FMU's Python code but does not link libpython: a host not
 * written in Python cannot load it. pyhost finds a Python, loads and starts it, loads the wrapper
 * and makes the process exit safe. The FMI entry points (fmi2.c, fmi3.c) forward to the wrapper.
 */
#ifndef BALLPLATE_PYHOST_H
#define BALLPLATE_PYHOST_H

#include "pyhost_common.h" /* how a message reaches the host's logger: pyhost_report, PYHOST_INFO, ... */

/* The wrapper's dlopen handle, with a usable Python in the process; NULL after reporting why
 * (one error naming what was tried and how to fix it). Safe to call again: once it succeeds, it
 * returns the same handle. */
void *pyhost_wrapper(pyhost_report report, void *context);

/* One line saying which Python runs the FMU (after pyhost_wrapper succeeded). */
const char *pyhost_choice(void);

#endif
