/* The Python that a pythonfmu FMU runs in, for hosts of any kind (linux64). See pyhost.h; this file
 * is the entry path (pyhost_wrapper), pyhost_find.c finds a Python of the host, pyhost_start.c
 * starts one (pyhost_internal.h: what the three share).
 *
 * - A process that already has Python (a Python host: fmpy, libcosimpy; or a host that embeds
 *   Python) is left alone: one libpython per process, never two. Its libpython is made global if
 *   the host loaded it privately, so that the wrapper finds it.
 * - Otherwise, if $BALLPLATE_PYTHON is set (a python executable or a libpython path), that Python
 *   and nothing else is used.
 * - Otherwise the self-contained kind (PYHOST_RUNTIME defined) starts the Python runtime it carries
 *   (binaries/PLATFORM/python/: its libpython, standard-library zip, extension modules and their
 *   libraries; runtime.c), isolated from the host's environment and homed there, after checking
 *   that this system's glibc is at least the one the runtime was built against.
 * - The host-Python kind chooses one: the interpreter the FMU was built with (PYHOST_BUILD_PYTHON,
 *   compiled in by `ballplate build`), then python3 on PATH, then /usr/local/bin/python3 and
 *   /usr/bin/python3. Each is asked in a child process for its version and its shared libpython.
 * - A chosen libpython is loaded with RTLD_GLOBAL and started on a thread of this library (with its
 *   program name set to that executable, so that its home and site-packages, a virtual
 *   environment's too, are that Python's whatever the host's PATH), without Python's signal
 *   handlers (the host keeps its Ctrl-C).
 * Nothing here keeps large buffers on the caller's stack: hosts call from threads with small stacks.
 * - Then pythonfmu's wrapper, shipped beside this library as NAME.pythonfmu.so, is loaded.
 * - At process exit, before the wrapper's static destructors (C atexit handlers run last in, first
 *   out, and ours is registered after the wrapper is loaded), the wrapper's interpreter handle is
 *   emptied (pythonfmu 0.7.0 otherwise resets a destroyed std::shared_ptr: a use-after-free) and
 *   the interpreter started here is finalised on the thread that started it.
 * This library is linked with -z nodelete, like the wrapper (GNU_UNIQUE symbols): a host that
 * closes and reopens it gets the same, still initialised library back.
 */
#define _GNU_SOURCE
#include "pyhost_internal.h"

#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;
static char self_path[PATH_MAX]; /* this library, absolute */
static void *wrapper;            /* pythonfmu's wrapper, once loaded */
static void (*finalize_wrapper)(void);
static int python_ready, exit_registered;
static char choice[2 * PATH_MAX + 200];

__attribute__((constructor)) static void remember_self_path(void)
{
    Dl_info info;
    if (!dladdr((void *)&pyhost_wrapper, &info) || !info.dli_fname || !realpath(info.dli_fname, self_path))
        self_path[0] = '\0';
}

const char *pyhost_choice(void) { return choice; }

/* -- which Python ------------------------------------------------------------------------ */

static int fail_no_python(pyhost_report report, void *context, const char *tried)
{
    return pyhost_fail(report, context, "ballplate: no Python found to run this FMU (it needs Python 3.%d or newer "
                       "and its shared libpython). Tried:%s\nTo fix it: set %s to a python3 executable (for example a "
                       "virtual environment's bin/python), or to that Python's libpython3.X.so; or install a Python "
                       "3.%d+ with a shared libpython (or use the self-contained kind of FMU, which needs no Python).",
                       PYHOST_MIN_MINOR, tried, PYHOST_ENV, PYHOST_MIN_MINOR);
}

/* Make sure the process has a usable, running Python; 0 if so (choice says which), else -1. */
static int prepare_python(pyhost_report report, void *context)
{
    /* static, not on the caller's (maybe small) stack: only one thread is here at a time (load_lock) */
    static char name[PATH_MAX], why[400], where[PATH_MAX + 40], tried[PYHOST_MESSAGE_SIZE / 2];
    static python_t py;
    tried[0] = '\0';
    void *lib = pyhost_python_in_process(name, sizeof name);
    if (lib) {
        cpython_t api;
        int major = 0, minor = 0;
        if (pyhost_resolve(lib, &api, why, sizeof why) != 0 || sscanf(api.GetVersion(), "%d.%d", &major, &minor) != 2)
            return pyhost_fail(report, context, "ballplate: this process has a Python (%s) that cannot be used: it "
                               "lacks %s", name, why);
        if (major != 3 || minor < PYHOST_MIN_MINOR)
            return pyhost_fail(report, context, "ballplate: this process already has Python %d.%d (%s), and this "
                               "FMU needs Python 3.%d or newer; one process cannot hold two Pythons. Run the FMU in a "
                               "host process without Python, or with Python 3.%d or newer.", major, minor, name,
                               PYHOST_MIN_MINOR, PYHOST_MIN_MINOR);
        /* an FMU's own runtime that did not start (or is being started by another FMU's loader on
         * another thread, which the process-wide lock rules out): never start it a second way */
        if (!api.IsInitialized() && strstr(name, "/binaries/") && strstr(name, "/python/libpython"))
            return pyhost_fail(report, context, "ballplate: the Python runtime of an FMU in this process (%s) did "
                               "not start%s%s; this FMU cannot run in this process", name,
                               pyhost_start_failure()[0] ? ": " : "", pyhost_start_failure());
        if (api.IsInitialized()) {
            pyhost_put(choice, sizeof choice, "ballplate: running in the Python already in this process (%d.%d, %s)",
                       major, minor, name);
            return 0;
        }
        /* loaded but not started (a preloaded libpython): start it with the home of a Python of its version */
        if (pyhost_choose(minor, &py, where, sizeof where, tried, sizeof tried) != 0)
            return fail_no_python(report, context, tried);
        if (pyhost_start_python(lib, py.executable, why, sizeof why) != 0)
            return pyhost_fail(report, context, "ballplate: cannot start the Python in this process (%s): %s", name,
                               why);
        pyhost_put(choice, sizeof choice, "ballplate: started the libpython already in this process (%s) as %s "
                   "(%s)", name, py.executable, where);
        return 0;
    }
#ifdef PYHOST_RUNTIME
    const char *user = getenv(PYHOST_ENV);
    if (!user || !user[0]) return pyhost_start_own_runtime(self_path, choice, sizeof choice, report, context);
#endif
    if (pyhost_choose(-1, &py, where, sizeof where, tried, sizeof tried) != 0)
        return fail_no_python(report, context, tried);
    lib = dlopen(py.libpython, RTLD_NOW | RTLD_GLOBAL);
    if (!lib)
        return pyhost_fail(report, context, "ballplate: cannot load %s of %s (%s): %s", py.libpython, py.executable,
                           where, dlerror());
    if (pyhost_start_python(lib, py.executable, why, sizeof why) != 0)
        return pyhost_fail(report, context, "ballplate: cannot start Python %d.%d from %s: %s", py.major, py.minor,
                           py.libpython, why);
    pyhost_put(choice, sizeof choice, "ballplate: started Python %d.%d of %s (%s), libpython %s", py.major, py.minor,
               py.executable, where, py.libpython);
    return 0;
}

/* -- the wrapper and the exit ------------------------------------------------------------- */

static void at_exit(void)
{
    if (finalize_wrapper) finalize_wrapper(); /* empty pythonfmu's handle before its destructors run */
    pyhost_stop_python();                     /* the interpreter started here, on its thread */
}

static void *load_wrapper(pyhost_report report, void *context)
{
    char path[PATH_MAX + 32];
    size_t n = strlen(self_path);
    if (n < 4 || strcmp(self_path + n - 3, ".so") != 0) {
        pyhost_fail(report, context, "ballplate: cannot tell where this FMU's binary is (dladdr gave '%s')",
                    self_path);
        return NULL;
    }
    pyhost_put(path, sizeof path, "%.*s%s", (int)(n - 3), self_path, PYHOST_WRAPPER_SUFFIX);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        pyhost_fail(report, context, "ballplate: cannot load pythonfmu's wrapper %s: %s", path, dlerror());
        return NULL;
    }
    /* NULL for a wrapper without it (pythonfmu 0.7.0 and pythonfmu3 0.3.4 have it): nothing to empty */
    finalize_wrapper = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
    if (!exit_registered && atexit(at_exit) == 0) exit_registered = 1; /* after the wrapper's destructors */
    return lib;
}

/* A lock for the whole process, not only this library: the loaders of two FMUs (each its own copy
 * of this file) must not start Pythons at the same time from two host threads. An abstract UNIX
 * socket name holds it (bound by one socket at a time, gone when that socket closes, nothing on
 * disk); the descriptor to close, or -1 if no lock could be had (then this library's lock alone). */
static int lock_process(void)
{
    int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return -1;
    struct sockaddr_un address = {.sun_family = AF_UNIX};
    int n = snprintf(address.sun_path + 1, sizeof address.sun_path - 1, "ballplate-pyhost-%ld", (long)getpid());
    socklen_t size = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + (size_t)n);
    for (int tries = 0; tries < 600000; tries++) { /* 10 min at most, then go on with this library's lock */
        if (bind(fd, (struct sockaddr *)&address, size) == 0) return fd;
        if (errno != EADDRINUSE) break;
        struct timespec pause = {0, 1000000}; /* 1 ms */
        nanosleep(&pause, NULL);
    }
    close(fd);
    return -1;
}

void *pyhost_wrapper(pyhost_report report, void *context)
{
    pthread_mutex_lock(&load_lock);
    if (!wrapper) {
        int process_lock = lock_process();
        if (python_ready || prepare_python(report, context) == 0) {
            python_ready = 1;
            wrapper = load_wrapper(report, context);
        }
        if (process_lock >= 0) close(process_lock);
    }
    void *result = wrapper;
    pthread_mutex_unlock(&load_lock);
    return result;
}
