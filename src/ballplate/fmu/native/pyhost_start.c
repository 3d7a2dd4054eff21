/* The Python already in the process, and starting one (see pyhost.c for which):
 * - a libpython is found among the process's libraries (or an interpreter in the host's
 *   executable), and made global if the host loaded it privately, so that the wrapper finds it;
 * - a chosen libpython (loaded with RTLD_GLOBAL by pyhost.c) is started on a thread of this library,
 *   with its program name set to that executable, so that its home and site-packages, a virtual
 *   environment's too, are that Python's whatever the host's PATH, and without Python's signal
 *   handlers (the host keeps its Ctrl-C);
 * - the self-contained kind's own runtime (binaries/PLATFORM/python/, runtime.c) is started the same
 *   way, after checking that this system's glibc is at least the one the runtime was built against
 *   and loading the libraries its extension modules need;
 * - at process exit the interpreter started here is finalised on the thread that started it.
 */
#define _GNU_SOURCE
#include "pyhost_internal.h"

#include <dirent.h>
#include <dlfcn.h>
#include <gnu/libc-version.h>
#include <link.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

/* The interpreter started by this library: its thread starts and finalises it. */
static struct {
    pthread_mutex_t lock;
    pthread_cond_t changed;
    enum { NOT_STARTED, RUNNING, STOP_REQUESTED, STOPPED, FAILED } state;
    pthread_t thread;
    pid_t pid;
    cpython_t api;
    wchar_t *program;
    void *lib;
    char home[PATH_MAX], zip[PATH_MAX + 32], dynload[PATH_MAX + 32]; /* the FMU's own runtime, if started */
    char why[400];
} own = {PTHREAD_MUTEX_INITIALIZER, PTHREAD_COND_INITIALIZER, NOT_STARTED, 0, 0, {0}, NULL, NULL, "", "", "", ""};

const char *pyhost_start_failure(void) { return own.why; }

/* -- the Python in this process ----------------------------------------------------------- */

static int find_libpython(struct dl_phdr_info *info, size_t size, void *found)
{
    (void)size;
    const char *name = info->dlpi_name ? info->dlpi_name : "";
    const char *base = strrchr(name, '/') ? strrchr(name, '/') + 1 : name;
    if (strncmp(base, "libpython3", 10) == 0 && strstr(base, ".so")) {
        pyhost_put(found, PATH_MAX, "%s", name);
        return 1;
    }
    return 0;
}

void *pyhost_python_in_process(char *name, size_t size)
{
    char found[PATH_MAX] = "";
    dl_iterate_phdr(find_libpython, found);
    if (found[0]) {
        pyhost_put(name, size, "%s", found);
        return dlopen(found, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
    }
    pyhost_put(name, size, "the host executable");
    return dlsym(RTLD_DEFAULT, "Py_IsInitialized") ? RTLD_DEFAULT : NULL;
}

int pyhost_resolve(void *lib, cpython_t *api, char *missing, size_t size)
{
    const pyhost_symbol table[] = {
        {"Py_IsInitialized", (void **)&api->IsInitialized}, {"Py_GetVersion", (void **)&api->GetVersion},
        {"Py_SetProgramName", (void **)&api->SetProgramName}, {"Py_DecodeLocale", (void **)&api->DecodeLocale},
        {"Py_InitializeEx", (void **)&api->InitializeEx}, {"PyEval_SaveThread", (void **)&api->SaveThread},
        {"PyEval_RestoreThread", (void **)&api->RestoreThread}, {"Py_FinalizeEx", (void **)&api->FinalizeEx},
    };
    return pyhost_lookup(lib, table, PYHOST_COUNT(table), ", ", missing, size) ? -1 : 0;
}

/* -- the interpreter's thread ------------------------------------------------------------- */

static void *python_thread(void *unused)
{
    (void)unused;
    int started = 1;
#ifdef PYHOST_RUNTIME
    if (own.home[0])
        started = pyhost_runtime_initialize(own.lib, own.home, own.zip, own.dynload, own.why, sizeof own.why) == 0;
    else
#endif
    {
        if (own.program) own.api.SetProgramName(own.program);
        own.api.InitializeEx(0); /* 0: no signal handlers of Python's in the host */
    }
    void *main_state = started ? own.api.SaveThread() : NULL;
    pthread_mutex_lock(&own.lock);
    own.state = started ? RUNNING : FAILED;
    pthread_cond_broadcast(&own.changed);
    if (!started) {
        pthread_mutex_unlock(&own.lock);
        return NULL;
    }
    while (own.state != STOP_REQUESTED) pthread_cond_wait(&own.changed, &own.lock);
    pthread_mutex_unlock(&own.lock);
    own.api.RestoreThread(main_state);
    own.api.FinalizeEx();
    pthread_mutex_lock(&own.lock);
    own.state = STOPPED;
    pthread_cond_broadcast(&own.changed);
    pthread_mutex_unlock(&own.lock);
    return NULL;
}

int pyhost_start_python(void *lib, const char *exe, char *why, size_t size)
{
    char missing[300];
    if (pyhost_resolve(lib, &own.api, missing, sizeof missing) != 0) {
        pyhost_put(why, size, "its libpython lacks %s", missing);
        return -1;
    }
    own.program = exe ? own.api.DecodeLocale(exe, NULL) : NULL; /* kept until the process ends */
    own.lib = lib;
    own.pid = getpid();
    int rc = pthread_create(&own.thread, NULL, python_thread, NULL);
    if (rc != 0) {
        pyhost_put(why, size, "cannot start a thread for it (%s)", strerror(rc));
        return -1;
    }
    pthread_mutex_lock(&own.lock);
    while (own.state != RUNNING && own.state != FAILED) pthread_cond_wait(&own.changed, &own.lock);
    int failed = own.state == FAILED;
    pthread_mutex_unlock(&own.lock);
    if (failed) {
        pthread_join(own.thread, NULL);
        pyhost_put(why, size, "%s", own.why);
        return -1;
    }
    return 0;
}

void pyhost_stop_python(void)
{
    if (own.pid != getpid()) return; /* not started here (or a forked child: no thread of ours) */
    pthread_mutex_lock(&own.lock);
    if (own.state == RUNNING) {
        own.state = STOP_REQUESTED;
        pthread_cond_broadcast(&own.changed);
        while (own.state != STOPPED) pthread_cond_wait(&own.changed, &own.lock);
        pthread_mutex_unlock(&own.lock);
        pthread_join(own.thread, NULL);
        return;
    }
    pthread_mutex_unlock(&own.lock);
}

/* -- the FMU's own runtime ---------------------------------------------------------------- */

#ifdef PYHOST_RUNTIME
/* dlopen every shared library in dir (the extension modules' own libraries, for their DT_NEEDED to
 * find; PYHOST_MAX_LIBRARIES at most), retrying those that need another one of them; 0, else -1 with
 * the first failure in why. */
static int preload_libraries(const char *dir, char *why, size_t size)
{
    DIR *d = opendir(dir);
    if (!d) return 0; /* none to load */
    static char names[PYHOST_MAX_LIBRARIES][PATH_MAX];
    int n = 0, done[PYHOST_MAX_LIBRARIES] = {0};
    for (struct dirent *e = readdir(d); e && n < PYHOST_MAX_LIBRARIES; e = readdir(d))
        if (e->d_name[0] != '.') pyhost_put(names[n++], PATH_MAX, "%s/%s", dir, e->d_name);
    closedir(d);
    int left = n;
    for (int pass = 0; pass < n && left > 0; pass++)
        for (int i = 0; i < n; i++)
            if (!done[i] && dlopen(names[i], RTLD_NOW | RTLD_LOCAL)) done[i] = 1, left--;
    for (int i = 0; i < n; i++)
        if (!done[i]) {
            void *again = dlopen(names[i], RTLD_NOW | RTLD_LOCAL);
            pyhost_put(why, size, "cannot load %s: %s", names[i], again ? "?" : dlerror());
            return -1;
        }
    return 0;
}

int pyhost_start_own_runtime(const char *self_path, char *choice, size_t choice_size, pyhost_report report,
                             void *context)
{
    static char lib_path[PATH_MAX + 64];
    char why[600];
    int major = 0, minor = 0;
    if (own.state == FAILED) /* once is enough: a half-started interpreter is not started again */
        return pyhost_fail(report, context, "ballplate: this FMU's Python runtime (%s) did not start: %s", own.home,
                           own.why);
    const char *glibc = gnu_get_libc_version();
    if (sscanf(glibc, "%d.%d", &major, &minor) != 2 || major < PYHOST_GLIBC_MAJOR ||
        (major == PYHOST_GLIBC_MAJOR && minor < PYHOST_GLIBC_MINOR))
        return pyhost_fail(report, context, "ballplate: this FMU's Python runtime needs glibc %d.%d or newer, and "
                           "this system has glibc %s. Run it on a newer Linux, or build the FMU on a system with this "
                           "glibc.", PYHOST_GLIBC_MAJOR, PYHOST_GLIBC_MINOR, glibc);
    const char *slash = strrchr(self_path, '/');
    if (!slash)
        return pyhost_fail(report, context, "ballplate: cannot tell where this FMU's binary is (dladdr gave '%s')",
                           self_path);
    pyhost_put(own.home, sizeof own.home, "%.*s/%s", (int)(slash - self_path), self_path, PYHOST_RUNTIME);
    pyhost_put(own.zip, sizeof own.zip, "%s/%s", own.home, PYHOST_RUNTIME_ZIP);
    pyhost_put(own.dynload, sizeof own.dynload, "%s/lib-dynload", own.home);
    pyhost_put(lib_path, sizeof lib_path, "%s/libs", own.home);
    if (preload_libraries(lib_path, why, sizeof why) != 0)
        return pyhost_fail(report, context, "ballplate: cannot load the libraries of this FMU's Python runtime: %s",
                           why);
    pyhost_put(lib_path, sizeof lib_path, "%s/%s", own.home, PYHOST_RUNTIME_LIB);
    void *lib = dlopen(lib_path, RTLD_NOW | RTLD_GLOBAL);
    if (!lib)
        return pyhost_fail(report, context, "ballplate: cannot load this FMU's Python runtime %s: %s", lib_path,
                           dlerror());
    if (pyhost_start_python(lib, NULL, why, sizeof why) != 0)
        return pyhost_fail(report, context, "ballplate: cannot start this FMU's Python runtime (%s): %s", own.home,
                           why);
    const char *version = own.api.GetVersion();
    pyhost_put(choice, choice_size, "ballplate: started the Python runtime this FMU carries (%s, Python %.*s)",
               own.home, (int)strcspn(version, " "), version);
    return 0;
}
#endif
