/* A host not written in Python: loads libpython and one FMU binary, runs a few steps, frees it.
 *
 * Usage: c_host LIBPYTHON FMU_DIR MODEL_IDENTIFIER GUID [finalize]
 * FMU_DIR is the extracted FMU. With "finalize" the host calls the exported
 * finalizePythonInterpreter() after freeing the instance, as the README advises for such hosts.
 * Prints "steps N" and exits 0 when every call returned fmi2OK.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} callbacks_t;

static void logger(void *env, const char *name, int status, const char *category, const char *message, ...) {
    (void)env; (void)category;
    printf("[%s %d] %s\n", name, status, message);
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "no symbol %s\n", name); exit(2); }
    return f;
}

int main(int argc, char **argv) {
    if (argc < 5) { fprintf(stderr, "usage: c_host LIBPYTHON FMU_DIR MODEL GUID [finalize]\n"); return 2; }
    if (!dlopen(argv[1], RTLD_NOW | RTLD_GLOBAL)) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[2], argv[3]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[2]);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const callbacks_t *, int, int) =
        symbol(lib, "fmi2Instantiate");
    int (*setup)(fmi2Component, int, double, double, int, double) = symbol(lib, "fmi2SetupExperiment");
    int (*enter)(fmi2Component) = symbol(lib, "fmi2EnterInitializationMode");
    int (*exit_init)(fmi2Component) = symbol(lib, "fmi2ExitInitializationMode");
    int (*do_step)(fmi2Component, double, double, int) = symbol(lib, "fmi2DoStep");
    int (*terminate)(fmi2Component) = symbol(lib, "fmi2Terminate");
    void (*free_instance)(fmi2Component) = symbol(lib, "fmi2FreeInstance");
    callbacks_t cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("c_host", 1, argv[4], resources, &cb, 0, 1);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 1; }
    int status = setup(c, 0, 0.0, 0, 0, 0.0) | enter(c) | exit_init(c);
    int n = 0;
    for (; n < 10 && status == 0; n++) status |= do_step(c, n * 1e-3, 1e-3, 1);
    status |= terminate(c);
    free_instance(c);
    printf("steps %d\n", n);
    fflush(stdout);
    if (argc > 5 && strcmp(argv[5], "finalize") == 0) ((void (*)(void))symbol(lib, "finalizePythonInterpreter"))();
    return status ? 1 : 0;
}
