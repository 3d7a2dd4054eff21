/* The Python that a pythonfmu FMU runs in, for hosts of any kind (linux64). See pyhost.h.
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
#include "pyhost.h"

#include <dirent.h>
#include <dlfcn.h>
#include <gnu/libc-version.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <link.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <stddef.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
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
#ifdef PYHOST_RUNTIME
#ifndef PYHOST_RUNTIME_LIB
#error "PYHOST_RUNTIME needs PYHOST_RUNTIME_LIB, PYHOST_RUNTIME_ZIP, PYHOST_GLIBC_MAJOR and PYHOST_GLIBC_MINOR"
#endif
int pyhost_runtime_initialize(void *lib, const char *home, const char *zip, const char *dynload, char *why,
                              size_t size); /* runtime.c */
#endif
#define QUERY_SECONDS 60
#define MESSAGE_SIZE 8192

extern char **environ;

/* What a child process of a candidate Python printed about itself (see QUERY). */
typedef struct {
    char executable[PATH_MAX];
    char libpython[PATH_MAX];
    int major, minor;
    char problem[600]; /* why it cannot run the FMU; empty if it can */
} python_t;

/* Run by each candidate: written for any Python, so that an old one can still say its version. */
static const char QUERY[] =
    "import sys, os\n"
    "if sys.path and sys.path[0] == '': del sys.path[0]\n"
    "w = sys.stdout.write\n"
    "w('version=%d.%d\\n' % tuple(sys.version_info[:2]))\n"
    "w('executable=%s\\n' % sys.executable)\n"
    "try:\n"
    "    import sysconfig\n"
    "    v = sysconfig.get_config_var\n"
    "    names = [n for n in (v('INSTSONAME'), v('LDLIBRARY')) if n and '.so' in n]\n"
    "    dirs = [d for d in (v('LIBDIR'), os.path.join(v('LIBDIR') or '', v('MULTIARCH') or ''), v('LIBPL'),\n"
    "                        os.path.join(getattr(sys, 'base_prefix', sys.prefix), 'lib')) if d]\n"
    "    found = [os.path.join(d, n) for d in dirs for n in names if os.path.isfile(os.path.join(d, n))]\n"
    "    if found: w('libpython=%s\\n' % found[0])\n"
    "except Exception as e:\n"
    "    w('libpython-error=%s\\n' % e)\n";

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

static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;
static char self_path[PATH_MAX]; /* this library, absolute */
static void *wrapper;            /* pythonfmu's wrapper, once loaded */
static void (*finalize_wrapper)(void);
static int python_ready, exit_registered;
static char choice[2 * PATH_MAX + 200];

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

__attribute__((constructor)) static void remember_self_path(void)
{
    Dl_info info;
    if (!dladdr((void *)&pyhost_wrapper, &info) || !info.dli_fname || !realpath(info.dli_fname, self_path))
        self_path[0] = '\0';
}

const char *pyhost_choice(void) { return choice; }

/* snprintf into buffer, truncating long paths silently (messages, not data). */
__attribute__((format(printf, 3, 4))) static void put(char *buffer, size_t size, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(buffer, size, format, args);
    va_end(args);
}

/* put at the end of what buffer holds. */
__attribute__((format(printf, 3, 4))) static void append(char *buffer, size_t size, const char *format, ...)
{
    size_t used = strlen(buffer);
    if (used + 1 >= size) return;
    va_list args;
    va_start(args, format);
    vsnprintf(buffer + used, size - used, format, args);
    va_end(args);
}

/* Report the error `format` says through the host's logger; -1 (for `return fail(...)`). Under
 * load_lock, like everything that fails here: its buffer is not on the caller's (maybe small) stack. */
__attribute__((format(printf, 3, 4))) static int fail(pyhost_report report, void *context, const char *format, ...)
{
    static char message[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    report(context, PYHOST_ERROR, message);
    return -1;
}

static int file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* -- asking a candidate about itself ------------------------------------------------------ */

/* Run `exe -c QUERY` with stdout and stderr into `out` (at most QUERY_SECONDS); 0 on success,
 * else -1 with the reason in why. */
static int run_query(const char *exe, char *out, size_t size, char *why, size_t why_size)
{
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) {
        put(why, why_size, "cannot make a pipe (%s)", strerror(errno));
        return -1;
    }
    posix_spawn_file_actions_t actions;
    posix_spawnattr_t attributes;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 2);
    posix_spawnattr_init(&attributes);
    sigset_t none, all;
    sigemptyset(&none);
    sigfillset(&all);
    posix_spawnattr_setsigmask(&attributes, &none);   /* not the host's blocked signals */
    posix_spawnattr_setsigdefault(&attributes, &all); /* nor its ignored ones */
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    char *argv[] = {(char *)exe, "-c", (char *)QUERY, NULL};
    pid_t pid;
    int rc = posix_spawn(&pid, exe, &actions, &attributes, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
    close(fds[1]);
    if (rc != 0) {
        close(fds[0]);
        put(why, why_size, "cannot run it (%s)", strerror(rc));
        return -1;
    }
    size_t used = 0;
    int timed_out = 0;
    struct timespec start, now;
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (;;) {
        clock_gettime(CLOCK_MONOTONIC, &now);
        long left_ms = QUERY_SECONDS * 1000L - ((now.tv_sec - start.tv_sec) * 1000L + (now.tv_nsec - start.tv_nsec) / 1000000L);
        if (left_ms <= 0) { timed_out = 1; break; }
        struct pollfd p = {fds[0], POLLIN, 0};
        int ready = poll(&p, 1, (int)left_ms);
        if (ready < 0 && errno == EINTR) continue;
        if (ready <= 0) { timed_out = ready == 0; break; }
        char chunk[4096];
        ssize_t n = read(fds[0], chunk, sizeof chunk);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        size_t keep = (size_t)n < size - 1 - used ? (size_t)n : size - 1 - used;
        memcpy(out + used, chunk, keep);
        used += keep;
    }
    out[used] = '\0';
    close(fds[0]);
    if (timed_out) kill(pid, SIGKILL);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
    if (timed_out) {
        put(why, why_size, "did not answer within %d s", QUERY_SECONDS);
        return -1;
    }
    return 0; /* the exit status says little (the host may reap children itself): the output decides */
}

/* The value of `key=...` among the lines of text, into value; NULL if there is no such line. */
static const char *field(const char *text, const char *key, char *value, size_t size)
{
    size_t k = strlen(key);
    for (const char *line = text; *line;) {
        const char *end = strchr(line, '\n');
        size_t length = end ? (size_t)(end - line) : strlen(line);
        if (length > k && strncmp(line, key, k) == 0 && line[k] == '=') {
            size_t n = length - k - 1 < size - 1 ? length - k - 1 : size - 1;
            memcpy(value, line + k + 1, n);
            value[n] = '\0';
            return value;
        }
        if (!end) break;
        line = end + 1;
    }
    return NULL;
}

/* Ask `exe` about itself; fills py, with py->problem empty when it can run the FMU. */
static void ask(const char *exe, python_t *py)
{
    static char out[16384]; /* not on the stack (see prepare_python; ask runs under its lock) */
    char why[300], text[400];
    memset(py, 0, sizeof *py);
    if (run_query(exe, out, sizeof out, why, sizeof why) != 0) {
        put(py->problem, sizeof py->problem, "%s", why);
        return;
    }
    if (!field(out, "version", text, sizeof text) || sscanf(text, "%d.%d", &py->major, &py->minor) != 2) {
        char first[200] = "";
        sscanf(out, "%199[^\n]", first);
        put(py->problem, sizeof py->problem, "not a Python that answered (%s)", first[0] ? first : "no output");
        return;
    }
    field(out, "executable", py->executable, sizeof py->executable);
    field(out, "libpython", py->libpython, sizeof py->libpython);
    if (py->major != 3 || py->minor < PYHOST_MIN_MINOR)
        put(py->problem, sizeof py->problem, "Python %d.%d, but this FMU needs Python 3.%d or newer",
                 py->major, py->minor, PYHOST_MIN_MINOR);
    else if (!py->libpython[0])
        put(py->problem, sizeof py->problem, "Python %d.%d has no shared libpython (built without "
                 "--enable-shared; install its libpython3.%d package or use another Python)",
                 py->major, py->minor, py->minor);
}

/* For $BALLPLATE_PYTHON naming a libpython: the python executable of the same installation. */
static int executable_of_libpython(const char *lib, char *exe, size_t size)
{
    char real[PATH_MAX];
    int minor = -1;
    const char *base = strrchr(lib, '/') ? strrchr(lib, '/') + 1 : lib;
    if (!realpath(lib, real) || sscanf(base, "libpython3.%d", &minor) != 1) return -1;
    for (int up = 2; up <= 3; up++) { /* PREFIX/lib/libpython.. or PREFIX/lib/MULTIARCH/libpython.. */
        char prefix[PATH_MAX];
        put(prefix, sizeof prefix, "%s", real);
        for (int i = 0; i < up; i++) {
            char *slash = strrchr(prefix, '/');
            if (!slash || slash == prefix) return -1;
            *slash = '\0';
        }
        put(exe, size, "%s/bin/python3.%d", prefix, minor);
        if (access(exe, X_OK) == 0) return 0;
    }
    return -1;
}

/* -- choosing one ------------------------------------------------------------------------- */

typedef struct {
    const char *where;
    char path[PATH_MAX];
} candidate_t;

/* The candidates in order (see the top of this file); the count. */
static int candidates(candidate_t *list, int capacity)
{
    int n = 0;
    const char *build = PYHOST_BUILD_PYTHON;
    if (build[0] && n < capacity) {
        list[n].where = "the interpreter this FMU was built with";
        put(list[n++].path, PATH_MAX, "%s", build);
    }
    const char *path_env = getenv("PATH");
    char dirs[8192];
    put(dirs, sizeof dirs, "%s", path_env ? path_env : "");
    for (char *save = NULL, *dir = strtok_r(dirs, ":", &save); dir && n < capacity; dir = strtok_r(NULL, ":", &save)) {
        put(list[n].path, PATH_MAX, "%s/python3", dir);
        if (access(list[n].path, X_OK) == 0) list[n++].where = "python3 on PATH";
    }
    static const char *const usual[] = {"/usr/local/bin/python3", "/usr/bin/python3"};
    for (size_t i = 0; i < sizeof usual / sizeof *usual && n < capacity; i++) {
        put(list[n].path, PATH_MAX, "%s", usual[i]);
        if (access(list[n].path, X_OK) == 0) list[n++].where = "a usual place";
    }
    return n;
}

/* The first usable candidate (and of the version major.minor if minor >= 0) into chosen; 0 if
 * found, else -1 with every attempt listed in tried. */
static int choose(int minor, python_t *chosen, char *where, size_t where_size, char *tried, size_t tried_size)
{
    const char *env = getenv(PYHOST_ENV);
    if (env && env[0]) { /* the user's choice, and the only one */
        const char *base = strrchr(env, '/') ? strrchr(env, '/') + 1 : env;
        char exe[PATH_MAX];
        int is_lib = strncmp(base, "libpython", 9) == 0;
        put(where, where_size, "%s=%s", PYHOST_ENV, env);
        if (is_lib && !file_exists(env)) {
            append(tried, tried_size, "\n  - %s: no such file", where);
            return -1;
        }
        if (is_lib && executable_of_libpython(env, exe, sizeof exe) != 0) {
            append(tried, tried_size, "\n  - %s: no python3.X executable found beside that libpython "
                   "(PREFIX/bin for PREFIX/lib/libpython3.X.so); name the executable instead", where);
            return -1;
        }
        ask(is_lib ? exe : env, chosen);
        if (is_lib && !chosen->problem[0]) put(chosen->libpython, sizeof chosen->libpython, "%s", env);
        if (!chosen->problem[0] && minor >= 0 && chosen->minor != minor)
            put(chosen->problem, sizeof chosen->problem, "Python 3.%d, but this process already has "
                     "libpython 3.%d loaded", chosen->minor, minor);
        if (chosen->problem[0]) append(tried, tried_size, "\n  - %s: %s", where, chosen->problem);
        return chosen->problem[0] ? -1 : 0;
    }
    append(tried, tried_size, "\n  - %s is not set", PYHOST_ENV);
    enum { CAPACITY = 64 };
    candidate_t *list = malloc(CAPACITY * sizeof *list);
    char (*seen)[PATH_MAX] = malloc(CAPACITY * sizeof *seen); /* on the heap: hosts' threads have small stacks */
    if (!list || !seen) {
        free(list);
        free(seen);
        append(tried, tried_size, "\n  - out of memory");
        return -1;
    }
    int n = candidates(list, CAPACITY), n_seen = 0, found = -1;
    for (int i = 0; i < n; i++) {
        char real[PATH_MAX];
        if (!realpath(list[i].path, real)) {
            append(tried, tried_size, "\n  - %s (%s): not found", list[i].path, list[i].where);
            continue;
        }
        int again = 0;
        for (int j = 0; j < n_seen; j++) again |= strcmp(seen[j], real) == 0;
        if (again) continue;
        put(seen[n_seen++], PATH_MAX, "%s", real);
        ask(list[i].path, chosen);
        if (!chosen->problem[0] && minor >= 0 && chosen->minor != minor)
            put(chosen->problem, sizeof chosen->problem, "Python 3.%d, but this process already has "
                     "libpython 3.%d loaded", chosen->minor, minor);
        if (!chosen->problem[0]) {
            put(where, where_size, "%s", list[i].where);
            found = 0;
            break;
        }
        append(tried, tried_size, "\n  - %s (%s): %s", list[i].path, list[i].where, chosen->problem);
    }
    if (n == 0) append(tried, tried_size, "\n  - no python3 on PATH nor in /usr/local/bin, /usr/bin");
    free(list);
    free(seen);
    return found;
}

/* -- the Python in this process ----------------------------------------------------------- */

static int find_libpython(struct dl_phdr_info *info, size_t size, void *found)
{
    (void)size;
    const char *name = info->dlpi_name ? info->dlpi_name : "";
    const char *base = strrchr(name, '/') ? strrchr(name, '/') + 1 : name;
    if (strncmp(base, "libpython3", 10) == 0 && strstr(base, ".so")) {
        put(found, PATH_MAX, "%s", name);
        return 1;
    }
    return 0;
}

/* A handle on the libpython already in the process (made global if the host loaded it
 * privately), RTLD_DEFAULT for an interpreter linked into the host's executable, or NULL. */
static void *python_in_process(char *name, size_t size)
{
    char found[PATH_MAX] = "";
    dl_iterate_phdr(find_libpython, found);
    if (found[0]) {
        put(name, size, "%s", found);
        return dlopen(found, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
    }
    put(name, size, "the host executable");
    return dlsym(RTLD_DEFAULT, "Py_IsInitialized") ? RTLD_DEFAULT : NULL;
}

static int resolve(void *lib, cpython_t *api, char *missing, size_t size)
{
    struct { const char *name; void **slot; } table[] = {
        {"Py_IsInitialized", (void **)&api->IsInitialized}, {"Py_GetVersion", (void **)&api->GetVersion},
        {"Py_SetProgramName", (void **)&api->SetProgramName}, {"Py_DecodeLocale", (void **)&api->DecodeLocale},
        {"Py_InitializeEx", (void **)&api->InitializeEx}, {"PyEval_SaveThread", (void **)&api->SaveThread},
        {"PyEval_RestoreThread", (void **)&api->RestoreThread}, {"Py_FinalizeEx", (void **)&api->FinalizeEx},
    };
    missing[0] = '\0';
    for (size_t i = 0; i < sizeof table / sizeof *table; i++) {
        *table[i].slot = dlsym(lib, table[i].name);
        if (!*table[i].slot) append(missing, size, "%s%s", missing[0] ? ", " : "", table[i].name);
    }
    return missing[0] ? -1 : 0;
}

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

/* Start the interpreter of lib (program name exe, or none) on a thread of ours. */
static int start_python(void *lib, const char *exe, char *why, size_t size)
{
    char missing[300];
    if (resolve(lib, &own.api, missing, sizeof missing) != 0) {
        put(why, size, "its libpython lacks %s", missing);
        return -1;
    }
    own.program = exe ? own.api.DecodeLocale(exe, NULL) : NULL; /* kept until the process ends */
    own.lib = lib;
    own.pid = getpid();
    int rc = pthread_create(&own.thread, NULL, python_thread, NULL);
    if (rc != 0) {
        put(why, size, "cannot start a thread for it (%s)", strerror(rc));
        return -1;
    }
    pthread_mutex_lock(&own.lock);
    while (own.state != RUNNING && own.state != FAILED) pthread_cond_wait(&own.changed, &own.lock);
    int failed = own.state == FAILED;
    pthread_mutex_unlock(&own.lock);
    if (failed) {
        pthread_join(own.thread, NULL);
        put(why, size, "%s", own.why);
        return -1;
    }
    return 0;
}

#ifdef PYHOST_RUNTIME
/* dlopen every shared library in dir (the extension modules' own libraries, for their DT_NEEDED to
 * find), retrying those that need another one of them; 0, else -1 with the first failure in why. */
static int preload_libraries(const char *dir, char *why, size_t size)
{
    DIR *d = opendir(dir);
    if (!d) return 0; /* none to load */
    enum { MAX_LIBRARIES = 32 };
    static char names[MAX_LIBRARIES][PATH_MAX];
    int n = 0, done[MAX_LIBRARIES] = {0};
    for (struct dirent *e = readdir(d); e && n < MAX_LIBRARIES; e = readdir(d))
        if (e->d_name[0] != '.') put(names[n++], PATH_MAX, "%s/%s", dir, e->d_name);
    closedir(d);
    int left = n;
    for (int pass = 0; pass < n && left > 0; pass++)
        for (int i = 0; i < n; i++)
            if (!done[i] && dlopen(names[i], RTLD_NOW | RTLD_LOCAL)) done[i] = 1, left--;
    for (int i = 0; i < n; i++)
        if (!done[i]) {
            void *again = dlopen(names[i], RTLD_NOW | RTLD_LOCAL);
            put(why, size, "cannot load %s: %s", names[i], again ? "?" : dlerror());
            return -1;
        }
    return 0;
}

/* Start the Python runtime this FMU carries (binaries/PLATFORM/PYHOST_RUNTIME/); 0, else -1 after
 * reporting why. */
static int start_own_runtime(pyhost_report report, void *context)
{
    static char lib_path[PATH_MAX + 64];
    char why[600];
    int major = 0, minor = 0;
    if (own.state == FAILED) /* once is enough: a half-started interpreter is not started again */
        return fail(report, context, "ballplate: this FMU's Python runtime (%s) did not start: %s", own.home, own.why);
    const char *glibc = gnu_get_libc_version();
    if (sscanf(glibc, "%d.%d", &major, &minor) != 2 || major < PYHOST_GLIBC_MAJOR ||
        (major == PYHOST_GLIBC_MAJOR && minor < PYHOST_GLIBC_MINOR))
        return fail(report, context, "ballplate: this FMU's Python runtime needs glibc %d.%d or newer, and this "
                    "system has glibc %s. Run it on a newer Linux, or build the FMU on a system with this glibc.",
                    PYHOST_GLIBC_MAJOR, PYHOST_GLIBC_MINOR, glibc);
    const char *slash = strrchr(self_path, '/');
    if (!slash)
        return fail(report, context, "ballplate: cannot tell where this FMU's binary is (dladdr gave '%s')", self_path);
    put(own.home, sizeof own.home, "%.*s/%s", (int)(slash - self_path), self_path, PYHOST_RUNTIME);
    put(own.zip, sizeof own.zip, "%s/%s", own.home, PYHOST_RUNTIME_ZIP);
    put(own.dynload, sizeof own.dynload, "%s/lib-dynload", own.home);
    put(lib_path, sizeof lib_path, "%s/libs", own.home);
    if (preload_libraries(lib_path, why, sizeof why) != 0)
        return fail(report, context, "ballplate: cannot load the libraries of this FMU's Python runtime: %s", why);
    put(lib_path, sizeof lib_path, "%s/%s", own.home, PYHOST_RUNTIME_LIB);
    void *lib = dlopen(lib_path, RTLD_NOW | RTLD_GLOBAL);
    if (!lib)
        return fail(report, context, "ballplate: cannot load this FMU's Python runtime %s: %s", lib_path, dlerror());
    if (start_python(lib, NULL, why, sizeof why) != 0)
        return fail(report, context, "ballplate: cannot start this FMU's Python runtime (%s): %s", own.home, why);
    const char *version = own.api.GetVersion();
    put(choice, sizeof choice, "ballplate: started the Python runtime this FMU carries (%s, Python %.*s)", own.home,
        (int)strcspn(version, " "), version);
    return 0;
}
#endif

static int fail_no_python(pyhost_report report, void *context, const char *tried)
{
    return fail(report, context, "ballplate: no Python found to run this FMU (it needs Python 3.%d or newer and "
                "its shared libpython). Tried:%s\nTo fix it: set %s to a python3 executable (for example a virtual "
                "environment's bin/python), or to that Python's libpython3.X.so; or install a Python 3.%d+ with a "
                "shared libpython (or use the self-contained kind of FMU, which needs no Python).",
                PYHOST_MIN_MINOR, tried, PYHOST_ENV, PYHOST_MIN_MINOR);
}

/* Make sure the process has a usable, running Python; 0 if so (choice says which), else -1. */
static int prepare_python(pyhost_report report, void *context)
{
    /* static, not on the caller's (maybe small) stack: only one thread is here at a time (load_lock) */
    static char name[PATH_MAX], why[400], where[PATH_MAX + 40], tried[MESSAGE_SIZE / 2];
    static python_t py;
    tried[0] = '\0';
    void *lib = python_in_process(name, sizeof name);
    if (lib) {
        cpython_t api;
        int major = 0, minor = 0;
        if (resolve(lib, &api, why, sizeof why) != 0 || sscanf(api.GetVersion(), "%d.%d", &major, &minor) != 2)
            return fail(report, context, "ballplate: this process has a Python (%s) that cannot be used: it lacks %s",
                        name, why);
        if (major != 3 || minor < PYHOST_MIN_MINOR)
            return fail(report, context, "ballplate: this process already has Python %d.%d (%s), and this FMU "
                        "needs Python 3.%d or newer; one process cannot hold two Pythons. Run the FMU in a host "
                        "process without Python, or with Python 3.%d or newer.", major, minor, name, PYHOST_MIN_MINOR,
                        PYHOST_MIN_MINOR);
        /* an FMU's own runtime that did not start (or is being started by another FMU's loader on
         * another thread, which the process-wide lock rules out): never start it a second way */
        if (!api.IsInitialized() && strstr(name, "/binaries/") && strstr(name, "/python/libpython"))
            return fail(report, context, "ballplate: the Python runtime of an FMU in this process (%s) did not "
                        "start%s%s; this FMU cannot run in this process", name, own.why[0] ? ": " : "", own.why);
        if (api.IsInitialized()) {
            put(choice, sizeof choice, "ballplate: running in the Python already in this process (%d.%d, %s)",
                     major, minor, name);
            return 0;
        }
        /* loaded but not started (a preloaded libpython): start it with the home of a Python of its version */
        if (choose(minor, &py, where, sizeof where, tried, sizeof tried) != 0)
            return fail_no_python(report, context, tried);
        if (start_python(lib, py.executable, why, sizeof why) != 0)
            return fail(report, context, "ballplate: cannot start the Python in this process (%s): %s", name, why);
        put(choice, sizeof choice, "ballplate: started the libpython already in this process (%s) as %s "
                 "(%s)", name, py.executable, where);
        return 0;
    }
#ifdef PYHOST_RUNTIME
    const char *user = getenv(PYHOST_ENV);
    if (!user || !user[0]) return start_own_runtime(report, context);
#endif
    if (choose(-1, &py, where, sizeof where, tried, sizeof tried) != 0) return fail_no_python(report, context, tried);
    lib = dlopen(py.libpython, RTLD_NOW | RTLD_GLOBAL);
    if (!lib)
        return fail(report, context, "ballplate: cannot load %s of %s (%s): %s", py.libpython, py.executable, where,
                    dlerror());
    if (start_python(lib, py.executable, why, sizeof why) != 0)
        return fail(report, context, "ballplate: cannot start Python %d.%d from %s: %s", py.major, py.minor,
                    py.libpython, why);
    put(choice, sizeof choice, "ballplate: started Python %d.%d of %s (%s), libpython %s",
             py.major, py.minor, py.executable, where, py.libpython);
    return 0;
}

/* -- the wrapper and the exit ------------------------------------------------------------- */

static void at_exit(void)
{
    if (finalize_wrapper) finalize_wrapper(); /* empty pythonfmu's handle before its destructors run */
    if (own.pid != getpid()) return;         /* not started here (or a forked child: no thread of ours) */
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

static void *load_wrapper(pyhost_report report, void *context)
{
    char path[PATH_MAX + 32];
    size_t n = strlen(self_path);
    if (n < 4 || strcmp(self_path + n - 3, ".so") != 0) {
        fail(report, context, "ballplate: cannot tell where this FMU's binary is (dladdr gave '%s')", self_path);
        return NULL;
    }
    put(path, sizeof path, "%.*s%s", (int)(n - 3), self_path, PYHOST_WRAPPER_SUFFIX);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fail(report, context, "ballplate: cannot load pythonfmu's wrapper %s: %s", path, dlerror());
        return NULL;
    }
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
