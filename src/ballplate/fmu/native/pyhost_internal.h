/* What the three files of pyhost share (pyhost.h is what the rest of the loader sees):
 * - pyhost.c: the entry path (pyhost_wrapper): the locks, which Python to use, pythonfmu's wrapper
 *   and the process exit;
 * - pyhost_find.c: finding a Python of the host (each candidate asked in a child process);
 * - pyhost_start.c: the Python already in the process, and starting one on a thread of this library
 *   (the FMU's own runtime too, after its glibc check).
 * Each .c file defines _GNU_SOURCE before it includes this header. Their messages are pyhost_common.h's
 * (pyhost_put, pyhost_append, pyhost_fail), the leaf all the loader's files share.
 */
#ifndef BALLPLATE_PYHOST_INTERNAL_H
#define BALLPLATE_PYHOST_INTERNAL_H

#include "pyhost.h"

#include <limits.h>
#include <stddef.h>
#include <wchar.h>

#ifndef PYHOST_BUILD_PYTHON
#define PYHOST_BUILD_PYTHON "" /* the build's sys.executable, set by `ballplate build` */
#endif
#ifndef PYHOST_MIN_MINOR
#define PYHOST_MIN_MINOR 11 /* Python 3.PYHOST_MIN_MINOR or newer */
#endif
#ifndef PYHOST_ENV
#define PYHOST_ENV "BALLPLATE_PYTHON" /* names the user's choice of Python */
#endif
#ifndef PYHOST_WRAPPER_SUFFIX
#define PYHOST_WRAPPER_SUFFIX ".pythonfmu.so" /* pythonfmu's wrapper: MODEL.pythonfmu.so beside MODEL.so */
#endif
#if defined(PYHOST_RUNTIME) && !defined(PYHOST_RUNTIME_LIB)
#error "PYHOST_RUNTIME needs PYHOST_RUNTIME_LIB, PYHOST_RUNTIME_ZIP, PYHOST_GLIBC_MAJOR and PYHOST_GLIBC_MINOR"
#endif
/* How many libraries of the runtime's libs/ are loaded at most: no default here, so that its one
 * home is fmu/runtime.py (MAX_LIBRARIES, which refuses a runtime needing more). */
#if defined(PYHOST_RUNTIME) && !defined(PYHOST_MAX_LIBRARIES)
#error "PYHOST_RUNTIME needs PYHOST_MAX_LIBRARIES (fmu/runtime.py's MAX_LIBRARIES, passed by native.RuntimeSettings)"
#endif

/* -- finding a Python of the host (pyhost_find.c) ----------------------------------------- */

/* What a child process of a candidate Python printed about itself. */
typedef struct {
    char executable[PATH_MAX];
    char libpython[PATH_MAX];
    int major, minor;
    char problem[600]; /* why it cannot run the FMU; empty if it can */
} python_t;

/* The first usable candidate (and of the version 3.minor if minor >= 0) into chosen, where it was
 * found into where; 0 if found, else -1 with every attempt listed in tried. Under load_lock. */
int pyhost_choose(int minor, python_t *chosen, char *where, size_t where_size, char *tried, size_t tried_size);

/* -- the Python in the process, and starting one (pyhost_start.c) ------------------------- */

/* The CPython functions used, by name from the loaded libpython. */
typedef struct {
    int (*IsInitialized)(void);
    const char *(*GetVersion)(void);
    void (*SetProgramName)(const wchar_t *);
    wchar_t *(*DecodeLocale)(const char *, size_t *);
    void (*InitializeEx)(int);
    void *(*SaveThread)(void);
    void (*RestoreThread)(void *);
    int (*FinalizeEx)(void);
} cpython_t;

/* A handle on the libpython already in the process (made global if the host loaded it
 * privately), RTLD_DEFAULT for an interpreter linked into the host's executable, or NULL; its
 * name (a path, or "the host executable") into name. */
void *pyhost_python_in_process(char *name, size_t size);

/* api's functions from lib; 0, else -1 with the missing ones named in missing. */
int pyhost_resolve(void *lib, cpython_t *api, char *missing, size_t size);

/* Start the interpreter of lib (program name exe, or none) on a thread of ours; 0, else -1 with
 * why. */
int pyhost_start_python(void *lib, const char *exe, char *why, size_t size);

/* Why the FMU's own runtime did not start (empty if it did not fail). */
const char *pyhost_start_failure(void);

/* At process exit: finalise the interpreter started here, on the thread that started it (nothing if
 * none was, or in a forked child). */
void pyhost_stop_python(void);

#ifdef PYHOST_RUNTIME
/* Start the Python runtime this FMU carries (binaries/PLATFORM/PYHOST_RUNTIME/ beside self_path,
 * this library); 0 with the line saying so in choice, else -1 after reporting why. */
int pyhost_start_own_runtime(const char *self_path, char *choice, size_t choice_size, pyhost_report report,
                             void *context);

/* runtime.c: start lib's interpreter isolated and homed at home; 0, else -1 with why. */
int pyhost_runtime_initialize(void *lib, const char *home, const char *zip, const char *dynload, char *why,
                              size_t size);
#endif

#endif
