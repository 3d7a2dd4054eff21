/* Finding a Python of the host for the host-Python kind (and for $BALLPLATE_PYTHON in either kind;
 * see pyhost.c for when): the user's choice ($BALLPLATE_PYTHON, a python executable or a libpython
 * path) and nothing else if it is set; else the interpreter the FMU was built with
 * (PYHOST_BUILD_PYTHON), python3 on PATH, /usr/local/bin/python3 and /usr/bin/python3, in this
 * order. Each is asked in a child process for its version and its shared libpython.
 */
#define _GNU_SOURCE
#include "pyhost_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define QUERY_SECONDS 60

extern char **environ;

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

static int file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* -- asking a candidate about itself ------------------------------------------------------ */

/* Start `exe -c QUERY` with stdout and stderr into a pipe, with no signal of the host's blocked or
 * ignored; the pipe's reading end (its pid into *pid), else -1 with the reason in why. */
static int spawn_query(const char *exe, pid_t *pid, char *why, size_t why_size)
{
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) {
        pyhost_put(why, why_size, "cannot make a pipe (%s)", strerror(errno));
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
    int rc = posix_spawn(pid, exe, &actions, &attributes, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
    close(fds[1]);
    if (rc != 0) {
        close(fds[0]);
        pyhost_put(why, why_size, "cannot run it (%s)", strerror(rc));
        return -1;
    }
    return fds[0];
}

/* What fd gives until its end or QUERY_SECONDS have passed, into out (at most size - 1 bytes kept,
 * then a NUL); 1 if the time ran out, else 0. */
static int read_for_a_while(int fd, char *out, size_t size)
{
    size_t used = 0;
    int timed_out = 0;
    struct timespec start, now;
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (;;) {
        clock_gettime(CLOCK_MONOTONIC, &now);
        long left_ms = QUERY_SECONDS * 1000L -
                       ((now.tv_sec - start.tv_sec) * 1000L + (now.tv_nsec - start.tv_nsec) / 1000000L);
        if (left_ms <= 0) { timed_out = 1; break; }
        struct pollfd p = {fd, POLLIN, 0};
        int ready = poll(&p, 1, (int)left_ms);
        if (ready < 0 && errno == EINTR) continue;
        if (ready <= 0) { timed_out = ready == 0; break; }
        char chunk[4096];
        ssize_t n = read(fd, chunk, sizeof chunk);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        size_t keep = (size_t)n < size - 1 - used ? (size_t)n : size - 1 - used;
        memcpy(out + used, chunk, keep);
        used += keep;
    }
    out[used] = '\0';
    return timed_out;
}

/* Run `exe -c QUERY` with stdout and stderr into `out` (at most QUERY_SECONDS); 0 on success,
 * else -1 with the reason in why. */
static int run_query(const char *exe, char *out, size_t size, char *why, size_t why_size)
{
    pid_t pid;
    int fd = spawn_query(exe, &pid, why, why_size);
    if (fd < 0) return -1;
    int timed_out = read_for_a_while(fd, out, size);
    close(fd);
    if (timed_out) kill(pid, SIGKILL);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
    if (timed_out) {
        pyhost_put(why, why_size, "did not answer within %d s", QUERY_SECONDS);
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
    static char out[16384]; /* not on the stack (see prepare_python, pyhost.c; ask runs under its lock) */
    char why[300], text[400];
    memset(py, 0, sizeof *py);
    if (run_query(exe, out, sizeof out, why, sizeof why) != 0) {
        pyhost_put(py->problem, sizeof py->problem, "%s", why);
        return;
    }
    if (!field(out, "version", text, sizeof text) || sscanf(text, "%d.%d", &py->major, &py->minor) != 2) {
        char first[200] = "";
        sscanf(out, "%199[^\n]", first);
        pyhost_put(py->problem, sizeof py->problem, "not a Python that answered (%s)", first[0] ? first : "no output");
        return;
    }
    field(out, "executable", py->executable, sizeof py->executable);
    field(out, "libpython", py->libpython, sizeof py->libpython);
    if (py->major != 3 || py->minor < PYHOST_MIN_MINOR)
        pyhost_put(py->problem, sizeof py->problem, "Python %d.%d, but this FMU needs Python 3.%d or newer",
                   py->major, py->minor, PYHOST_MIN_MINOR);
    else if (!py->libpython[0])
        pyhost_put(py->problem, sizeof py->problem, "Python %d.%d has no shared libpython (built without "
                   "--enable-shared; install its libpython3.%d package or use another Python)",
                   py->major, py->minor, py->minor);
}

/* A problem for chosen if the process already has libpython 3.minor (minor >= 0) and it is another. */
static void need_minor(python_t *chosen, int minor)
{
    if (!chosen->problem[0] && minor >= 0 && chosen->minor != minor)
        pyhost_put(chosen->problem, sizeof chosen->problem, "Python 3.%d, but this process already has "
                   "libpython 3.%d loaded", chosen->minor, minor);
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
        pyhost_put(prefix, sizeof prefix, "%s", real);
        for (int i = 0; i < up; i++) {
            char *slash = strrchr(prefix, '/');
            if (!slash || slash == prefix) return -1;
            *slash = '\0';
        }
        pyhost_put(exe, size, "%s/bin/python3.%d", prefix, minor);
        if (access(exe, X_OK) == 0) return 0;
    }
    return -1;
}

/* -- choosing one ------------------------------------------------------------------------- */

/* The user's choice, env ($BALLPLATE_PYTHON), and the only one: as pyhost_choose. */
static int choose_user(const char *env, int minor, python_t *chosen, char *where, size_t where_size, char *tried,
                       size_t tried_size)
{
    const char *base = strrchr(env, '/') ? strrchr(env, '/') + 1 : env;
    char exe[PATH_MAX];
    int is_lib = strncmp(base, "libpython", 9) == 0;
    pyhost_put(where, where_size, "%s=%s", PYHOST_ENV, env);
    if (is_lib && !file_exists(env)) {
        pyhost_append(tried, tried_size, "\n  - %s: no such file", where);
        return -1;
    }
    if (is_lib && executable_of_libpython(env, exe, sizeof exe) != 0) {
        pyhost_append(tried, tried_size, "\n  - %s: no python3.X executable found beside that libpython "
                      "(PREFIX/bin for PREFIX/lib/libpython3.X.so); name the executable instead", where);
        return -1;
    }
    ask(is_lib ? exe : env, chosen);
    if (is_lib && !chosen->problem[0]) pyhost_put(chosen->libpython, sizeof chosen->libpython, "%s", env);
    need_minor(chosen, minor);
    if (chosen->problem[0]) pyhost_append(tried, tried_size, "\n  - %s: %s", where, chosen->problem);
    return chosen->problem[0] ? -1 : 0;
}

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
        pyhost_put(list[n++].path, PATH_MAX, "%s", build);
    }
    const char *path_env = getenv("PATH");
    char dirs[8192];
    pyhost_put(dirs, sizeof dirs, "%s", path_env ? path_env : "");
    for (char *save = NULL, *dir = strtok_r(dirs, ":", &save); dir && n < capacity; dir = strtok_r(NULL, ":", &save)) {
        pyhost_put(list[n].path, PATH_MAX, "%s/python3", dir);
        if (access(list[n].path, X_OK) == 0) list[n++].where = "python3 on PATH";
    }
    static const char *const usual[] = {"/usr/local/bin/python3", "/usr/bin/python3"};
    for (size_t i = 0; i < sizeof usual / sizeof *usual && n < capacity; i++) {
        pyhost_put(list[n].path, PATH_MAX, "%s", usual[i]);
        if (access(list[n].path, X_OK) == 0) list[n++].where = "a usual place";
    }
    return n;
}

int pyhost_choose(int minor, python_t *chosen, char *where, size_t where_size, char *tried, size_t tried_size)
{
    const char *env = getenv(PYHOST_ENV);
    if (env && env[0]) return choose_user(env, minor, chosen, where, where_size, tried, tried_size);
    pyhost_append(tried, tried_size, "\n  - %s is not set", PYHOST_ENV);
    enum { CAPACITY = 64 };
    candidate_t *list = malloc(CAPACITY * sizeof *list);
    char (*seen)[PATH_MAX] = malloc(CAPACITY * sizeof *seen); /* on the heap: hosts' threads have small stacks */
    if (!list || !seen) {
        free(list);
        free(seen);
        pyhost_append(tried, tried_size, "\n  - out of memory");
        return -1;
    }
    int n = candidates(list, CAPACITY), n_seen = 0, found = -1;
    for (int i = 0; i < n; i++) {
        char real[PATH_MAX];
        if (!realpath(list[i].path, real)) {
            pyhost_append(tried, tried_size, "\n  - %s (%s): not found", list[i].path, list[i].where);
            continue;
        }
        int again = 0;
        for (int j = 0; j < n_seen; j++) again |= strcmp(seen[j], real) == 0;
        if (again) continue;
        pyhost_put(seen[n_seen++], PATH_MAX, "%s", real);
        ask(list[i].path, chosen);
        need_minor(chosen, minor);
        if (!chosen->problem[0]) {
            pyhost_put(where, where_size, "%s", list[i].where);
            found = 0;
            break;
        }
        pyhost_append(tried, tried_size, "\n  - %s (%s): %s", list[i].path, list[i].where, chosen->problem);
    }
    if (n == 0) pyhost_append(tried, tried_size, "\n  - no python3 on PATH nor in /usr/local/bin, /usr/bin");
    free(list);
    free(seen);
    return found;
}
